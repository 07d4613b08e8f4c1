"""Flight log: every row lands, blocks survive SIGKILL, rotation, permissions, degraded writing."""

from __future__ import annotations

import gzip
import os
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.config import build_section
from daemon.flightlog import CORE_COLUMNS, FlightLog, read_flight_log


def _cfg(tmp_path, **kw):
    return build_section("log", {"dir": str(tmp_path / "logs"), **kw})


def _row(i):
    return {
        "t_s": i * 0.02,
        "tick": i,
        "stick_speed": 0.5,
        "stick_yaw": -0.25,
        "stick_climb": 0.0,
        "state": "OFFBOARD_ASSIST",
        "events": "a|b",
        "deadline_miss": False,
        "eng_x": i,
    }


def test_every_row_is_written_and_readable_by_plain_gzip(tmp_path):
    flog = FlightLog(_cfg(tmp_path, flush_every_ticks=7), extra_columns=["eng_x"])
    for i in range(100):
        flog.append(_row(i))
    flog.close()
    assert flog.rows_written == 100 and not flog.degraded
    [path] = flog.paths
    header, rows = read_flight_log(path)
    assert header == list(CORE_COLUMNS) + ["eng_x"]
    assert [int(r["tick"]) for r in rows] == list(range(100))
    assert rows[3]["events"] == "a|b" and rows[3]["deadline_miss"] == "0"
    with gzip.open(path, "rt") as f:  # a stock reader sees the same rows
        assert sum(1 for _ in f) == 101
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o640
    assert stat.S_IMODE(os.stat(path.parent).st_mode) == 0o750


def test_rotation_by_size_and_count(tmp_path):
    flog = FlightLog(_cfg(tmp_path, flush_every_ticks=10, max_file_mb=0.01, max_files=3))
    for i in range(3000):
        flog.append(_row(i))
    flog.close()
    assert flog.part > 3
    remaining = sorted((tmp_path / "logs").glob("flight-*.csv.gz"))
    assert len(remaining) == 3 and remaining[-1] == flog.paths[-1]
    ticks = [int(r["tick"]) for p in remaining for r in read_flight_log(p)[1]]
    assert ticks == sorted(ticks) and ticks[-1] == 2999  # the newest parts are kept, in order


def test_unwritable_directory_degrades_then_recovers(tmp_path):
    blocker = tmp_path / "logs"
    blocker.write_text("a file where the log directory should be")
    flog = FlightLog(_cfg(tmp_path, flush_every_ticks=5))
    for i in range(20):
        flog.append(_row(i))
    deadline = time.monotonic() + 5
    while flog.rows_dropped < 20 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert flog.degraded and flog.rows_dropped == 20
    blocker.unlink()
    for i in range(20, 40):
        flog.append(_row(i))
    flog.close()
    assert not flog.degraded and flog.rows_written == 20
    assert [int(r["tick"]) for r in read_flight_log(flog.paths[-1])[1]] == list(range(20, 40))


def test_sigkill_leaves_log_readable_up_to_last_block(tmp_path):
    script = textwrap.dedent(f"""
        import sys, time
        from daemon.config import build_section
        from daemon.flightlog import FlightLog
        cfg = build_section("log", {{"dir": {str(tmp_path / "logs")!r}, "flush_every_ticks": 10}})
        flog = FlightLog(cfg)
        for i in range(95):
            flog.append({{"tick": i, "t_s": i * 0.02}})
        while flog.rows_written < 90:
            time.sleep(0.005)
        print("ready", flush=True)
        time.sleep(60)
    """)
    with subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True
    ) as proc:
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    [path] = (tmp_path / "logs").glob("flight-*.csv.gz")
    _, rows = read_flight_log(path)
    assert [int(r["tick"]) for r in rows] == list(range(90))
    with open(path, "ab") as f:  # a torn final block is skipped, not fatal
        f.write(gzip.compress(b"90,1.8\n")[:-6])
    assert len(read_flight_log(path)[1]) == 90


_TIMES = st.tuples(
    st.floats(0.0, 1e6, allow_nan=False),  # t_s: up to ~11 days of flight
    st.floats(1.0e9, 4.0e9, allow_nan=False),  # wall_time_s: UNIX time, 2001..2096
)


@settings(max_examples=25, deadline=None)
@given(times=st.lists(_TIMES, min_size=1, max_size=20))
def test_time_columns_round_trip_to_a_microsecond_the_rest_stays_compact(times):
    with tempfile.TemporaryDirectory() as tmp:
        flog = FlightLog(build_section("log", {"dir": tmp, "flush_every_ticks": 7}))
        now = time.time()
        rows = [(now - 3.0, now)] + [(t, w) for t, w in times] + [(np.float64(0.1), now + 1e-6)]
        for i, (t_s, wall_s) in enumerate(rows):
            flog.append({"tick": i, "t_s": t_s, "wall_time_s": wall_s, "stick_speed": 0.1 + 0.2})
        flog.close()
        [path] = flog.paths
        _, read = read_flight_log(Path(path))
    assert len(read) == len(rows)
    for (t_s, wall_s), r in zip(rows, read, strict=True):
        assert abs(float(r["t_s"]) - t_s) <= 1e-6
        assert abs(float(r["wall_time_s"]) - wall_s) <= 1e-6
        assert r["stick_speed"] == "0.3"  # other floats keep 9 significant digits
