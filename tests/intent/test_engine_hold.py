"""The hold rule: a still stick gives a still selection, a moved stick is followed at once."""

import dataclasses
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.selector import Selector

#: the wander the hold removes is the reward belief's (the predictive one converges on a still
#: stick by itself); the rule's invariants hold for either belief
FAST = EngineConfig(
    queue_length=4, train_samples=6, label_delay=3, hold_ticks=3, belief_model="reward"
)
HELD = np.array([0.5, 0.3, 0.0])


def moving(n_ticks, seed=0):
    """A sweeping yaw stick (so the belief has somewhere to come from), steady speed."""
    t = np.arange(n_ticks) / 50.0
    yaw = 0.6 * np.sin(2 * np.pi * 0.3 * t + seed)
    return np.stack([np.full(n_ticks, 0.5), yaw, np.zeros(n_ticks)], axis=1)


def fly(engine, raws):
    """Both halves per tick; the selections."""
    sels = []
    for u in raws:
        sels.append(engine.select(u))
        engine.observe_and_prepare(u, sels[-1])
    return sels


def yaw(sels):
    return np.array([s.stick[1] for s in sels])


@pytest.mark.parametrize("tremor", [0.0, 0.003])
def test_a_held_stick_gives_one_selection_where_without_the_hold_it_wanders(tremor):
    rng = np.random.default_rng(1)
    still = np.tile(HELD, (100, 1))
    still[:, 1] += tremor * rng.standard_normal(100)
    raws = np.vstack([moving(120), still])
    held = yaw(fly(IntentEngine(FAST, seed=1), raws))[120:]
    free = yaw(fly(IntentEngine(dataclasses.replace(FAST, hold_ticks=0), seed=1), raws))[120:]
    assert np.unique(held[-60:]).size == 1
    assert abs(held[-1] - HELD[1]) <= FAST.hold_band
    assert np.unique(free[-60:]).size > 1  # the belief moves the selection under a still stick
    if tremor == 0.0:  # once within the band, the selection only ever gets closer to the stick
        gap = np.abs(held - HELD[1])
        inside = np.flatnonzero(gap <= FAST.hold_band)[0]
        assert np.all(np.diff(gap[inside:]) <= 1e-12)


def test_a_moved_stick_is_followed_at_once():
    engine = IntentEngine(FAST, seed=2)
    sels = fly(engine, np.vstack([moving(120), np.tile(HELD, (60, 1))]))
    assert np.unique(yaw(sels[-10:])).size == 1
    before = sels[-1].stick[1]
    step = HELD + np.array([0.0, 0.2, 0.0])
    after = engine.select(step)
    assert not after.held and after.stick[1] > before
    # a slow drift beyond the tolerance is followed too
    drift = [HELD + np.array([0.0, -0.004 * i, 0.0]) for i in range(1, 40)]
    drifted = yaw(fly(engine, drift))
    assert drifted[-1] < before - 0.04


def test_full_authority_beats_the_hold():
    engine = IntentEngine(FAST, seed=3)
    fly(engine, np.vstack([moving(80), np.tile([0.5, 0.99, 0.0], (30, 1))]))
    assert engine.select(np.array([0.5, 1.0, 0.0])).stick[1] == 1.0
    engine = IntentEngine(FAST, seed=3)
    fly(engine, np.vstack([moving(80), np.tile([0.5, 0.005, 0.0], (30, 1))]))
    assert engine.select(np.array([0.5, 0.0, 0.0])).stick[1] == 0.0


stick = st.floats(-1.0, 1.0, allow_nan=False)
# repeated and nearly repeated values, so that the hold's stillness test is met often
sticks = st.lists(
    st.sampled_from([0.0, 0.01, 0.0100001, 0.3, 0.301, -0.5]) | stick, min_size=4, max_size=30
)


@settings(max_examples=15, deadline=None)
@given(ys=sticks)
def test_uniform_prior_with_the_hold_is_still_exactly_raw_input(ys):
    cfg = dataclasses.replace(FAST, prior="uniform", beta=0.0)
    engine = IntentEngine(cfg, seed=0)
    grid = engine.library.grids[1]
    for y in ys:
        u = np.array([0.5, y, 0.0])
        s = engine.select(u)
        assert abs(s.stick[1] - y) <= np.min(np.abs(grid - y)) + 1e-12  # held only at a tie
        engine.observe_and_prepare(u, s)


@settings(max_examples=15, deadline=None)
@given(ys=sticks, seed=st.integers(0, 100))
def test_a_held_selection_is_the_previous_one_and_within_the_band(ys, seed):
    engine = IntentEngine(FAST, seed=seed)
    free = Selector(dataclasses.replace(FAST, hold_ticks=0))
    fly(engine, moving(30, seed))
    previous = None
    for y in ys:
        u = np.array([0.5, y, 0.0])
        prepared = engine.prepared
        s = engine.select(u)
        unheld = free.select(prepared, u)
        if s.held:  # the previous selection, near the stick, and no farther than the choice
            assert s.stick[1] == previous and abs(previous - y) <= FAST.hold_band
            assert abs(previous - y) <= abs(unheld.stick[1] - y)
        else:
            assert s == dataclasses.replace(unheld, held=False)
        engine.observe_and_prepare(u, s)
        previous = s.stick[1]


def test_hold_state_round_trips_and_travels_with_the_prepared_set():
    raws = np.vstack([moving(60), np.tile(HELD, (40, 1))])
    engine = IntentEngine(FAST, seed=4)
    fly(engine, raws[:70])
    assert engine.prepared.hold is not None
    snapshot = pickle.loads(pickle.dumps(engine.state_dict()))
    remote = Selector(FAST).select(pickle.loads(pickle.dumps(engine.prepared)), raws[70])
    assert remote == engine.select(raws[70])
    expected = fly(engine, raws[70:])
    restored = IntentEngine(FAST, seed=0)
    restored.load_state_dict(snapshot)
    assert fly(restored, raws[70:]) == expected
    assert any(s.held for s in expected)


@pytest.mark.parametrize(
    "key, value",
    [("hold_ticks", -1), ("hold_ticks", 1.5), ("hold_tolerance", -0.1), ("hold_band", 3.0)],
)
def test_bad_hold_settings_are_rejected_naming_the_key(key, value):
    with pytest.raises(ValueError, match=key):
        EngineConfig.from_mapping({key: value})
