"""The live status file (daemon/livestatus.py) and its reader (`teleopd status`): the last-minute
numbers from tick rows, the file's modes, staleness and exit codes; on real files."""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from daemon.cli import main
from daemon.commands.status import STALE_S, find_status, read_status, render, status_dir
from daemon.livestatus import SNAPSHOT_KEYS, STATUS_FILE, WINDOW_S, LiveStatus

RATE_HZ = 50.0


def _row(tick: int, **values) -> dict:
    row = {
        "tick": tick,
        "t_s": tick / RATE_HZ,
        "lag_ms": 0.1 * (tick % 7),
        "deadline_miss": tick % 100 == 0,
        "worker_restarts": tick // 2000,
        "infer_us": 1000.0 + tick % 13,
        "state": "OFFBOARD_ASSIST",
        "assist_on": True,
        "link_ok": True,
        "flight_mode": "OFFBOARD",
        "armed": True,
        "stick_connected": True,
        "stick_usable": True,
    }
    row.update(values)
    return row


def test_snapshot_covers_the_last_minute_of_rows(tmp_path):
    status = LiveStatus(tmp_path / "run", RATE_HZ, log_file=lambda: "/logs/flight-x-001.csv.gz")
    rows = [_row(t) for t in range(5000)]  # 100 s: the window keeps the last 60 s
    for row in rows:
        status.listener(row)
    snap = status.snapshot()
    last = rows[-1]["t_s"]
    window = [r for r in rows if r["t_s"] > last - WINDOW_S]
    assert tuple(snap) == SNAPSHOT_KEYS
    assert snap["tick"] == 4999 and snap["t_s"] == last
    assert snap["deadline_misses_1min"] == sum(r["deadline_miss"] for r in window) == 30
    assert snap["deadline_misses_total"] == 50
    assert snap["worker_restarts_1min"] == 1 and snap["worker_restarts_total"] == 2
    lag = np.array([r["lag_ms"] for r in window])
    assert snap["lag_ms_p99_1min"] == pytest.approx(np.percentile(lag, 99))
    assert snap["lag_ms_max_1min"] == pytest.approx(0.6)
    assert snap["infer_us_p50_1min"] == pytest.approx(np.median([r["infer_us"] for r in window]))
    assert snap["tick_rate_hz"] == pytest.approx(RATE_HZ)
    assert snap["log_file"] == "/logs/flight-x-001.csv.gz"
    assert "OFFBOARD_ASSIST" in render({**snap, "age_s": 0.1})[0]


def test_the_file_is_written_with_group_read_only_and_removed_at_close(tmp_path):
    run_dir = tmp_path / "run"
    status = LiveStatus(run_dir, RATE_HZ, interval_s=0.02).start()
    assert status.snapshot() is None
    status.listener(_row(1))
    end = time.monotonic() + 5
    while status.writes < 2:
        assert time.monotonic() < end
        time.sleep(0.01)
    assert (run_dir.stat().st_mode & 0o777) == 0o750
    assert ((run_dir / STATUS_FILE).stat().st_mode & 0o777) == 0o640
    assert read_status(str(run_dir))["tick"] == 1
    assert [p.name for p in run_dir.iterdir()] == [STATUS_FILE]  # no temporary left behind
    status.close()
    assert not (run_dir / STATUS_FILE).exists()


def test_close_leaves_a_file_another_service_took_over(tmp_path):
    status = LiveStatus(tmp_path, RATE_HZ)
    status.listener(_row(1))
    status.write()
    path = tmp_path / STATUS_FILE
    path.write_text(json.dumps({**json.loads(path.read_text()), "pid": os.getpid() + 1}))
    status.close()
    assert path.exists()


def test_status_exits_1_without_a_service_and_on_a_stale_file(tmp_path, capsys):
    assert main(["status", "--dir", str(tmp_path)]) == 1
    assert "no teleopd service is running" in capsys.readouterr().err
    status = LiveStatus(tmp_path, RATE_HZ)
    status.listener(_row(3))
    status.write()
    assert main(["status", "--json", "--dir", str(tmp_path)]) == 0
    assert json.loads(capsys.readouterr().out)["tick"] == 3
    old = json.loads((tmp_path / STATUS_FILE).read_text())
    old["updated_unix_s"] -= STALE_S + 1
    (tmp_path / STATUS_FILE).write_text(json.dumps(old))
    snap, why = find_status(str(tmp_path), {})
    assert snap is None and "s old" in why
    assert main(["status", "--dir", str(tmp_path)]) == 1
    (tmp_path / STATUS_FILE).write_text("[1, 2]")
    assert main(["status", "--dir", str(tmp_path)]) == 1
    assert "not a teleopd status snapshot" in capsys.readouterr().err


def test_the_service_writes_where_systemd_says_else_in_a_private_directory(tmp_path):
    assert status_dir({"RUNTIME_DIRECTORY": str(tmp_path)}) == str(tmp_path)
    xdg = tmp_path / "xdg"
    xdg.mkdir()
    assert status_dir({"XDG_RUNTIME_DIR": str(xdg)}) in (
        "/run/teleopd",  # only where systemd made it
        str(xdg / "teleopd"),
    )
