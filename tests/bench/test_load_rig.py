"""The load rig of ``teleopd bench daemon --load N --io-load``: real child processes at normal
priority, bounded in time, stopped with the bench, never left running."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bench.load import BackgroundLoad

REPO = Path(__file__).resolve().parents[2]


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_hogs_and_writer_run_at_normal_priority_and_stop_with_the_rig() -> None:
    with BackgroundLoad(cpu_hogs=2, io_load=True, max_s=30.0) as load:
        time.sleep(1.5)
        pids = [p.pid for p in load._procs]
        assert load.running == 3
        for pid in pids:
            assert os.sched_getscheduler(pid) == os.SCHED_OTHER
            assert os.getpriority(os.PRIO_PROCESS, pid) == 0
        tmp = load._dir
        assert tmp is not None and os.path.isdir(tmp)
    assert load.running == 0 and not any(_alive(pid) for pid in pids)
    assert not os.path.exists(tmp)  # the writer's directory is gone
    report = load.report()
    assert report["cpu_hogs"] == 2 and report["io_load"]
    assert report["io"]["fsyncs"] > 0 and report["io"]["bytes_written"] >= 1 << 20
    assert report["loadavg_before"] and report["loadavg_after"]


def test_children_end_by_themselves_after_max_s() -> None:
    load = BackgroundLoad(cpu_hogs=1, io_load=True, max_s=1.0).start()
    try:
        deadline = time.monotonic() + 10.0
        while load.running and time.monotonic() < deadline:
            time.sleep(0.1)
        assert load.running == 0  # bounded in time, without being told
    finally:
        load.stop()


def test_children_die_with_a_killed_bench() -> None:
    code = (
        "import json, time; from bench.load import BackgroundLoad\n"
        "load = BackgroundLoad(cpu_hogs=2, io_load=True, max_s=60.0).start()\n"
        "print(json.dumps([p.pid for p in load._procs]), flush=True); time.sleep(60)\n"
    )
    parent = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=subprocess.PIPE,
        text=True,
    )
    pids = json.loads(parent.stdout.readline())
    assert all(_alive(pid) for pid in pids)
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    parent.stdout.close()
    deadline = time.monotonic() + 5.0
    while any(_alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in pids)


def test_bad_load_counts_are_refused() -> None:
    with pytest.raises(ValueError, match="--load"):
        BackgroundLoad(cpu_hogs=-1)
    cmd = [sys.executable, "-m", "daemon.cli", "bench", "daemon", "--load", "-3"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "--load" in proc.stderr
