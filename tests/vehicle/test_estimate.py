"""The estimator-error model (vehicle/estimate.py) against the PX4 SITL ULog figures it fits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle.estimate import EstimateErrorParams, EstimateErrors
from vehicle.mock.config import MockConfig
from vehicle.state import VehicleState

TRUTH = VehicleState.from_ned(
    roll_rad=0.05,
    pitch_rad=-0.04,
    yaw_rad=3.1,
    roll_rate_rad_s=0.1,
    pitch_rate_rad_s=0.0,
    yaw_rate_rad_s=0.5,
    vel_ned_m_s=(0.3, -0.2, 0.05),
    pos_ned_m=(1.0, 2.0, -3.0),
    timestamp_s=7.0,
)


def _errors(params: EstimateErrorParams, seed: int, seconds: float, dt_s: float = 0.004):
    est = EstimateErrors(params, seed=seed)
    rows = []
    every = int(round(0.02 / dt_s))
    for k in range(int(seconds / dt_s)):
        est.advance(0.7 + 0.001 * k, dt_s)
        if k % every == 0:
            s = est.apply(TRUTH)
            rows.append(
                [s.roll_rad - TRUTH.roll_rad, *(s.vel_ned_m_s[:2] - TRUTH.vel_ned_m_s[:2])]
                + list(s.pos_ned_m[:2] - TRUTH.pos_ned_m[:2])
            )
    return np.array(rows)


def test_no_errors_reports_the_truth():
    est = EstimateErrors(EstimateErrorParams.none(), seed=1)
    est.advance(0.0, 0.5)
    assert est.apply(TRUTH) is TRUTH


@pytest.fixture(scope="module")
def px4_errors() -> np.ndarray:
    return _errors(EstimateErrorParams.px4_ekf2(), seed=2, seconds=400.0)


def test_px4_errors_have_the_ulogs_size(px4_errors):
    roll, vn, ve, pn, pe = px4_errors.T
    assert 0.5 <= math.degrees(roll.std()) <= 0.9  # ULog: 0.76 / 0.67 deg
    for v in (vn, ve):
        assert 0.15 <= v.std() <= 0.25  # ULog: 0.204 / 0.197 m/s
        assert 0.008 <= np.diff(v).std() <= 0.013  # ULog: 0.0103 m/s per 20 ms
    for p in (pn, pe):
        assert 0.10 <= p.std() <= 0.20  # ULog: 0.155 / 0.150 m


def test_px4_velocity_error_correlation(px4_errors):
    v = px4_errors[:, 1]

    def ac(lag: int) -> float:
        return float(np.corrcoef(v[:-lag], v[lag:])[0, 1])

    # ULog: 0.95 / 0.89 / 0.74 after 0.4 / 0.8 / 1.6 s (50 Hz samples)
    assert ac(20) == pytest.approx(0.95, abs=0.04)
    assert ac(40) == pytest.approx(0.89, abs=0.05)
    assert ac(80) == pytest.approx(0.74, abs=0.08)


def test_seeded_and_deterministic():
    a = _errors(EstimateErrorParams.px4_ekf2(), seed=5, seconds=2.0)
    b = _errors(EstimateErrorParams.px4_ekf2(), seed=5, seconds=2.0)
    c = _errors(EstimateErrorParams.px4_ekf2(), seed=6, seconds=2.0)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_errors_decay_on_the_ground():
    est = EstimateErrors(EstimateErrorParams.px4_ekf2(), seed=3)
    for _ in range(2500):
        est.advance(0.0, 0.004)
    assert max(abs(x) for x in est.attitude_error_rad) > 1e-4
    for _ in range(500):
        est.advance(0.0, 0.004, airborne=False)
    s = est.apply(TRUTH)
    assert np.allclose(s.vel_ned_m_s, TRUTH.vel_ned_m_s, atol=1e-3)
    assert abs(s.roll_rad - TRUTH.roll_rad) < 1e-4


def test_apply_keeps_rates_height_and_wraps_yaw():
    est = EstimateErrors(EstimateErrorParams.px4_ekf2(), seed=4)
    for _ in range(500):
        est.advance(0.0, 0.004)
    s = est.apply(TRUTH)
    assert (s.roll_rate_rad_s, s.yaw_rate_rad_s) == (TRUTH.roll_rate_rad_s, TRUTH.yaw_rate_rad_s)
    assert s.pos_ned_m[2] == TRUTH.pos_ned_m[2] and s.vel_ned_m_s[2] == TRUTH.vel_ned_m_s[2]
    assert -math.pi <= s.yaw_rad <= math.pi
    # the body velocity follows the reported attitude and NED velocity
    assert np.isfinite(s.vel_body_m_s).all()


def test_from_mapping():
    assert EstimateErrorParams.from_mapping({}) == EstimateErrorParams.none()
    assert (
        EstimateErrorParams.from_mapping({"preset": "px4_ekf2"}) == EstimateErrorParams.px4_ekf2()
    )
    custom = EstimateErrorParams.from_mapping({"preset": "px4_ekf2", "tilt_error_sd_rad": 0.02})
    assert custom.tilt_error_sd_rad == 0.02 and custom.velocity_noise_m_s1_5 == 0.073
    with pytest.raises(ValueError, match="estimate.preset"):
        EstimateErrorParams.from_mapping({"preset": "ekf3"})
    with pytest.raises(ValueError, match="estimate.tilt_error_sd_rad"):
        EstimateErrorParams(tilt_error_sd_rad=-1.0)
    with pytest.raises(ValueError, match=r"mock\.estimate_errors: value .* expected one of"):
        MockConfig(estimate_errors="ekf3")


@pytest.mark.parametrize(
    "autopilot, preset, errors",
    [("px4", "px4_ekf2", True), ("px4", "none", False), ("ardupilot", "none", False)],
)
def test_mock_streams_its_estimate_in_the_air(autopilot, preset, errors):
    """The mock streams the truth unless asked for PX4's estimate errors."""
    from vehicle.mock.faults import FaultState
    from vehicle.mock.record import SetpointRecord
    from vehicle.mock.runner import FLAVOURS

    cfg = MockConfig(autopilot=autopilot, estimate_errors=preset)
    assert MockConfig(autopilot=autopilot).estimate_errors == "none"
    core = FLAVOURS[autopilot](cfg, FaultState(cfg.faults), SetpointRecord(), 0.0)
    core.step(0.004, 0.004)
    assert np.array_equal(core.state.vel_ned_m_s, core.true_state.vel_ned_m_s)  # on the ground
    core.vehicle.reset(pos_ned_m=(0.0, 0.0, -5.0))
    core.set_armed(True)
    for k in range(1000):
        core.step(0.004, 0.004 * (k + 2))
    moved = not np.allclose(core.state.vel_ned_m_s, core.true_state.vel_ned_m_s, atol=1e-6)
    assert moved is errors
