"""Real-time priority refused by the kernel: one clear warning with the fix, said in STATUS and
in the flight log, and the daemon keeps flying.

The refusal is the kernel's own: the child process runs with RLIMIT_RTPRIO 0 and (as root)
without CAP_SYS_NICE in its bounding set (``tests/support/realtime_refused.py``).
"""

from __future__ import annotations

import os

import pytest

from daemon.realtime import RealtimeResult, refusal_reason, request_realtime
from tests.support.realtime_refused import run_without_realtime


def test_refusal_reasons_name_the_missing_privilege() -> None:
    assert "LimitRTPRIO" in refusal_reason(10, 0, False, "Operation not permitted")
    assert "CAP_SYS_NICE" in refusal_reason(10, 20, False, "Operation not permitted")
    assert "budget" in refusal_reason(10, 0, True, "Operation not permitted")


def test_the_warning_says_how_to_fix_it_and_how_to_silence_it() -> None:
    result = RealtimeResult(10, False, "no CAP_SYS_NICE and RLIMIT_RTPRIO (LimitRTPRIO) is 0 < 10")
    assert result.refused and result.summary.startswith("refused (")
    for fix in ("LimitRTPRIO=20", "prlimit --rtprio=10", "cap_sys_nice", "realtime_priority: 0"):
        assert fix in result.warning
    assert RealtimeResult(0, False).summary == "off" and not RealtimeResult(0, False).refused
    assert RealtimeResult(10, True).summary == "SCHED_FIFO 10"


def test_priority_zero_leaves_the_scheduler_alone() -> None:
    before = os.sched_getscheduler(0)
    assert request_realtime(0).summary == "off"
    assert os.sched_getscheduler(0) == before


@pytest.mark.integration
def test_a_refused_priority_is_warned_once_reported_and_the_flight_goes_on() -> None:
    r = run_without_realtime()
    assert r["refused"] and r["scheduler"] == os.SCHED_OTHER
    assert len(r["warnings"]) == 1  # once, not per tick
    assert "LimitRTPRIO" in r["warnings"][0] and "realtime_priority: 0" in r["warnings"][0]
    assert r["status"] and all("real-time priority refused" in s for s in r["status"])
    assert r["log_notes"]["realtime"].startswith("refused (")
    assert r["stats_realtime"] == r["realtime"]
    assert r["states_last_40_ticks"] == ["OFFBOARD_ASSIST"]  # it keeps flying, assisted
    assert r["ticks_after_engage"] >= 25


GRANTED_CHILD = """
import json, os, threading, time
from daemon.realtime import raise_other_threads, request_realtime
ids = []
started = threading.Event()
def helper():
    ids.append(threading.get_native_id()); started.set(); time.sleep(2)
threading.Thread(target=helper, daemon=True).start()  # like MAVSDK's, started before
started.wait()
result = request_realtime(10)
raised = raise_other_threads(10) if result.granted else 0
late = []
t = threading.Thread(target=lambda: late.append(os.sched_getscheduler(0)))  # started after
t.start(); t.join()
helper = [os.sched_getscheduler(ids[0]), os.sched_getparam(ids[0]).sched_priority]
print(json.dumps({"granted": result.granted, "raised": raised, "helper": helper, "late": late[0]}))
"""


def _granted_child(code: str) -> dict:
    """Run ``code`` in a fresh interpreter (which asks for SCHED_FIFO 10 itself) and return the
    JSON its last line prints; skip where this machine refuses SCHED_FIFO."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=repo,
        env=dict(os.environ, PYTHONPATH=str(repo)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout.strip().splitlines()[-1])
    if not r["granted"]:
        pytest.skip("this machine refuses SCHED_FIFO (the refusal is tested above)")
    return r


@pytest.mark.integration
def test_a_granted_priority_lifts_the_threads_already_running_one_below() -> None:
    """MAVSDK's threads exist before the loop asks: they must not stay SCHED_OTHER."""
    r = _granted_child(GRANTED_CHILD)
    assert r["raised"] >= 1
    assert r["helper"] == [os.SCHED_FIFO, 9]  # one below the loop's 10
    assert r["late"] == os.SCHED_FIFO  # threads started afterwards inherit it


WORKER_CHILD = """
import json, os, time
from daemon.config import build_section
from daemon.realtime import request_realtime
from daemon.worker import InferenceWorker
from intent.config import EngineConfig
result = request_realtime(10)
worker = InferenceWorker(
    EngineConfig(lwpr_backend="numpy"),
    build_section("worker", {"mode": "process"}),
    period_s=0.02,
)
worker.start()  # spawned from a helper thread, which inherits the loop's SCHED_FIFO
end = time.monotonic() + 60
while not worker.ready and time.monotonic() < end:
    worker.poll(time.monotonic(), 0.5)
    time.sleep(0.02)
pid = worker._backend.proc.pid
tids = [int(t) for t in os.listdir(f"/proc/{pid}/task")]
threads = [[os.sched_getscheduler(t), os.sched_getparam(t).sched_priority] for t in tids]
worker.stop()
print(json.dumps({"granted": result.granted, "ready": worker.ready, "worker": threads,
                  "loop": os.sched_getscheduler(0)}))
"""


@pytest.mark.integration
def test_the_worker_process_runs_below_the_loop_and_mavsdk_threads() -> None:
    """Its jobs and a cold cache's compile give way to the loop (10) and MAVSDK's threads (9),
    but it stays real-time (8), above ordinary load: every thread of it, its BLAS pool too."""
    r = _granted_child(WORKER_CHILD)
    assert r["loop"] == os.SCHED_FIFO and r["ready"]
    assert len(r["worker"]) >= 1 and all(t == [os.SCHED_FIFO, 8] for t in r["worker"])
