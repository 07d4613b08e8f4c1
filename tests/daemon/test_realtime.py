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
