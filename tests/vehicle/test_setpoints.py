"""Arc -> setpoint conversion: hand-worked cases, envelope properties, and a closed loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle.dynamics import Quadrotor
from vehicle.setpoints import (
    EVENT_NONFINITE_ACTION,
    EVENT_NONFINITE_SETPOINT,
    EVENT_NONFINITE_STATE,
    EVENT_RATE_LIMIT,
    EVENT_THRUST_LIMIT,
    EVENT_TILT_LIMIT,
    HoverThrustEstimator,
    RateSetpoint,
    SetpointConfig,
    arc_to_setpoint,
    clamp_setpoint,
    fly_action,
    hover_setpoint,
    safe_setpoint,
)
from vehicle.state import GRAVITY_M_S2, VehicleState

CFG = SetpointConfig()
G = GRAVITY_M_S2


def test_coordinated_turn_bank_at_1_m_s_and_half_rad_s():
    # level, flying north at the commanded 1 m/s: the loop asks for the bank atan(v w / g)
    state = VehicleState(vel_ned_m_s=(1.0, 0.0, 0.0), vel_body_m_s=(1.0, 0.0, 0.0))
    result = arc_to_setpoint((1.0, 0.5, 0.0), state, CFG)
    bank = math.atan(1.0 * 0.5 / G)
    assert bank == pytest.approx(0.050942, abs=1e-6)
    drag_pitch = -math.atan(CFG.drag_ff_1_s * 1.0 / G)  # holds 1 m/s against drag
    sp = result.setpoint
    assert sp.roll_rate_rad_s == pytest.approx(CFG.attitude_p_gain_1_s * bank)
    assert sp.pitch_rate_rad_s == pytest.approx(CFG.attitude_p_gain_1_s * drag_pitch)
    assert sp.yaw_rate_rad_s == pytest.approx(0.5)
    assert sp.thrust == pytest.approx(CFG.hover_thrust)
    assert result.events == ()

    # once banked and pitched as asked, the attitude loop is quiet and the yaw-rate
    # feed-forward splits w over the body axes so the heading turns at w, level
    banked = VehicleState(roll_rad=bank, pitch_rad=drag_pitch, vel_ned_m_s=(1.0, 0.0, 0.0))
    sp = arc_to_setpoint((1.0, 0.5, 0.0), banked, CFG).setpoint
    assert sp.roll_rate_rad_s == pytest.approx(-math.sin(drag_pitch) * 0.5)
    assert sp.pitch_rate_rad_s == pytest.approx(math.sin(bank) * math.cos(drag_pitch) * 0.5)
    assert sp.yaw_rate_rad_s == pytest.approx(math.cos(bank) * math.cos(drag_pitch) * 0.5)
    assert sp.thrust == pytest.approx(CFG.hover_thrust / (math.cos(bank) * math.cos(drag_pitch)))


@pytest.mark.parametrize(
    "roll_deg, pitch_deg, expected",
    [
        (0.0, 0.0, 0.49),
        (30.0, 0.0, 0.49 / math.cos(math.radians(30))),
        (20.0, -10.0, 0.49 / (math.cos(math.radians(20)) * math.cos(math.radians(10)))),
    ],
)
def test_tilt_compensated_thrust(roll_deg, pitch_deg, expected):
    state = VehicleState(roll_rad=math.radians(roll_deg), pitch_rad=math.radians(pitch_deg))
    thrust = arc_to_setpoint((0.0, 0.0, 0.0), state, CFG).setpoint.thrust
    assert thrust == pytest.approx(expected, abs=1e-4)


def test_tilt_compensation_is_floored_at_the_envelope():
    steep = VehicleState(roll_rad=math.radians(80.0))
    thrust = arc_to_setpoint((0.0, 0.0, 0.0), steep, CFG).setpoint.thrust
    assert thrust == pytest.approx(CFG.hover_thrust / math.cos(CFG.max_tilt_rad) ** 2)


def test_climb_command_through_the_vertical_speed_loop():
    # climbing at the commanded rate already: only the drag feed-forward remains
    climbing = VehicleState(vel_ned_m_s=(0.0, 0.0, -CFG.max_climb_rate_m_s))
    sp = arc_to_setpoint((0.0, 0.0, 1.0), climbing, CFG).setpoint
    assert sp.thrust == pytest.approx(0.49 * (1 + CFG.drag_ff_1_s * 1.0 / G))
    # from rest, the P term and the feed-forward: a_up = 2 * 0.5 + drag_ff * 0.5
    sp = arc_to_setpoint((0.0, 0.0, 0.5), VehicleState(), CFG).setpoint
    assert sp.thrust == pytest.approx(0.49 * (1 + (2.0 * 0.5 + CFG.drag_ff_1_s * 0.5) / G))


def test_climb_rate_mode_speaks_arducopters_thrust_field():
    cfg = SetpointConfig(thrust_mode="climb_rate")
    at_rest = VehicleState()
    assert hover_setpoint(cfg).thrust == 0.5
    assert arc_to_setpoint((0.0, 0.0, 0.0), at_rest, cfg).setpoint.thrust == 0.5
    # 1 m/s up of WPNAV_SPEED_UP 2.5 m/s, 1 m/s down of WPNAV_SPEED_DN 1.5 m/s
    assert arc_to_setpoint((0.0, 0.0, 1.0), at_rest, cfg).setpoint.thrust == pytest.approx(0.7)
    down = arc_to_setpoint((0.0, 0.0, -1.0), at_rest, cfg).setpoint.thrust
    assert down == pytest.approx(0.5 - 1.0 / 3.0)
    # tilt does not change the demand: ArduCopter compensates itself
    tilted = VehicleState(roll_rad=0.4)
    assert arc_to_setpoint((0.0, 0.0, 0.0), tilted, cfg).setpoint.thrust == 0.5


def test_clamps_and_their_events():
    # asked for 50 m/s (clamped to 5) while flying backwards: pitch limited to max_tilt
    backwards = VehicleState(vel_ned_m_s=(-5.0, 0.0, 0.0))
    fast = arc_to_setpoint((50.0, 0.0, 0.0), backwards, CFG)
    assert EVENT_TILT_LIMIT in fast.events
    # pitch reference limited to -max_tilt: pitch rate is gain * max_tilt, clamped to the max
    expected_q = max(-CFG.max_pitch_rate_rad_s, -CFG.attitude_p_gain_1_s * CFG.max_tilt_rad)
    assert fast.setpoint.pitch_rate_rad_s == pytest.approx(expected_q)

    spin = arc_to_setpoint((0.0, 99.0, 0.0), VehicleState(), CFG)
    assert spin.setpoint.yaw_rate_rad_s == pytest.approx(CFG.max_yaw_rate_rad_s)

    # nearly inverted (roll 3.1 rad) and sliding right, so the bank wanted is left (-0.47 rad):
    # the error -3.57 rad is the long way; the short way is +2.71 rad, rolling on to the right
    inverted = VehicleState(roll_rad=3.1, vel_ned_m_s=(0.0, 5.0, 0.0))
    result = arc_to_setpoint((0.0, 0.0, 0.0), inverted, CFG)
    assert result.setpoint.roll_rate_rad_s == CFG.max_roll_rate_rad_s

    tumbling = VehicleState(roll_rad=-1.5)
    result = arc_to_setpoint((0.0, 0.0, 0.0), tumbling, CFG)
    assert result.setpoint.roll_rate_rad_s == CFG.max_roll_rate_rad_s
    assert EVENT_RATE_LIMIT in result.events

    falling = VehicleState(vel_ned_m_s=(0.0, 0.0, 8.0))
    result = arc_to_setpoint((0.0, 0.0, 1.0), falling, CFG)
    assert result.setpoint.thrust == CFG.thrust_max
    assert EVENT_THRUST_LIMIT in result.events
    rising = VehicleState(vel_ned_m_s=(0.0, 0.0, -8.0))
    assert arc_to_setpoint((0.0, 0.0, -1.0), rising, CFG).setpoint.thrust == CFG.thrust_min

    clamped = clamp_setpoint(RateSetpoint(9.0, -9.0, 9.0, 2.0), CFG)
    assert clamped.setpoint == RateSetpoint(3.0, -3.0, 2.5, 0.9)
    assert clamped.events == (EVENT_RATE_LIMIT, EVENT_THRUST_LIMIT)
    assert clamp_setpoint(RateSetpoint(0.1, 0.2, 0.3, 0.5), CFG).events == ()


def test_non_finite_input_gives_safe_hover_and_an_event():
    state = VehicleState(roll_rad=0.2, vel_ned_m_s=(1.0, 0.0, 0.0))
    result = arc_to_setpoint((math.nan, 0.3, 0.0), state, CFG)
    assert result.events[0] == EVENT_NONFINITE_ACTION
    # the zero action: level and stop, from the measured state
    assert result.setpoint == arc_to_setpoint((0.0, 0.0, 0.0), state, CFG).setpoint
    assert result.setpoint.roll_rate_rad_s < 0.0
    bad_state = dataclasses.replace(state, pitch_rad=math.inf)
    result = arc_to_setpoint((1.0, 0.3, 0.0), bad_state, CFG)
    assert result == type(result)(hover_setpoint(CFG), (EVENT_NONFINITE_STATE,))
    # fields the conversion does not use may be missing (no position fix)
    no_fix = dataclasses.replace(state, pos_ned_m=(math.nan, math.nan, math.nan))
    assert arc_to_setpoint((1.0, 0.3, 0.0), no_fix, CFG).events == ()
    assert arc_to_setpoint("oops", state, CFG).events[0] == EVENT_NONFINITE_ACTION
    nan_sp = clamp_setpoint(RateSetpoint(math.nan, 0.0, 0.0, 0.5), CFG)
    assert nan_sp.setpoint == hover_setpoint(CFG)


any_float = st.floats(allow_nan=True, allow_infinity=True)
angle = st.one_of(st.floats(-4.0, 4.0), any_float)


@settings(max_examples=150, deadline=None)
@given(
    action=st.tuples(any_float, any_float, any_float),
    attitude=st.tuples(angle, angle, angle),
    vel=st.tuples(any_float, any_float, any_float),
    mode=st.sampled_from(["collective", "climb_rate"]),
)
def test_output_is_finite_and_inside_the_envelope_for_any_input(action, attitude, vel, mode):
    cfg = SetpointConfig(thrust_mode=mode)
    state = VehicleState(
        roll_rad=attitude[0], pitch_rad=attitude[1], yaw_rad=attitude[2], vel_ned_m_s=vel
    )
    result = arc_to_setpoint(action, state, cfg)
    sp = result.setpoint
    assert sp.is_finite()
    assert abs(sp.roll_rate_rad_s) <= cfg.max_roll_rate_rad_s
    assert abs(sp.pitch_rate_rad_s) <= cfg.max_pitch_rate_rad_s
    assert abs(sp.yaw_rate_rad_s) <= cfg.max_yaw_rate_rad_s
    lo, hi = cfg.thrust_bounds
    assert lo <= sp.thrust <= hi
    if not all(math.isfinite(x) for x in action):
        assert EVENT_NONFINITE_ACTION in result.events


def test_config_validation_names_the_key_and_changes_nothing():
    with pytest.raises(ValueError, match=r"setpoints\.thrust_mode.*'collective', 'climb_rate'"):
        SetpointConfig(thrust_mode="raw")
    with pytest.raises(ValueError, match=r"setpoints\.max_tilt_rad"):
        SetpointConfig.from_mapping({"max_tilt_rad": math.nan})
    with pytest.raises(ValueError, match=r"setpoints\.gain: unknown key"):
        SetpointConfig.from_mapping({"gain": 1.0})
    with pytest.raises(ValueError, match="hover_thrust"):
        SetpointConfig(hover_thrust=0.5, thrust_max=0.45)
    custom = SetpointConfig.from_mapping({"hover_thrust": 0.37, "thrust_mode": "collective"})
    assert custom.hover_thrust == 0.37
    assert SetpointConfig.from_mapping(custom.as_dict()) == custom
    assert SetpointConfig() == CFG  # the shared default is untouched


def fly_arc(action, seconds, cfg=CFG, tick_s=0.02, estimator=None, altitude_m=3.0):
    """The daemon's loop in miniature: 50 Hz conversion on the dynamics' own state."""
    quad = Quadrotor()
    quad.reset(pos_ned_m=(0.0, 0.0, -altitude_m))
    state = quad.state
    positions = []
    memory = None
    for _ in range(round(seconds / tick_s)):
        if estimator is not None:
            cfg = estimator.config()
        result = arc_to_setpoint(action, state, cfg, memory, tick_s)
        setpoint, memory = result.setpoint, result.memory
        quad.step(setpoint, tick_s)
        new = quad.state
        if estimator is not None:
            accel_down = (new.vel_ned_m_s[2] - state.vel_ned_m_s[2]) / tick_s
            estimator.update(setpoint.thrust, accel_down, new.roll_rad, new.pitch_rad, tick_s)
        state = new
        positions.append(state.pos_ned_m)
    return quad, np.array(positions)


def fly_arc_memory(action, seconds, cfg=CFG, tick_s=0.02, altitude_m=3.0, params=None):
    """``fly_arc`` that returns the conversion's last memory instead of the vehicle."""
    quad = Quadrotor(params)
    quad.reset(pos_ned_m=(0.0, 0.0, -altitude_m))
    state, memory, positions = quad.state, None, []
    for _ in range(round(seconds / tick_s)):
        result = arc_to_setpoint(action, state, cfg, memory, tick_s)
        memory = result.memory
        state = quad.step(result.setpoint, tick_s)
        positions.append(state.pos_ned_m)
    return memory, np.array(positions)


