"""Hypothesis across the tick pipeline: raw axis -> shaping -> select -> setpoint -> clamp.

For any sequence of raw stick readings (NaN, inf, huge, at and beyond the limits, stuck),
any belief the engine has learnt from them (or an arbitrary one), any vehicle state
(including non-finite telemetry) and either thrust meaning, the setpoint that leaves
``daemon.control.control_step`` is finite and inside the envelope, and a full deflection
still commands the extreme (full authority) whatever the belief.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from daemon.control import KIND_HOVER, KIND_PILOT, control_step
from daemon.shaping import AxisCalibration, AxisShaping
from daemon.statemachine import Mode, State
from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.selector import PreparedSet, Selector
from vehicle.setpoints import SetpointConfig
from vehicle.state import RateSetpoint, VehicleState

pytestmark = pytest.mark.faults

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Raw SDL-side readings: ordinary values, exact limits, beyond the limits, and non-finite junk.
SPECIAL = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    1.0000001,
    -1.0000001,
    32767.0,
    -32768.0,
    1e308,
    -1e308,
    math.inf,
    -math.inf,
    math.nan,
    5e-324,
]
raw_value = st.one_of(
    st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.2, 1.2)
)
raw_sample = st.tuples(raw_value, raw_value, raw_value)


@st.composite
def stick_sequences(draw: st.DrawFn) -> list[tuple[float, float, float]]:
    """A run of samples; sometimes one axis is stuck at one value for the whole run."""
    seq = draw(st.lists(raw_sample, min_size=1, max_size=25))
    if draw(st.booleans()):
        axis = draw(st.integers(0, 2))
        stuck = draw(raw_value)
        seq = [tuple(stuck if i == axis else v for i, v in enumerate(s)) for s in seq]
    return seq


any_float = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-4.0, 4.0))


@st.composite
def vehicle_states(draw: st.DrawFn) -> VehicleState:
    """Arbitrary telemetry: mostly plausible, sometimes inverted, huge or non-finite."""
    angle = st.one_of(st.floats(-math.pi, math.pi), any_float)
    vec = st.tuples(any_float, any_float, any_float)
    return VehicleState(
        roll_rad=draw(angle),
        pitch_rad=draw(angle),
        yaw_rad=draw(angle),
        roll_rate_rad_s=draw(any_float),
        pitch_rate_rad_s=draw(any_float),
        yaw_rate_rad_s=draw(any_float),
        vel_body_m_s=draw(vec),
        vel_ned_m_s=draw(vec),
        pos_ned_m=draw(vec),
    )


@st.composite
def setpoint_configs(draw: st.DrawFn) -> SetpointConfig:
    """Both thrust meanings and a spread of envelopes (always valid configs)."""
    thrust_min = draw(st.floats(0.0, 0.3))
    thrust_max = draw(st.floats(0.7, 1.0))
    return SetpointConfig(
        thrust_mode=draw(st.sampled_from(["collective", "climb_rate"])),
        thrust_min=thrust_min,
        thrust_max=thrust_max,
        hover_thrust=draw(st.floats(0.35, 0.65)),
        max_roll_rate_rad_s=draw(st.floats(0.05, 6.0)),
        max_pitch_rate_rad_s=draw(st.floats(0.05, 6.0)),
        max_yaw_rate_rad_s=draw(st.floats(0.05, 6.0)),
        max_tilt_rad=draw(st.floats(0.05, 1.2)),
        max_speed_m_s=draw(st.floats(0.0, 15.0)),
        attitude_p_gain_1_s=draw(st.floats(0.0, 50.0)),
    )


shapings = st.builds(
    AxisShaping,
    calibration=st.sampled_from(
        [AxisCalibration(), AxisCalibration(-0.8, 0.1, 0.9), AxisCalibration(-1.0, -0.05, 1.0)]
    ),
    invert=st.booleans(),
    deadzone=st.floats(0.0, 0.5),
    expo=st.floats(0.0, 1.0),
)

OFFBOARD_MODES = [
    Mode(State.OFFBOARD_ASSIST, offboard=True),
    Mode(State.OFFBOARD_RAW, offboard=True),
    Mode(State.FAILSAFE, offboard=True),
]

ENGINE_CFG = EngineConfig()
SELECTOR = Selector(ENGINE_CFG)


def assert_safe(sp: RateSetpoint, cfg: SetpointConfig) -> None:
    """Finite and inside the envelope (the same limits the autopilot is promised)."""
    values = sp.as_tuple()
    assert all(math.isfinite(v) for v in values), values
    assert abs(sp.roll_rate_rad_s) <= cfg.max_roll_rate_rad_s
    assert abs(sp.pitch_rate_rad_s) <= cfg.max_pitch_rate_rad_s
    assert abs(sp.yaw_rate_rad_s) <= cfg.max_yaw_rate_rad_s
    lo, hi = cfg.thrust_bounds
    assert lo <= sp.thrust <= hi


unit = st.floats(-1.0, 1.0)


@st.composite
def hold_states(draw: st.DrawFn) -> tuple[float, float, float]:
    """The hold rule's memory: any previous selection and any range of recent sticks."""
    lo, hi = sorted((draw(unit), draw(unit)))
    return draw(unit), lo, hi


