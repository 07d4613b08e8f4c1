"""The strength knob and the per-pilot strength learned under it (intent.strength)."""

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.predictive import knob_gain, knob_width
from intent.selector import Selector
from intent.strength import STRENGTHS, tolerance_for

KNOB = EngineConfig(strength_knob=True)
ADAPT = EngineConfig(strength_knob=True, strength_adapt=True)


def _sticks(n, noise, freq_hz, seed=0):
    """A pilot turning back and forth at ``freq_hz`` with white stick noise of std ``noise``."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 50.0
    yaw = 0.5 * np.sin(2 * np.pi * freq_hz * t) + noise * rng.standard_normal(n)
    return np.clip(np.column_stack([np.full(n, 0.4), yaw, np.zeros(n)]), -1, 1)


def _fly(cfg, sticks, seed=1):
    engine = IntentEngine(cfg, seed)
    out = []
    for u in sticks:
        s = engine.select(u)
        engine.observe_and_prepare(u, s)
        out.append(s.stick[1])
    return engine, np.array(out)


def test_the_knobs_width_and_gain_fall_monotonically_from_raw():
    widths = [knob_width(s) for s in STRENGTHS[1:]]
    gains = [knob_gain(s, 0.05) for s in STRENGTHS]
    assert all(a > b for a, b in zip(widths, widths[1:], strict=False))
    assert gains[0] == 1.0 and all(a > b for a, b in zip(gains, gains[1:], strict=False))
    tol = [tolerance_for(s) for s in STRENGTHS]
    assert tol[5] == pytest.approx(1.0) and all(a < b for a, b in zip(tol, tol[1:], strict=False))


def test_strength_zero_is_the_raw_input():
    raw = Selector(KNOB).raw
    engine = IntentEngine(EngineConfig(strength_knob=True, assist_strength=0.0), 2)
    for u in _sticks(300, 0.03, 0.4):
        s = engine.select(u)
        engine.observe_and_prepare(u, s)
        # the nearest primitive (an exact tie between two may go to either)
        assert abs(s.stick[1] - u[1]) <= abs(raw(u).stick[1] - u[1]) + 1e-12


def test_the_knobs_curve_is_monotone_in_jse_on_a_fixed_seed_set():
    """The sim's novice on the lemniscate, seeds 0 and 1, flown raw; those sticks replayed open
    loop through the engine at six strengths: the commanded yaw's JSE falls at every step."""
    from intent.metrics import jse_alpha, steering_entropy
    from sim.conditions import resolve_conditions
    from sim.experiment import ExperimentConfig
    from sim.runner import run_trial

    setup = ExperimentConfig.from_mapping({"path": {"name": "lemniscate"}}).trial_setup()
    raw = resolve_conditions(["raw"])[0]
    sticks = [run_trial(setup, raw, seed).stick for seed in (0, 1)]
    alpha = jse_alpha(np.concatenate([s[:, 1] for s in sticks]), 0.02)
    curve = []
    for strength in (0.0, 0.2, 0.4, 0.6, 0.8, 1.0):
        cfg = EngineConfig(strength_knob=True, assist_strength=strength)
        jse = [steering_entropy(_fly(cfg, s)[1], 0.02, alpha) for s in sticks]
        curve.append(float(np.mean(jse)))
    assert all(a > b for a, b in zip(curve, curve[1:], strict=False)), curve


def test_a_shakier_pilot_is_given_more_strength_and_a_faster_one_less():
    shaky, _ = _fly(ADAPT, _sticks(1500, 0.03, 0.3))
    steady, _ = _fly(ADAPT, _sticks(1500, 0.005, 0.3))
    fast, _ = _fly(ADAPT, _sticks(1500, 0.03, 1.0))
    assert shaky.strength[0] > steady.strength[0]
    assert shaky.strength[0] > fast.strength[0]


def test_the_learned_strength_rises_with_the_knob():
    sticks = _sticks(1500, 0.02, 0.3)
    learned = [
        _fly(EngineConfig(**{**ADAPT.to_mapping(), "assist_strength": s}), sticks)[0]
        for s in (0.25, 0.5, 0.75)
    ]
    values = [e.strength[0] for e in learned]
    assert values[0] <= values[1] <= values[2] and values[0] < values[2], values


def test_before_warmup_the_engine_flies_the_knobs_own_strength():
    engine, _ = _fly(
        EngineConfig(**{**ADAPT.to_mapping(), "strength_warmup": 10**5}), _sticks(400, 0.03, 0.3)
    )
    assert engine.strength == (0.5,)


def test_the_adapting_engine_continues_bit_identically_from_its_state():
    sticks = _sticks(700, 0.02, 0.3)
    a = IntentEngine(ADAPT, 3)
    for u in sticks[:400]:
        a.observe_and_prepare(u, a.select(u))
    b = IntentEngine(ADAPT, 3)
    b.load_state_dict(pickle.loads(pickle.dumps(a.state_dict())))
    for u in sticks[400:]:
        ra = a.observe_and_prepare(u, a.select(u))
        rb = b.observe_and_prepare(u, b.select(u))
        assert ra == rb
    assert a.strength == b.strength


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=5, max_size=120),
    st.floats(0.0, 1.0),
)
def test_full_authority_holds_under_the_knob_and_the_learned_strength(yaws, strength):
    """Whatever the strength and the learned state, a full stick selects the extreme and a
    centred one zero, and every selection is finite and inside the grid."""
    cfg = EngineConfig(strength_knob=True, strength_adapt=True, assist_strength=strength)
    engine = IntentEngine(cfg, 5)
    half = engine.library.half_step(1)
    for y in yaws:
        for u in (np.array([0.4, y, 0.0]), np.array([0.4, 1.0, 0.0]), np.array([0.4, 0.0, 0.0])):
            s = engine.select(u)
            assert np.isfinite(s.stick).all() and np.abs(s.stick).max() <= 1.0
            if abs(u[1]) >= 1.0 - half:
                assert s.stick[1] == math.copysign(1.0, u[1])
            elif abs(u[1]) < half:
                assert s.stick[1] == 0.0
            engine.observe_and_prepare(u, s)
