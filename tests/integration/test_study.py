"""`teleopd study` end to end: the simulated pilot flies a whole blind study through an SDL
virtual joystick (the dummy video driver, the window in its own process), against the mock
autopilot with the real daemon; the report is built and opened in headless Chromium; a study
killed mid-trial resumes, flying the killed trial again and touching nothing else."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from daemon.flightlog import read_flight_log
from lab.study.order import trial_plan
from lab.study.studyfile import load_study
from tests.daemon.test_report import _CHECKER, CHROMIUM, _chromium, _console

# their assertions (files, order, counts, what was flown) hold beside another test's load: they
# run on the general worker, off the real-time one's critical path (tests/conftest.py)
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]
REPO = Path(__file__).resolve().parents[2]

STUDY = """\
study: {name: e2e, seed: 5}
course: {path: circle, params: {radius_m: 0.4}, laps: 1, time_limit_s: 3.0, gates: 3}
conditions: [raw, adaptive]
trials: {per_condition: 2, practice: 0, rest_s: 0.2}
ratings: {enabled: %s}
vehicle: {takeoff_alt_m: 1.0}
"""


def _env() -> dict[str, str]:
    return {**os.environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


def _study(tmp_path: Path, ratings: bool) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(STUDY % ("true" if ratings else "false"))
    return path


def _teleopd(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "daemon.cli", *args],
        cwd=REPO, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True, **kw,
    )  # fmt: skip


def _finish(proc: subprocess.Popen, timeout_s: float = 300.0) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"teleopd study did not finish in {timeout_s} s:\n{err[-3000:]}")
    return proc.returncode, out, err


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_a_headless_study_end_to_end_with_its_report_in_chromium(tmp_path: Path) -> None:
    study_file = _study(tmp_path, ratings=True)
    proc = _teleopd(
        "study", str(study_file), "--participant", "P01", "--index", "1",
        "--out", str(tmp_path / "studies"), "--pilot", "sim",
    )  # fmt: skip
    code, out, err = _finish(proc)
    assert code == 0, err[-3000:]
    folder = tmp_path / "studies" / "P01"
    # the study file as used, the order from the seed and the index
    assert (folder / "study.yaml").read_text() == study_file.read_text()
    study, _ = load_study(study_file)
    planned = [t.as_dict() for t in trial_plan(study, 1)]
    assert json.loads((folder / "order.json").read_text()) == planned
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["blind"] is True and manifest["pilot"] == "sim"
    assert [t["condition"] for t in manifest["trials"]] == [t["condition"] for t in planned]
    assert [t["status"] for t in manifest["trials"]] == ["complete"] * 4
    # blind: no condition name reaches the terminal (the states are upper case)
    assert "adaptive" not in err and " raw" not in err
    ratings = (folder / "ratings.csv").read_text().splitlines()
    assert len(ratings) == 1 + 4 * 2
    for entry in manifest["trials"]:
        trial_dir = folder / entry["dir"]
        info = json.loads((trial_dir / "trial.json").read_text())
        assert info["status"] == "complete" and info["condition"] == entry["condition"]
        assert set(info["ratings"]) == {"smooth", "in_control"}
        assert all(1 <= v <= 7 for v in info["ratings"].values())
        assert info["offboard_ticks"] > 50 and info["path_rms_m"] < 1.0
        (log,) = trial_dir.glob("flight-*.csv.gz")
        _, rows = read_flight_log(log)  # the daemon's own format
        flown = [r for r in rows if r["state"].startswith("OFFBOARD")]
        assert len(flown) >= info["offboard_ticks"]
        wanted = "OFFBOARD_ASSIST" if entry["condition"] == "adaptive" else "OFFBOARD_RAW"
        assert {r["state"] for r in flown} == {wanted}
        if entry["condition"] == "adaptive":  # the worker was ready before the engage
            assert sum(r["assisted"] == "1" for r in flown) > 0.5 * len(flown)
        sticks = (trial_dir / "sticks.csv").read_text().splitlines()
        assert len(sticks) == 1 + info["offboard_ticks"]

    page, data = tmp_path / "report.html", tmp_path / "report.json"
    rep = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "study", "report", str(folder), "-o", str(page),
         "--json", str(data)],
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert rep.returncode == 0, rep.stderr
    summary = json.loads(data.read_text())
    assert set(summary["conditions"]) == {"raw", "adaptive"}
    for c in summary["conditions"].values():
        assert c["trials"] == 2 and len(c["jse_cmd"]) == 2
        assert set(c["ratings"]) == {"smooth", "in_control"}
    paired = summary["paired"]["adaptive_vs_raw"]["jse_cmd"]
    assert paired["pairs"] == 2 and paired["ratio"] is not None
    assert set(summary["replay"]["P01"]["conditions"]) >= {"raw", "adaptive"}
    assert summary["replay"]["P01"]["sweeps"]
    if CHROMIUM is None:
        pytest.skip("no chromium on this machine (Debian: apt-get install chromium)")
    plain = _chromium(page.as_uri(), tmp_path / "profile-1", "--dump-dom")
    assert plain.returncode == 0, plain.stderr[-2000:]
    assert _console(plain.stderr) == [], _console(plain.stderr)
    assert plain.stdout.count("data:image/png;base64,") == 3
    assert "Paired against the baseline" in plain.stdout
    nonce = uuid.uuid4().hex
    text = page.read_text().replace(
        "default-src 'none';", f"default-src 'none'; script-src 'nonce-{nonce}';"
    )
    checked = tmp_path / "checked.html"
    checked.write_text(text.replace("</body>", _CHECKER.format(nonce=nonce) + "</body>"))
    run = _chromium(checked.as_uri(), tmp_path / "profile-2", "--dump-dom")
    messages = _console(run.stderr)
    assert len(messages) == 1 and '"REPORT-FIGURES 3/3"' in messages[0], messages


def test_a_study_killed_mid_trial_resumes_and_changes_nothing_else(tmp_path: Path) -> None:
    study_file = _study(tmp_path, ratings=False)
    folder = tmp_path / "studies" / "P02"
    proc = _teleopd(
        "study", str(study_file), "--participant", "P02", "--index", "0",
        "--out", str(tmp_path / "studies"), "--pilot", "sim", "--quiet",
    )  # fmt: skip
    deadline = time.monotonic() + 240
    killed_at = None
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
        try:
            trials = json.loads((folder / "manifest.json").read_text())["trials"]
        except (OSError, ValueError):
            continue
        second = trials[1]
        logs = list((folder / second["dir"]).glob("flight-*.csv.gz"))
        if second["status"] == "running" and logs:
            _, rows = read_flight_log(logs[0])
            if any(r["state"].startswith("OFFBOARD") for r in rows):
                os.killpg(proc.pid, signal.SIGKILL)  # a crash in the middle of trial 2
                killed_at = second["number"]
                break
    proc.communicate(timeout=30)
    assert killed_at == 2, "trial 2 never got into offboard"
    before = _digest(folder)
    first_files = {k: v for k, v in before.items() if k.startswith("trial-001/")}
    killed_files = {k: v for k, v in before.items() if k.startswith("trial-002/")}
    assert "trial-001/trial.json" in first_files and killed_files

    resumed = _teleopd("study", "--resume", str(folder), "--quiet")
    code, _, err = _finish(resumed)
    assert code == 0, err[-3000:]
    after = _digest(folder)
    # trial 1 (complete before the kill) is untouched, byte for byte
    assert {k: after[k] for k in first_files} == first_files
    # the killed attempt is kept as it was, beside the trial flown again
    moved = {k.replace("trial-002/", "trial-002.attempt-1/"): v for k, v in killed_files.items()}
    assert {k: after.get(k) for k in moved} == moved
    manifest = json.loads((folder / "manifest.json").read_text())
    assert [t["status"] for t in manifest["trials"]] == ["complete"] * 4
    assert [t["attempts"] for t in manifest["trials"]] == [1, 2, 1, 1]
    assert json.loads((folder / "trial-002" / "trial.json").read_text())["status"] == "complete"
    assert (folder / "study.yaml").read_text() == study_file.read_text()
    again = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "study", "--resume", str(folder)],
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert again.returncode == 0 and "every trial is complete" in again.stderr
    assert _digest(folder) == after
