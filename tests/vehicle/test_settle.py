"""The settled-vehicle judgement (vehicle.settle) and its clock (daemon.engage), without I/O."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from daemon.engage import EngageSettle
from vehicle.settle import MOTION_FILTER_S, SettleLimits, low_pass, motion, unsettled_reason
from vehicle.state import VehicleState

LIMITS = SettleLimits(max_speed_m_s=0.2, max_rate_rad_s=0.2)
CONTROL = SimpleNamespace(engage_max_speed_m_s=0.2, engage_max_rate_rad_s=0.2, engage_settle_s=0.5)


def drifting(ve_m_s: float = 0.0, yaw_rate_rad_s: float = 0.0) -> VehicleState:
    return VehicleState(vel_ned_m_s=[0.0, ve_m_s, 0.0], yaw_rate_rad_s=yaw_rate_rad_s)


def test_motion_within_limits_is_settled_and_beyond_says_what_moves():
    assert unsettled_reason(motion(drifting(0.15, 0.1)), LIMITS) is None
    assert unsettled_reason(motion(drifting(0.35)), LIMITS) == "moving 0.35 m/s"
    assert unsettled_reason(motion(drifting(0.0, -0.3)), LIMITS) == "rotating 0.30 rad/s"
    nan = motion(drifting(0.0))
    nan[0] = math.nan
    assert unsettled_reason(nan, LIMITS) == "no finite velocity or rates"


def test_low_pass_follows_with_its_time_constant_and_restarts_from_non_finite():
    x = np.ones(6)
    assert np.array_equal(low_pass(None, x, 0.02), x)
    y = low_pass(np.zeros(6), x, MOTION_FILTER_S)
    assert y == pytest.approx(np.full(6, 1.0 - math.exp(-1.0)))
    assert np.array_equal(low_pass(np.full(6, math.nan), x, 0.02), x)


def test_gyro_noise_alone_does_not_count_as_rotation():
    """Single samples at +-0.3 rad/s alternating (noise, as PX4 SIH's hover shows) filter to ~0."""
    settle = EngageSettle(CONTROL)
    settled = [settle.observe(drifting(0.0, 0.3 if i % 2 else -0.3), i * 0.02) for i in range(100)]
    assert settled[-1] and settle.reason is None


def test_settled_only_after_staying_steady_for_engage_settle_s():
    settle = EngageSettle(CONTROL)
    t = 0.0
    for _ in range(100):  # drifting at 0.4 m/s: never settled
        assert not settle.observe(drifting(0.4), t)
        t += 0.02
    assert settle.reason.startswith("moving")
    # it stops: the filter takes a few tenths, then 0.5 s steady
    first = None
    for _ in range(200):
        if settle.observe(drifting(0.0), t) and first is None:
            first = t
        t += 0.02
    assert first is not None and 0.5 <= first - 2.0 <= 0.5 + 5 * MOTION_FILTER_S
    # one gust resets the clock
    for _ in range(25):
        settle.observe(drifting(0.6), t)
        t += 0.02
    assert not settle.observe(drifting(0.0), t)


def test_a_press_waits_keeps_its_first_time_and_is_cancelled():
    settle = EngageSettle(CONTROL)
    assert not settle.pending and settle.waited_s(5.0) == 0.0
    settle.request(1.0)
    settle.request(2.0)  # pressed again while waiting: still the first press's clock
    assert settle.pending and settle.waited_s(4.0) == 3.0
    settle.cancel()
    assert not settle.pending