@st.composite
def beliefs(draw: st.DrawFn, template: PreparedSet) -> PreparedSet:
    """Any available set: random subsets of the template's values, any finite log-belief, with
    or without a hold state; built like the engine builds it, so the selector's decision tables
    are those of the drawn belief (not the template's)."""
    values, logs = [], []
    for v in template.values:
        n = len(v)
        idx = sorted(draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=n)))
        values.append(np.asarray(v)[idx])
        logs.append(
            np.array(draw(st.lists(st.floats(-1e6, 0.0), min_size=len(idx), max_size=len(idx))))
        )
    dims = template.dims
    hold = draw(st.none() | st.tuples(*(hold_states() for _ in dims)))
    cfg = ENGINE_CFG
    return PreparedSet.build(
        template.tick, dims, tuple(values), tuple(logs), cfg.selector, cfg.sigma_sel, hold
    )


@SETTINGS
@given(
    seq=stick_sequences(),
    state=vehicle_states(),
    cfg=setpoint_configs(),
    shaping=st.tuples(shapings, shapings, shapings),
    mode=st.sampled_from(OFFBOARD_MODES),
    seed=st.integers(0, 2**16),
)
def test_learnt_belief_any_stick_any_state_gives_safe_setpoints(
    seq, state, cfg, shaping, mode, seed
) -> None:
    """The engine learns from the very samples it flies; every tick's setpoint stays safe."""
    engine = IntentEngine(ENGINE_CFG, seed=seed)
    prepared = engine.prepared
    for sample in seq:
        stick = [s.apply(v)[0] for s, v in zip(shaping, sample, strict=True)]
        assert all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in stick)
        out = control_step(mode, stick, prepared, state, SELECTOR, cfg)
        assert out.kind == (KIND_HOVER if mode.hovering else KIND_PILOT)
        assert out.setpoint is not None
        assert_safe(out.setpoint, cfg)
        if out.selection is not None:
            prepared = engine.observe_and_prepare(out.raw, out.selection).prepared


@SETTINGS
@given(
    data=st.data(),
    sample=raw_sample,
    state=vehicle_states(),
    cfg=setpoint_configs(),
    assisted=st.booleans(),
)
def test_arbitrary_belief_gives_safe_setpoints(data, sample, state, cfg, assisted) -> None:
    """A belief no engine would produce (peaked, sparse, -1e6 logs) cannot push a setpoint out."""
    prepared = data.draw(beliefs(IntentEngine(ENGINE_CFG, seed=0).prepared))
    mode = Mode(State.OFFBOARD_ASSIST if assisted else State.OFFBOARD_RAW, offboard=True)
    out = control_step(mode, list(sample), prepared, state, SELECTOR, cfg)
    assert out.setpoint is not None
    assert_safe(out.setpoint, cfg)
    if any(not math.isfinite(v) for v in sample):
        assert "nonfinite_stick" in out.events


@SETTINGS
@given(
    data=st.data(),
    dim=st.integers(0, 2),
    sign=st.sampled_from([-1.0, 1.0]),
    others=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
    cfg=setpoint_configs(),
)
def test_full_deflection_commands_the_extreme_whatever_the_belief(
    data, dim, sign, others, cfg
) -> None:
    """Full authority: a stick at +-1 selects +-1 on that axis, i.e. the physical maximum."""
    prepared = data.draw(beliefs(IntentEngine(ENGINE_CFG, seed=0).prepared))
    stick = list(others)
    stick.insert(dim, sign)
    out = control_step(
        Mode(State.OFFBOARD_ASSIST, offboard=True),
        stick,
        prepared,
        VehicleState.level_hover(),
        SELECTOR,
        cfg,
    )
    assert out.selection.stick[dim] == sign
    scale = (ENGINE_CFG.speed_max_m_s, ENGINE_CFG.yaw_rate_max_rad_s, 1.0)[dim]
    assert out.selection.action[dim] == pytest.approx(sign * scale)
    if dim == 1:
        # Level vehicle: the heading rate demand is the body yaw rate, limited only by the envelope.
        expected = sign * min(ENGINE_CFG.yaw_rate_max_rad_s, cfg.max_yaw_rate_rad_s)
        assert out.setpoint.yaw_rate_rad_s == pytest.approx(expected)
    assert_safe(out.setpoint, cfg)


@SETTINGS
@given(value=raw_value, shaping=shapings)
def test_shaping_never_lets_junk_through(value, shaping) -> None:
    """Every raw reading shapes to a finite value in [-1, 1]; junk reads centred."""
    shaped, bad = shaping.apply(value)
    assert math.isfinite(shaped) and -1.0 <= shaped <= 1.0
    assert bad == (not math.isfinite(value))
    if bad:
        assert shaped == 0.0