def circle_radius(xy: np.ndarray) -> float:
    """Least-squares circle through planar points (Kasa fit)."""
    a = np.c_[2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))]
    cx, cy, c = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    return math.sqrt(c + cx * cx + cy * cy)


def test_closed_loop_arc_flies_the_expected_circle_and_holds_altitude():
    quad, pos = fly_arc((0.5, 1.0, 0.0), 10.0)
    steady = pos[len(pos) // 2 :]  # after the speed-up transient
    # radius v / (K w) within 5 %, K the airframe's yaw-rate gain (PX4 SIH turns at 95 % of the
    # commanded rate; the conversion leaves that to the pilot); altitude within 5 cm
    gain = quad.params.yaw_rate_gain
    assert circle_radius(steady[:, :2]) == pytest.approx(0.5 / gain, rel=0.05)
    assert np.max(np.abs(pos[:, 2] + 3.0)) < 0.05
    state = quad.state
    assert np.linalg.norm(state.vel_ned_m_s[:2]) == pytest.approx(0.5, rel=0.05)
    assert state.roll_rad == pytest.approx(math.atan(0.5 * 1.0 / G), rel=0.1)


def test_closed_loop_climb_command_gives_the_climb_rate():
    quad, pos = fly_arc((0.0, 0.0, 0.5), 6.0)
    assert -quad.state.vel_ned_m_s[2] == pytest.approx(0.5 * CFG.max_climb_rate_m_s, rel=0.05)
    np.testing.assert_allclose(pos[-1, :2], 0.0, atol=1e-6)


def test_hover_thrust_estimator_corrects_a_wrong_config_online():
    # no estimate, no integral, no height hold: the P loop alone leaves a steady sink
    bare = dataclasses.replace(
        SetpointConfig(hover_thrust=0.40),
        hover_estimate_tau_s=0.0,
        climb_i_gain_1_s2=0.0,
        height_p_gain_1_s=0.0,
    )
    _, drifting = fly_arc((0.0, 0.0, 0.0), 20.0, cfg=bare, altitude_m=100.0)
    assert drifting[-1, 2] - drifting[-250, 2] > 2.0
    # the stand-alone estimator fed from telemetry (the height loop holding the vertical speed
    # near 0, where the estimator's drag-free model is right) finds the true hover thrust
    no_estimate = dataclasses.replace(SetpointConfig(hover_thrust=0.40), hover_estimate_tau_s=0.0)
    estimator = HoverThrustEstimator(no_estimate)
    _, refined = fly_arc(
        (0.0, 0.0, 0.0), 20.0, cfg=no_estimate, estimator=estimator, altitude_m=100.0
    )
    assert estimator.hover_thrust == pytest.approx(Quadrotor().params.hover_thrust, abs=0.01)
    assert abs(refined[-1, 2] - refined[-250, 2]) < 0.1
    # the conversion's own estimate (in its memory, the default) converges and holds the height
    wrong = SetpointConfig(hover_thrust=0.40)
    memory, held = fly_arc_memory((0.0, 0.0, 0.0), 20.0, cfg=wrong, altitude_m=100.0)
    assert memory.hover_thrust == pytest.approx(Quadrotor().params.hover_thrust, abs=0.01)
    assert memory.hover_samples > 500
    assert np.max(np.abs(held[-250:, 2] + 100.0)) < 0.05


def test_fly_action_is_the_arc_then_the_output_boundary():
    """The one step from a selected action to the setpoint flown (the service's tick and the
    experiment runner both call it): inside the envelope it is the arc's setpoint itself; a
    non-finite setpoint at the boundary becomes hover, named."""
    cfg = SetpointConfig()
    state = VehicleState.level_hover()
    arc = arc_to_setpoint((1.0, 0.4, 0.2), state, cfg, None, 0.02)
    flown = fly_action((1.0, 0.4, 0.2), state, cfg, None, 0.02)
    assert flown.setpoint == arc.setpoint and flown.events == tuple(arc.events)
    assert flown.memory == arc.memory
    bad = RateSetpoint(math.nan, 0.0, 0.0, 0.5)
    assert safe_setpoint(bad, cfg) == (hover_setpoint(cfg), (EVENT_NONFINITE_SETPOINT,))
    fast = RateSetpoint(100.0, 0.0, 0.0, 0.5)
    limited, events = safe_setpoint(fast, cfg)
    assert limited.roll_rate_rad_s == cfg.max_roll_rate_rad_s and events == (EVENT_RATE_LIMIT,)
