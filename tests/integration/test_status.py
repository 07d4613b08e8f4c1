"""`teleopd status` against a flying `teleopd sim` in the background: the status file under the
runtime directory (modes), `--json` answers quickly and its numbers are the flight log's, the
human view and `--watch`, and exit 1 once no service runs."""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from daemon.commands.status import find_status
from daemon.config import SIM_CONFIG_PATH
from daemon.flightlog import read_flight_log
from daemon.livestatus import STATUS_FILE, WINDOW_S

pytestmark = [pytest.mark.integration, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]
TELEOPD = [sys.executable, "-m", "daemon.cli"]


def _timed(cmd: list[str], env: dict) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=30)
    return time.perf_counter() - t0, proc


def _wait_until_offboard(sim: subprocess.Popen, run_dir: Path, env: dict[str, str]) -> None:
    """Wait (90 s at most) for the sim's status to say it flies offboard; fail if the sim ends
    first."""
    end = time.monotonic() + 90
    while True:
        assert sim.poll() is None, sim.stderr.read()
        assert time.monotonic() < end, "the sim never engaged"
        snap, _ = find_status(str(run_dir), env)
        if snap is not None and snap["state"].startswith("OFFBOARD"):
            return
        time.sleep(0.2)


def _assert_the_human_and_watch_views(env: dict[str, str]) -> None:
    """``teleopd status`` names the state and the flight log; ``--watch`` redraws until SIGINT
    and exits 0."""
    human = subprocess.run(
        [*TELEOPD, "status"], env=env, cwd=REPO, capture_output=True, text=True, timeout=30
    )
    assert human.returncode == 0 and "OFFBOARD" in human.stdout and "flight log" in human.stdout
    watch = subprocess.Popen(
        [*TELEOPD, "status", "--watch"], env=env, cwd=REPO, stdout=subprocess.PIPE, text=True
    )
    try:
        time.sleep(2.5)
        watch.send_signal(signal.SIGINT)
        frames = watch.communicate(timeout=10)[0]
    finally:  # a watch that did not end is not left running into the next test
        if watch.poll() is None:
            watch.kill()
            watch.wait()
    assert watch.returncode == 0
    assert frames.count("teleopd  OFFBOARD") >= 2  # redrawn (not a tty: one frame a block)


def _assert_the_snapshot_is_the_log(
    snap: dict, rows: list[dict], by_tick: dict[int, dict], path: Path
) -> None:
    """One status snapshot's numbers are the flight log's at its tick (and over the minute's
    window before it)."""
    row = by_tick[snap["tick"]]
    assert snap["log_file"] == str(path)
    assert snap["state"] == row["state"] and float(row["t_s"]) == snap["t_s"]
    assert snap["assist_on"] == (row["assist_on"] == "1")
    assert snap["flight_mode"] == row["flight_mode"] and snap["armed"] == (row["armed"] == "1")
    assert snap["link_ok"] == (row["link_ok"] == "1")
    assert snap["stick_connected"] == (row["stick_connected"] == "1")
    window = [
        r for r in rows if snap["t_s"] - WINDOW_S < float(r["t_s"]) <= snap["t_s"] and "lag_ms" in r
    ]
    upto = [r for r in rows if int(r["tick"]) <= snap["tick"]]
    assert snap["deadline_misses_1min"] == sum(r["deadline_miss"] == "1" for r in window)
    assert snap["deadline_misses_total"] == sum(r["deadline_miss"] == "1" for r in upto)
    restarts = [int(r["worker_restarts"]) for r in window]
    assert snap["worker_restarts_1min"] == restarts[-1] - restarts[0]
    lag = np.array([float(r["lag_ms"]) for r in window])
    assert snap["lag_ms_p99_1min"] == pytest.approx(np.percentile(lag, 99), rel=1e-6)
    assert snap["lag_ms_max_1min"] == pytest.approx(lag.max(), rel=1e-6)
    infer = np.array([float(r["infer_us"]) for r in window])
    assert snap["infer_us_p50_1min"] == pytest.approx(np.median(infer), rel=1e-6, abs=1e-3)
    span_s = float(window[-1]["t_s"]) - float(window[0]["t_s"])
    assert snap["tick_rate_hz"] == pytest.approx((len(window) - 1) / span_s, rel=1e-6)
    assert 40.0 < snap["tick_rate_hz"] <= 50.5


def test_status_of_a_flying_sim_answers_fast_and_matches_the_flight_log(tmp_path):
    run_dir = tmp_path / "run"
    cfg = yaml.safe_load(SIM_CONFIG_PATH.read_text())
    cfg["log"]["dir"] = str(tmp_path / "logs")
    cfg["worker"]["mode"] = "thread"
    cfg["sim"]["takeoff_alt_m"] = 2.0
    config = tmp_path / "sim.yaml"
    config.write_text(yaml.safe_dump(cfg))
    env = dict(os.environ, RUNTIME_DIRECTORY=str(run_dir))
    env.pop("XDG_RUNTIME_DIR", None)
    sim = subprocess.Popen(
        [*TELEOPD, "sim", "--config", str(config), "--duration", "12", "--quiet"],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    snapshots, status_s, bare_s = [], [], []
    try:
        _wait_until_offboard(sim, run_dir, env)
        assert (run_dir.stat().st_mode & 0o777) == 0o750
        assert ((run_dir / STATUS_FILE).stat().st_mode & 0o777) == 0o640
        for _ in range(5):  # alternate: the interpreter's own start, then the status command
            t_bare, _ = _timed([sys.executable, "-c", "pass"], env)
            t_status, proc = _timed([*TELEOPD, "status", "--json"], env)
            assert proc.returncode == 0, proc.stderr
            bare_s.append(t_bare)
            status_s.append(t_status)
            snapshots.append(json.loads(proc.stdout))
            t0 = time.perf_counter()
            snap, where = find_status(None, env)
            read_ms = (time.perf_counter() - t0) * 1e3
            assert snap is not None and where == str(run_dir)
            time.sleep(0.5)
        _assert_the_human_and_watch_views(env)
        _, err = sim.communicate(timeout=120)
        assert sim.returncode == 0, err
    finally:
        if sim.poll() is None:
            sim.kill()
        sim.communicate()
    # measured, not asserted (house rule: no timed tests; this box's speed swings 2-3x): the
    # command's wall time against the bare interpreter start, alternated, and the read itself
    figures = {
        "status_json_median_ms": round(statistics.median(status_s) * 1e3, 1),
        "bare_python_median_ms": round(statistics.median(bare_s) * 1e3, 1),
        "in_process_read_ms": round(read_ms, 3),
        "loadavg": Path("/proc/loadavg").read_text().split()[:3],
    }
    print(json.dumps(figures))

    # the service is gone: no status file, exit 1 with a reason
    # (asked of its own directory: the default search would also find any other teleopd
    # flying on this machine, e.g. another test run's, through /tmp/teleopd-<uid>)
    gone = subprocess.run(
        [*TELEOPD, "status", "--json", "--dir", str(run_dir)],
        env=env,
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert gone.returncode == 1 and "no teleopd service is running" in gone.stderr
    assert not (run_dir / STATUS_FILE).exists()

    # every snapshot's numbers are the flight log's at that tick
    [path] = sorted((tmp_path / "logs").glob("flight-*.csv.gz"))
    _, rows = read_flight_log(path)
    by_tick = {int(r["tick"]): r for r in rows}
    for snap in snapshots:
        _assert_the_snapshot_is_the_log(snap, rows, by_tick, path)
