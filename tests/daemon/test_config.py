"""Config validation: a corpus of broken files, each rejected with exit 2 and its key path; good
files load."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from daemon.cli import main
from daemon.config import (
    REPO_CONFIGS,
    SIM_CONFIG_PATH,
    TABLE,
    load_config,
    render_default_yaml,
)
from spec import Spec

BASE = yaml.safe_load(SIM_CONFIG_PATH.read_text())


def _keys(table, prefix=""):
    for name, spec in table.items():
        if isinstance(spec, dict):
            yield from _keys(spec, f"{prefix}{name}.")
        else:
            yield f"{prefix}{name}", spec


def _bad_values(spec: Spec):
    """(label, bad value) pairs: one of the wrong type, one out of range where a range exists."""
    if spec.kind in ("float", "int"):
        yield "type", "fast"
        if spec.lo is not None:
            yield "range", spec.lo - 1
        if spec.hi is not None:
            yield "range", spec.hi + 1
        if spec.kind == "int":
            yield "type", 1.5
    elif spec.kind == "bool":
        yield "type", "yes please"
    elif spec.kind == "choice":
        yield "range", "warp-drive"
        yield "type", 7
    elif spec.kind == "index_or_name":
        yield "range", -1
        yield "type", [1, 2]
    else:
        yield "type", 42


def _with(path: str, value):
    data = copy.deepcopy(BASE)
    node = data
    *parents, leaf = path.split(".")
    for p in parents:
        if node.get(p) is None:
            node[p] = {}
        node = node[p]
    node[leaf] = value
    return data


CORPUS: list[tuple[str, str, str]] = []  # (id, file text, key path that must be named)
for section, table in TABLE.items():
    for path, spec in _keys(table, f"{section}."):
        for label, value in _bad_values(spec):
            CORPUS.append((f"{path}-{label}-{value!r}", yaml.safe_dump(_with(path, value)), path))
    CORPUS.append(
        (
            f"{section}-unknown",
            yaml.safe_dump(_with(f"{section}.warp_factor", 9)),
            f"{section}.warp_factor",
        )
    )
for path, value in [
    ("engine.beta", -1.0),
    ("engine.beta", "high"),
    ("engine.selector", "psychic"),
    ("engine.warp", 1),
    ("engine.rate_hz", 30.0),
    ("setpoints.hover_thrust", 0.99),
    ("setpoints.hover_thrust", "0.5"),
    ("setpoints.thrust_mode", "turbo"),
    ("setpoints.warp", 1),
    ("link.url", "carrier-pigeon://coop"),
    ("link.heartbeat_timeout_s", 0.0),
    ("link.connect_timeout_s", "soon"),
    ("link.warp", 1),
    ("control.deadline_ms", 25.0),
]:
    CORPUS.append((f"{path}-{value!r}", yaml.safe_dump(_with(path, value)), path))
for section in ("control", "engine", "setpoints", "link", "joystick", "log", "worker"):
    data = copy.deepcopy(BASE)
    del data[section]
    CORPUS.append((f"missing-{section}", yaml.safe_dump(data), section))
CORPUS += [
    ("section-not-mapping", yaml.safe_dump({**BASE, "control": [1, 2]}), "control"),
    ("axis-not-mapping", yaml.safe_dump(_with("joystick.speed", 3)), "joystick.speed"),
    ("unknown-section", yaml.safe_dump({**BASE, "warp": {}}), "warp"),
]
RAW_CORPUS = [
    ("empty", b"", "empty"),
    ("yaml-syntax", b"control: {rate_hz: [50\n", "not valid YAML"),
    ("binary", bytes(range(256)) * 4, "not UTF-8"),
    ("top-level-list", b"- control\n- engine\n", "top level"),
    ("tab-indent", b"control:\n\trate_hz: 50\n", "not valid YAML"),
]


def test_corpus_is_large_enough():
    assert len(CORPUS) + len(RAW_CORPUS) >= 100


@pytest.mark.parametrize(
    ("text", "key"), [(t, k) for _, t, k in CORPUS], ids=[i for i, _, _ in CORPUS]
)
def test_broken_config_exits_2_naming_the_key(tmp_path, capsys, text, key):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["check-config", str(path)]) == 2
    err = capsys.readouterr().err
    assert key in err and "invalid config" in err


@pytest.mark.parametrize(
    ("data", "needle"), [(d, n) for _, d, n in RAW_CORPUS], ids=[i for i, _, _ in RAW_CORPUS]
)
def test_unreadable_files_exit_2(tmp_path, capsys, data, needle):
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    assert main(["check-config", str(path)]) == 2
    assert needle in capsys.readouterr().err


def test_missing_file_exits_2(tmp_path, capsys):
    assert main(["check-config", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot be read" in capsys.readouterr().err


@pytest.mark.parametrize(
    "name",
    [
        "default.yaml",
        "sim.yaml",
        "px4-x500.yaml",
        "px4-x500-ground-stick.yaml",
        "ardupilot-copter.yaml",
    ],
)
def test_shipped_configs_load(name):
    cfg = load_config(REPO_CONFIGS / name)
    assert cfg.engine.rate_hz == cfg.control.rate_hz


def test_default_yaml_documents_every_key_and_matches_the_tables():
    text = (REPO_CONFIGS / "default.yaml").read_text()
    assert text == render_default_yaml()
    assert text.count("\n  # ") >= sum(1 for s in TABLE.values() for _ in _keys(s)) - 12


def _field_config_with_calibration(tmp_path: Path, axes=(0, 1, 3), **stick) -> Path:
    """configs/px4-x500.yaml with its calibration file written (as `joysticks --calibrate`
    would) for ``axes``, and ``stick`` keys changed."""
    from daemon.shaping import AxisCalibration, save_calibration

    calibration = tmp_path / "joystick-calibration.json"
    save_calibration(
        calibration, "stick", "0300", {a: AxisCalibration(-0.9, 0.02, 0.95) for a in axes}
    )
    data = yaml.safe_load((REPO_CONFIGS / "px4-x500.yaml").read_text())
    data["joystick"].update(calibration_file=str(calibration), **stick)
    path = tmp_path / "teleopd.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_check_config_prints_resolved_config(tmp_path, capsys):
    assert main(["check-config", str(_field_config_with_calibration(tmp_path))]) == 0
    out = yaml.safe_load(capsys.readouterr().out)
    assert out["setpoints"]["hover_thrust"] == 0.38 and out["control"]["stall_ms"] == 200.0
    assert out["engine"]["beta"] == 8.0


def test_run_rejects_bad_config_before_connecting(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_with("control.rate_hz", 5000)))
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "run", "--config", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert proc.returncode == 2 and "control.rate_hz" in proc.stderr


def test_check_config_checks_what_run_checks_the_calibration_file(tmp_path, capsys):
    """The field config as shipped names a calibration file that is written at install: until
    it is, check-config says so (exit 2) and says how to write it, as run would."""
    assert main(["check-config", str(REPO_CONFIGS / "px4-x500.yaml")]) == 2
    err = capsys.readouterr().err
    assert "joystick.calibration_file" in err and "does not exist" in err
    assert "teleopd joysticks --calibrate" in err


def test_check_config_checks_the_mapping_against_the_calibration(tmp_path, capsys):
    path = _field_config_with_calibration(tmp_path, axes=(0, 1))  # the speed axis 3 is absent
    assert main(["check-config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "joystick.speed.axis=3" in err and "[0, 1]" in err
    controller = _field_config_with_calibration(tmp_path, mapping="gamecontroller")
    assert main(["check-config", str(controller)]) == 2
    assert "gamecontroller" in capsys.readouterr().err
    (tmp_path / "joystick-calibration.json").write_text("{not json")
    assert main(["check-config", str(path)]) == 2
    assert "calibration file" in capsys.readouterr().err


@pytest.mark.parametrize(
    "url",
    [
        "udpin://127.0.0.1",
        "udpin://127.0.0.1:0",
        "udpin://127.0.0.1:99999",
        "tcpout://:5760",
        "serial:///dev/ttyAMA0",
        "serial://ttyAMA0:921600",
        "serial:///dev/ttyAMA0:fast",
    ],
)
def test_check_config_checks_the_link_urls_form(tmp_path, capsys, url):
    data = yaml.safe_load((REPO_CONFIGS / "sim.yaml").read_text())
    data["link"]["url"] = url
    path = tmp_path / "teleopd.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["check-config", str(path)]) == 2
    err = capsys.readouterr().err
    assert "link.url" in err and url in err and "e.g." in err


def test_run_refuses_what_check_config_refuses_before_anything_starts(tmp_path):
    field_config = str(REPO_CONFIGS / "px4-x500.yaml")
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "run", "--config", field_config],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert proc.returncode == 2, proc.stderr
    assert "joystick.calibration_file" in proc.stderr and "Traceback" not in proc.stderr
    assert "connect" not in proc.stderr.lower()  # nothing was connected to
