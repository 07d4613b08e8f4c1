"""Quadrotor dynamics: hover, calibrated rate response, no drift, ground contact, sub-stepping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle.dynamics import Quadrotor, QuadrotorParams
from vehicle.state import GRAVITY_M_S2, RateSetpoint, VehicleState

DT_S = 0.004  # the mock's and the sim's 250 Hz tick


def fly(quad: Quadrotor, setpoint: RateSetpoint, seconds: float, dt_s: float = DT_S) -> list:
    """Hold one setpoint and return the state after every tick."""
    return [quad.step(setpoint, dt_s) for _ in range(round(seconds / dt_s))]


def airborne(params: QuadrotorParams | None = None, yaw_rad: float = 0.0) -> Quadrotor:
    quad = Quadrotor(params)
    quad.reset(pos_ned_m=(1.0, -2.0, -5.0), yaw_rad=yaw_rad)
    return quad


def test_default_hover_thrust_matches_the_sih_capture():
    # the thrust-step fit (0.498); PX4's own MPC_THR_HOVER read back 0.5, SIH's 4 x 5 N 0.490
    assert QuadrotorParams().hover_thrust == pytest.approx(0.495, abs=0.005)


def test_hover_is_steady_at_hover_thrust():
    quad = airborne(yaw_rad=0.7)
    start = quad.state
    states = fly(quad, RateSetpoint(thrust=quad.params.hover_thrust), 10.0)
    end = states[-1]
    assert quad.armed and not quad.landed
    np.testing.assert_allclose(end.pos_ned_m, start.pos_ned_m, atol=1e-9)
    np.testing.assert_allclose(end.vel_ned_m_s, 0.0, atol=1e-9)
    assert end.yaw_rad == pytest.approx(0.7, abs=1e-12)
    assert abs(end.roll_rad) < 1e-12 and abs(end.pitch_rad) < 1e-12
    np.testing.assert_allclose(quad.specific_force_body_m_s2, [0, 0, -GRAVITY_M_S2], atol=1e-9)


@pytest.mark.parametrize("offset, climbs", [(0.05, True), (-0.05, False)])
def test_thrust_above_hover_climbs_and_below_descends(offset, climbs):
    quad = airborne()
    z0 = quad.state.pos_ned_m[2]
    end = fly(quad, RateSetpoint(thrust=quad.params.hover_thrust + offset), 1.0)[-1]
    assert (end.pos_ned_m[2] < z0 - 0.1) if climbs else (end.pos_ned_m[2] > z0 + 0.1)
    # linear drag gives the terminal climb speed thrust excess / drag
    quad = Quadrotor()
    quad.reset(pos_ned_m=(0.0, 0.0, -1000.0))
    end = fly(quad, RateSetpoint(thrust=quad.params.hover_thrust + offset), 40.0)[-1]
    prm = quad.params
    terminal = -offset * prm.max_thrust_n / prm.vertical_drag_n_per_m_s
    assert end.vel_ned_m_s[2] == pytest.approx(terminal, rel=1e-3)


def first_time_reaching(states: list[VehicleState], attr: str, value: float) -> float:
    for state in states:
        if getattr(state, attr) >= value:
            return state.timestamp_s
    raise AssertionError(f"{attr} never reached {value}")


def test_yaw_step_settles_as_calibrated():
    quad = airborne()
    prm = quad.params
    command = math.radians(30.0)
    states = fly(quad, RateSetpoint(yaw_rate_rad_s=command, thrust=prm.hover_thrust), 3.0)
    rates = np.array([s.yaw_rate_rad_s for s in states])
    t63 = first_time_reaching(states, "yaw_rate_rad_s", 0.632 * prm.yaw_rate_gain * command)
    # the capture (Table 2 of shared/data/px4-sitl/README.md): t63 0.45 s, no overshoot
    assert 0.40 <= t63 <= 0.50
    assert rates.max() <= prm.yaw_rate_gain * command * (1 + 1e-6)
    # nothing before the transport delay, settled at the fitted steady gain afterwards
    assert all(s.yaw_rate_rad_s == 0.0 for s in states if s.timestamp_s < prm.yaw_rate_delay_s)
    assert rates[-1] == pytest.approx(prm.yaw_rate_gain * command, rel=1e-3)
    # yaw angle integrates the rate
    yaw_gain = states[-1].yaw_rad - states[-251].yaw_rad
    assert yaw_gain == pytest.approx(prm.yaw_rate_gain * command * 250 * DT_S, rel=1e-2)


def test_arducopter_yaw_step_overshoots_by_about_a_fifth():
    quad = airborne(QuadrotorParams.arducopter_sitl())
    prm = quad.params
    command = math.radians(30.0)
    states = fly(quad, RateSetpoint(yaw_rate_rad_s=command, thrust=prm.hover_thrust), 3.0)
    rates = np.array([s.yaw_rate_rad_s for s in states])
    steady = rates[-1]
    assert steady == pytest.approx(prm.yaw_rate_gain * command, rel=1e-3)
    # the capture: overshoot 18-23 %, t63 0.30 s (30 deg/s step)
    assert 0.15 <= rates.max() / steady - 1.0 <= 0.25
    assert 0.25 <= first_time_reaching(states, "yaw_rate_rad_s", 0.632 * steady) <= 0.36


def test_roll_step_reaches_19_of_20_deg_s_quickly():
    quad = airborne()
    command = math.radians(20.0)
    states = fly(quad, RateSetpoint(roll_rate_rad_s=command, thrust=quad.params.hover_thrust), 0.3)
    assert first_time_reaching(states, "roll_rate_rad_s", math.radians(19.0)) <= 0.2


def test_no_drift_at_zero_rates_and_drag_only_removes_energy():
    quad = Quadrotor()
    quad.reset(pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(2.0, -1.0, 0.0), yaw_rad=-2.0)
    states = fly(quad, RateSetpoint(thrust=quad.params.hover_thrust), 30.0)
    speeds = np.array([np.linalg.norm(s.vel_ned_m_s[:2]) for s in states])
    assert np.all(np.diff(speeds) <= 1e-12)  # horizontal kinetic energy never grows
    assert speeds[-1] < 1e-2
    # drifted only along the initial velocity, by the drag-limited distance v0 m / kd
    travel = states[-1].pos_ned_m[:2]
    expected = np.array([2.0, -1.0]) * quad.params.mass_kg / quad.params.drag_n_per_m_s
    np.testing.assert_allclose(travel, expected, rtol=1e-2)
    assert states[-1].pos_ned_m[2] == pytest.approx(-10.0, abs=1e-9)
    assert states[-1].yaw_rad == pytest.approx(-2.0, abs=1e-12)
    assert abs(states[-1].roll_rad) < 1e-12 and abs(states[-1].pitch_rad) < 1e-12
    # a quadratic drag only removes energy too, and stops sooner
    quad = Quadrotor(QuadrotorParams.arducopter_sitl())
    quad.reset(pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(2.0, -1.0, 0.0))
    states = fly(quad, RateSetpoint(thrust=quad.params.hover_thrust), 5.0)
    speeds = np.array([np.linalg.norm(s.vel_ned_m_s[:2]) for s in states])
    assert np.all(np.diff(speeds) <= 1e-12)


def test_large_dt_is_substepped_identically():
    setpoint = RateSetpoint(0.3, -0.2, 0.5, 0.52)
    coarse, fine = airborne(), airborne()
    for _ in range(50):
        coarse.step(setpoint, 5 * DT_S)
    for _ in range(250):
        fine.step(setpoint, DT_S)
    a, b = coarse.state, fine.state
    for name in ("roll_rad", "pitch_rad", "yaw_rad", "yaw_rate_rad_s", "timestamp_s"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-9)
    np.testing.assert_allclose(a.pos_ned_m, b.pos_ned_m, atol=1e-9)


def test_cannot_sink_below_ground_and_lifts_off_above_hover():
    quad = Quadrotor()
    quad.reset()
    assert quad.landed and not quad.armed
    quad.arm()
    for state in fly(quad, RateSetpoint(roll_rate_rad_s=1.0, thrust=0.3), 2.0):
        assert state.pos_ned_m[2] == 0.0 and state.roll_rad == 0.0
    assert quad.landed
    end = fly(quad, RateSetpoint(thrust=0.6), 1.0)[-1]
    assert end.pos_ned_m[2] < -0.2 and not quad.landed
    # the attribute form arms and disarms too (the mock assigns it)
    quad.armed = False
    assert not quad.armed and quad.thrust_actual == 0.0
    quad.armed = True
    assert quad.armed


def test_disarmed_in_the_air_falls_and_lands_at_z_zero():
    quad = airborne()
    quad.disarm()
    states = fly(quad, RateSetpoint(thrust=0.9), 3.0)
    assert min(s.pos_ned_m[2] for s in states) >= -5.0
    assert all(s.pos_ned_m[2] <= 0.0 for s in states)
    assert quad.landed and states[-1].pos_ned_m[2] == 0.0
    np.testing.assert_allclose(states[-1].vel_ned_m_s, 0.0)


def test_non_finite_setpoint_is_ignored_and_counted():
    quad = airborne()
    hover = RateSetpoint(thrust=quad.params.hover_thrust)
    fly(quad, hover, 0.2)
    before = quad.state
    fly(quad, RateSetpoint(math.nan, 0.0, math.inf, 0.49), 1.0)
    assert quad.rejected_setpoints == 250
    assert quad.state.is_finite()
    np.testing.assert_allclose(quad.state.pos_ned_m, before.pos_ned_m, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(
    rates=st.lists(st.floats(-100.0, 100.0), min_size=3, max_size=3),
    thrust=st.floats(-5.0, 5.0),
    dt_s=st.floats(0.0, 0.1),
)
def test_any_finite_setpoint_keeps_the_state_finite_and_above_ground(rates, thrust, dt_s):
    quad = airborne()
    for _ in range(20):
        state = quad.step(RateSetpoint(*rates, thrust), dt_s)
    assert state.is_finite()
    assert state.pos_ned_m[2] <= 0.0
    qw, qx, qy, qz = quad.quaternion_wxyz
    assert qw * qw + qx * qx + qy * qy + qz * qz == pytest.approx(1.0, abs=1e-9)
    # the rate envelope holds
    assert abs(state.yaw_rate_rad_s) <= quad.params.max_yaw_rate_rad_s + 1e-12
    assert 0.0 <= quad.thrust_actual <= 1.0


def test_bad_dt_and_params_raise_value_error_naming_them():
    quad = airborne()
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt_s"):
            quad.step(RateSetpoint(), bad)
    with pytest.raises(ValueError, match="physics_hz"):
        QuadrotorParams(physics_hz=100.0)
    with pytest.raises(ValueError, match="yaw_rate_tau_s"):
        QuadrotorParams.from_mapping({"yaw_rate_tau_s": "fast"})
    with pytest.raises(ValueError, match=r"dynamics\.mass: unknown key"):
        QuadrotorParams.from_mapping({"mass": 1.0})
    with pytest.raises(ValueError, match="max_thrust_n"):
        QuadrotorParams(mass_kg=3.0, max_thrust_n=20.0)
    params = QuadrotorParams(mass_kg=1.5, max_thrust_n=30.0)
    assert QuadrotorParams.from_mapping(params.as_dict()) == params


def test_state_round_trips_through_from_ned():
    quad = airborne()
    fly(quad, RateSetpoint(0.4, -0.3, 0.6, 0.55), 1.0)
    state = quad.state
    rebuilt = VehicleState.from_ned(
        roll_rad=state.roll_rad,
        pitch_rad=state.pitch_rad,
        yaw_rad=state.yaw_rad,
        roll_rate_rad_s=state.roll_rate_rad_s,
        pitch_rate_rad_s=state.pitch_rate_rad_s,
        yaw_rate_rad_s=state.yaw_rate_rad_s,
        vel_ned_m_s=state.vel_ned_m_s,
        pos_ned_m=state.pos_ned_m,
        timestamp_s=state.timestamp_s,
    )
    np.testing.assert_allclose(rebuilt.vel_body_m_s, state.vel_body_m_s, atol=1e-12)
    assert VehicleState.level_hover() == VehicleState()
    with pytest.raises(ValueError, match="pos_ned_m"):
        VehicleState(pos_ned_m=(1.0, 2.0))


def test_from_ned_equals_the_dataclass_with_numpy_rotation():
    """from_ned's scalar rotation gives numpy's R.T @ v bit for bit, and the same state as
    building the dataclass with it (the fast constructor skips only the second copies)."""
    from vehicle.state import ned_to_body, rotation_body_to_ned

    rng = np.random.default_rng(7)
    for _ in range(2000):
        roll, pitch, yaw = rng.uniform(-3.2, 3.2, 3).tolist()
        vel = rng.normal(0.0, 5.0, 3)
        reference = rotation_body_to_ned(roll, pitch, yaw).T @ vel
        assert list(ned_to_body(roll, pitch, yaw, *vel.tolist())) == reference.tolist()
    pos, rates = rng.normal(0.0, 20.0, 3), (0.1, -0.2, 1)
    fast = VehicleState.from_ned(
        roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw, roll_rate_rad_s=rates[0],
        pitch_rate_rad_s=rates[1], yaw_rate_rad_s=rates[2], vel_ned_m_s=tuple(vel.tolist()),
        pos_ned_m=pos, timestamp_s=3,
    )  # fmt: skip
    slow = VehicleState(roll, pitch, yaw, *rates, reference, vel, pos, 3)
    assert fast == slow
    assert type(fast.yaw_rate_rad_s) is float and type(fast.timestamp_s) is float
    for name in ("vel_body_m_s", "vel_ned_m_s", "pos_ned_m"):
        assert not getattr(fast, name).flags.writeable
    with pytest.raises(ValueError, match="vel_ned_m_s"):
        VehicleState.from_ned(
            roll_rad=0, pitch_rad=0, yaw_rad=0, roll_rate_rad_s=0, pitch_rate_rad_s=0,
            yaw_rate_rad_s=0, vel_ned_m_s=(1.0, 2.0), pos_ned_m=pos, timestamp_s=0,
        )  # fmt: skip


def test_arducopter_preset_hovers_at_its_fitted_thrust_and_yaws_faster():
    params = QuadrotorParams.arducopter_sitl()
    assert params.hover_thrust == pytest.approx(0.358)
    quad = airborne(params)
    command = math.radians(20.0)
    states = fly(quad, RateSetpoint(yaw_rate_rad_s=command, thrust=params.hover_thrust), 1.5)
    # the capture: ArduCopter's yaw reaches 90 % in about 0.4 s
    t90 = first_time_reaching(states, "yaw_rate_rad_s", 0.9 * command)
    assert 0.3 <= t90 <= 0.5
    assert states[-1].pos_ned_m[2] == pytest.approx(-5.0, abs=1e-9)
