"""The lab's fault plan: checked like a config section, its seams fire once at their ticks."""

from __future__ import annotations

import time

import pytest

from daemon.config import ConfigError
from lab.faultplan import FAULT_KEYS, FaultPlan


def test_off_by_default_and_every_seam_does_nothing():
    plan = FaultPlan()
    t0 = time.monotonic()
    for tick in range(50):
        plan.on_tick(tick)
        plan.before_prepare(tick, in_process=False)
    assert time.monotonic() - t0 < 0.05
    assert set(FAULT_KEYS) == {f for f in FaultPlan.__dataclass_fields__}


def test_from_mapping_names_the_key_and_what_is_allowed():
    with pytest.raises(ConfigError, match=r"faults\.loop_stall_ms"):
        FaultPlan.from_mapping({"loop_stall_ms": -5.0})
    with pytest.raises(ConfigError, match=r"faults\.bogus: unknown key; allowed keys are"):
        FaultPlan.from_mapping({"bogus": 1})
    assert FaultPlan.from_mapping({"worker_delay_ms": 40}).worker_delay_ms == 40.0


def test_the_crash_fires_at_its_tick_and_a_replacement_is_disarmed():
    plan = FaultPlan(
        worker_crash_at_tick=3, worker_delay_ms=20.0, worker_delay_from_tick=1, worker_delay_ticks=1
    )
    plan.before_prepare(2, in_process=False)  # before the crash tick, outside the delay window
    with pytest.raises(RuntimeError, match="injected worker crash at tick 4"):
        plan.before_prepare(4, in_process=False)  # the first job at or after its tick
    assert plan.worker_delay_s(1) == pytest.approx(0.02) and plan.worker_delay_s(2) == 0.0
    replacement = plan.armed_after(4)
    assert replacement.worker_crash_at_tick == -1
    replacement.before_prepare(5, in_process=False)
    assert plan.armed_after(2) == plan  # not reached yet: still armed
