"""Every command runs as documented: each `teleopd` command and `teleopd bench` benchmark, with the
flags README.md and docs/*.md show, at short durations, in a process of its own.

A command fails here on a traceback in its stderr, an exit code other than the one it documents,
or output that is not what it promises (JSON where it says JSON, a page where it writes one).
The benchmarks that need a SITL autopilot (`bench sitl`, `bench streams --external`) only show
their help. The commands run a few at a time (most of their time is a mock taking off, not CPU),
so the file stays within about a minute and a half; its assertions hold on a loaded box, so it
runs as its own tier (``make test-commands``, marker ``commands``): its 28 command lines, four
at a time, load both cores for a minute, which the main suite's 8-minute budget cannot carry.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

pytestmark = [pytest.mark.load_tolerant, pytest.mark.commands]

REPO = Path(__file__).resolve().parents[1]
TIMEOUT_S = 240.0
#: commands flown at once: each mostly waits for a mock to take off
PARALLEL = 4


@dataclass(frozen=True)
class Run:
    """One command line, the exit code it documents and what its output must be."""

    argv: tuple[str, ...]
    #: "json": one JSON object (all of stdout, or its last line); "json-list": a JSON list;
    #: "yaml": a YAML mapping; "help": argparse's usage; "any": only the exit code and stderr
    output: str = "json"
    code: int = 0
    #: more checks on (the parsed output, the finished run)
    check: Callable[[Any, Done], None] | None = None


@dataclass
class Done:
    """A finished run: its exit code, output and wall time."""

    run: Run
    code: int
    stdout: str
    stderr: str
    seconds: float


def _teleopd() -> list[str]:
    """The installed `teleopd` script (its commands come from the entry-point table)."""
    script = Path(sys.executable).with_name("teleopd")
    return [str(script)] if script.exists() else [sys.executable, "-m", "daemon.cli"]


def _tiny_experiment(tmp: Path) -> Path:
    path = tmp / "experiment.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "experiment": {
                    "trials": 1,
                    "path": {"name": "circle"},
                    "pilot": {"profile": "expert"},
                    "conditions": ["raw", "adaptive"],
                }
            }
        )
    )
    return path


def _keys(*names: str) -> Callable[[Any, Done], None]:
    def check(data: Any, done: Done) -> None:
        assert isinstance(data, dict), data
        missing = [n for n in names if n not in data]
        assert not missing, f"missing {missing} in {sorted(data)}"

    return check


def _page(data: Any, done: Done) -> None:
    """`teleopd report LOG -o FILE`: FILE is one HTML page."""
    argv = done.run.argv
    text = Path(argv[argv.index("-o") + 1]).read_text(encoding="utf-8")
    assert text.lstrip().lower().startswith("<!doctype html") and "</html>" in text


def _no_service(data: Any, done: Done) -> None:
    """`teleopd status` with no service running: exit 1 (checked) and says so."""
    assert "no teleopd service is running" in done.stderr, done.stderr


#: what `bench daemon --json` prints (README's table)
DAEMON = _keys("tick_jitter_ms", "deadline_miss_fraction", "stick_to_setpoint_ms", "cpu_fraction")


def _scenario(data: Any, done: Done) -> None:
    """`bench faults --only NAME`: that scenario's figures, as README's table names them."""
    _keys("scenarios")(data, done)
    _keys("passed", "detect_ms", "recover_ms", "max_gap_ms", "bad_setpoints")(
        data["scenarios"]["offboard_refused"], done
    )


def _flight_log(tmp: Path) -> str:
    logs = sorted((tmp / "logs").glob("flight-*.csv.gz"))
    assert logs, "teleopd sim wrote no flight log"
    return str(logs[0])


def _first_wave(tmp: Path) -> dict[str, Run]:
    """Everything that needs nothing but the repository."""
    sim_cfg = yaml.safe_load((REPO / "configs/sim.yaml").read_text())
    sim_cfg["log"]["dir"] = str(tmp / "logs")
    (tmp / "sim.yaml").write_text(yaml.safe_dump(sim_cfg))
    sim = ("sim", "--config", str(tmp / "sim.yaml"), "--duration", "3", "--json", "--quiet")
    return {
        "run --help": Run(("run", "--help"), "help"),
        "check-config": Run(
            ("check-config", "configs/default.yaml", "--json"), check=_keys("link")
        ),
        "check-config yaml": Run(
            ("check-config", "configs/default.yaml"), "yaml", check=_keys("control", "link")
        ),
        "status --json": Run(
            ("status", "--json", "--dir", str(tmp)), "any", code=1, check=_no_service
        ),
        "joysticks --json": Run(("joysticks", "--json"), "json-list"),
        "warmup": Run(("warmup", "--json"), "json"),
        "mock-vehicle --help": Run(("mock-vehicle", "--help"), "help"),
        "mock-vehicle": Run(
            ("mock-vehicle", "--autopilot", "px4", "--duration", "1", "--status-s", "0"), "any"
        ),
        "study --help": Run(("study", "--help"), "help"),
        "sim": Run(sim, check=_keys("ticks")),
        "experiment": Run(
            ("experiment", "--config", str(_tiny_experiment(tmp)), "--jobs", "1", "--json")
        ),
        "bench engine": Run(("bench", "engine", "--json", "--ticks", "50", "--warmup", "5")),
        "bench engine --dims 3": Run(
            ("bench", "engine", "--json", "--ticks", "30", "--warmup", "5", "--dims", "3")
        ),
        "bench queue": Run(("bench", "queue", "--json", "--ticks", "20", "--warmup", "2")),
        "bench lwpr": Run(("bench", "lwpr", "--case", "cross", "--json")),
        "bench link": Run(("bench", "link", "--json", "--duration", "1")),
        "bench daemon": Run(("bench", "daemon", "--json", "--duration", "3"), check=DAEMON),
        "bench daemon --profile": Run(
            ("bench", "daemon", "--profile", "--duration", "3"), check=_keys("profile")
        ),
        "bench ground_stick": Run(
            ("bench", "ground_stick", "--radio", "wifi", "--duration", "3", "--json")
        ),
        "bench faults --only": Run(
            ("bench", "faults", "--json", "--only", "offboard_refused"), check=_scenario
        ),
        "bench study": Run(("bench", "study", "--json", "--duration", "2", "--flights", "2")),
        "bench soak": Run(("bench", "soak", "--sim-seconds", "20", "--json")),
        "bench study --report": Run(("bench", "study", "--report", "--trials", "1", "--json")),
        "bench streams": Run(("bench", "streams", "--window", "1", "--settle", "0.5", "--json")),
        "bench streams --help": Run(("bench", "streams", "--help"), "help"),
        "bench sitl --help": Run(("bench", "sitl", "--help"), "help"),
    }


def _second_wave(tmp: Path) -> dict[str, Run]:
    """What reads the flight log `teleopd sim` wrote."""
    log = _flight_log(tmp)
    return {
        "replay": Run(("replay", log, "--max-seconds", "3", "--json")),
        "report": Run(("report", log, "-o", str(tmp / "report.html")), "any", check=_page),
    }


def _run(run: Run, tmp: Path) -> Done:
    env = dict(os.environ, RUNTIME_DIRECTORY=str(tmp), SDL_VIDEODRIVER="dummy")
    t0 = time.monotonic()
    try:
        proc = subprocess.run(
            [*_teleopd(), *run.argv],
            cwd=REPO,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
        return Done(run, proc.returncode, proc.stdout, proc.stderr, time.monotonic() - t0)
    except subprocess.TimeoutExpired as exc:
        return Done(run, -9, str(exc.stdout or ""), f"timed out: {exc}", TIMEOUT_S)


def _all(runs: dict[str, Run], tmp: Path) -> dict[str, Done]:
    with ThreadPoolExecutor(PARALLEL) as pool:
        futures = {name: pool.submit(_run, run, tmp) for name, run in runs.items()}
        return {name: f.result() for name, f in futures.items()}


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Done], Path]:
    tmp = tmp_path_factory.mktemp("smoke")
    done = _all(_first_wave(tmp), tmp)
    if done["sim"].code == 0:
        done.update(_all(_second_wave(tmp), tmp))
    return done, tmp


def _parse(done: Done) -> Any:
    kind = done.run.output
    if kind == "help":
        assert done.stdout.startswith("usage: "), done.stdout[:200]
        return None
    if kind == "any":
        return None
    if kind == "yaml":
        data = yaml.safe_load(done.stdout)
        assert isinstance(data, dict), done.stdout[:200]
        return data
    lines = [line for line in done.stdout.splitlines() if line.strip()]
    assert lines, f"no output on stdout; stderr:\n{done.stderr[-2000:]}"
    try:  # the whole of stdout (possibly indented) ...
        data = json.loads(done.stdout)
    except json.JSONDecodeError:  # ... or its last line (`teleopd sim --json`: after the status)
        data = json.loads(lines[-1])
    if kind == "json":
        assert isinstance(data, dict), lines[-1][:200]
    else:
        assert isinstance(data, list), lines[-1][:200]
    return data


COMMANDS = [
    "run --help",
    "check-config",
    "check-config yaml",
    "status --json",
    "joysticks --json",
    "warmup",
    "mock-vehicle --help",
    "mock-vehicle",
    "study --help",
    "sim",
    "experiment",
    "bench engine",
    "bench engine --dims 3",
    "bench queue",
    "bench lwpr",
    "bench link",
    "bench daemon",
    "bench daemon --profile",
    "bench ground_stick",
    "bench faults --only",
    "bench soak",
    "bench study --report",
    "bench study",
    "bench streams",
    "bench streams --help",
    "bench sitl --help",
    "replay",
    "report",
]


def test_every_command_and_benchmark_is_run(results) -> None:
    """The list covers the command line as it is: every field command, every command and
    benchmark of the plugin table."""
    from daemon.cli import BENCHMARK_GROUP, COMMAND_GROUP, plugins
    from daemon.cli import COMMANDS as FIELD

    done_all, _ = results
    assert set(done_all) == set(COMMANDS)
    run = {
        " ".join(d.run.argv[:2]) if d.run.argv[0] == "bench" else d.run.argv[0]
        for d in done_all.values()
    }
    commands = set(FIELD) | set(plugins(COMMAND_GROUP))
    benchmarks = {f"bench {name}" for name in plugins(BENCHMARK_GROUP)}
    assert commands | benchmarks <= run


@pytest.mark.parametrize("name", COMMANDS)
def test_the_command_runs_as_documented(name: str, results) -> None:
    done_all, _ = results
    if name not in done_all:
        pytest.fail(f"{name}: not run (teleopd sim failed first: {done_all['sim'].stderr[-800:]})")
    done = done_all[name]
    where = f"teleopd {' '.join(done.run.argv)} (exit {done.code}, {done.seconds:.1f} s)"
    assert "Traceback (most recent call last)" not in done.stderr, f"{where}:\n{done.stderr}"
    assert done.code == done.run.code, f"{where}:\n{done.stderr[-3000:]}"
    data = _parse(done)
    if done.run.check is not None:
        done.run.check(data, done)
