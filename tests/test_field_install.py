"""The README's field install (`python3 -m venv` + `pip install -c constraints.txt -e .`, no
extras) runs the commands the README names: the flight report among them (it once died there
with a matplotlib traceback), and a part taken away afterwards gets one clear line."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.synthetic_flight import write_synthetic_flight

REPO = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.field_install, pytest.mark.xdist_group("field_install")]


def _base_python() -> str:
    """The interpreter a README reader starts from (not this test's venv)."""
    return getattr(sys, "_base_executable", None) or shutil.which("python3") or sys.executable


@pytest.fixture(scope="module")
def field_venv(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("field") / "venv"
    subprocess.run([_base_python(), "-m", "venv", str(venv)], check=True, timeout=120)
    install = subprocess.run(
        [str(venv / "bin" / "pip"), "install", "--quiet", "-c", "constraints.txt", "-e", "."],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    return venv


def _teleopd(venv: Path, *argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(venv / "bin" / "teleopd"), *argv],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env={"PATH": "/usr/bin:/bin", "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"},
    )


def test_the_field_install_writes_a_flight_report(field_venv, tmp_path):
    flight = write_synthetic_flight(tmp_path / "logs", 30.0)
    out = tmp_path / "report.html"
    done = _teleopd(field_venv, "report", str(flight["paths"][0]), "-o", str(out))
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    assert "<img" in page and "data:image/png;base64," in page
    assert "Traceback" not in done.stderr


def test_the_field_install_runs_the_other_commands_it_is_told_about(field_venv):
    for argv in (
        ("--help",),
        ("check-config", "configs/sim.yaml"),
        ("joysticks", "--json"),
        ("experiment", "--help"),
        ("status", "--json"),
    ):
        done = _teleopd(field_venv, *argv)
        assert "Traceback" not in done.stderr, (argv, done.stderr)
        assert done.returncode in (0, 1), (argv, done.returncode, done.stderr)


def test_a_missing_part_gets_one_clear_line_not_a_traceback(field_venv, tmp_path):
    """Run last in this module: it takes matplotlib out of the field venv."""
    subprocess.run(
        [str(field_venv / "bin" / "pip"), "uninstall", "--quiet", "-y", "matplotlib"],
        check=True,
        timeout=120,
    )
    flight = write_synthetic_flight(tmp_path / "logs", 10.0)
    done = _teleopd(field_venv, "report", str(flight["paths"][0]), "-o", str(tmp_path / "r.html"))
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    [line] = done.stderr.strip().splitlines()
    assert "'matplotlib'" in line and "pip install -c constraints.txt matplotlib" in line
