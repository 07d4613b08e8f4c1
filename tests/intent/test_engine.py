"""IntentEngine invariants: full authority, cold start = raw, finite, deterministic, replayable."""

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from intent.config import EngineConfig
from intent.engine import IntentEngine, TickRecord
from intent.selector import Selector
from tests.support.engine_flight import assert_full_authority, fly

CFG = EngineConfig()
FAST = EngineConfig(
    queue_length=4, train_samples=6, label_delay=3
)  # same code paths, less LWPR work
#: the reward-likelihood belief (the paper's Eq. 2, adaptive_literal's), for its own internals
REWARD = dataclasses.replace(CFG, belief_model="reward")
FAST_REWARD = dataclasses.replace(FAST, belief_model="reward")
stick = st.floats(-1.0, 1.0, allow_nan=False)
sticks = st.lists(st.tuples(stick, stick, stick).map(np.array), min_size=1, max_size=14)


def pilot(n_ticks, seed=0, rate_hz=50.0):
    """A synthetic pilot: smooth yaw-rate profile plus noise, steady speed, a little climb."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / rate_hz
    yaw = 0.6 * np.sin(2 * np.pi * 0.2 * t) + 0.3 * np.sin(2 * np.pi * 0.53 * t)
    yaw += 0.05 * rng.standard_normal(n_ticks)
    speed = 0.5 + 0.2 * np.sin(2 * np.pi * 0.1 * t)
    climb = 0.3 * np.sin(2 * np.pi * 0.15 * t)
    return np.clip(np.stack([speed, yaw, climb], axis=1), -1, 1)


def assert_is_raw(selection, u, raw):
    """The selection is the raw primitive; at an exact tie between two grid points, either one."""
    expected = raw(u).stick
    grid = raw.__self__.library.grids[1]
    dist = np.abs(grid - np.clip(u[1], -1, 1))
    if np.sort(dist)[1] - dist.min() < 1e-9:
        assert abs(selection.stick[1] - np.clip(u[1], -1, 1)) <= dist.min() + 1e-12
        expected = expected.copy()
        expected[1] = selection.stick[1]
    np.testing.assert_array_equal(selection.stick, expected)


def state_bytes(engine):
    return pickle.dumps(engine.state_dict())


def test_first_selection_is_the_raw_input():
    engine = IntentEngine(CFG, seed=3)
    raw = Selector(CFG).raw
    for u in pilot(5, seed=1):
        assert_is_raw(IntentEngine(CFG, seed=3).select(u), u, raw)
    assert engine.select(np.zeros(3)).assisted


@settings(max_examples=10, deadline=None)
@given(raws=sticks)
@example(raws=[np.array([0.0, 0.15, 0.0])])  # an exact tie between two grid points
def test_cold_start_with_uniform_prior_reproduces_raw_input_exactly(raws):
    cfg = dataclasses.replace(FAST, prior="uniform")
    engine = IntentEngine(cfg, seed=0)
    raw = Selector(cfg).raw
    for u in raws[: cfg.label_delay + 1]:  # no label has been learned yet: cold start
        s = engine.select(u)
        assert_is_raw(s, u, raw)
        engine.observe_and_prepare(u, s)


def test_prior_only_with_uniform_prior_is_raw_input_for_the_whole_flight():
    cfg = dataclasses.replace(FAST, prior="uniform", beta=0.0)
    engine = IntentEngine(cfg, seed=5)
    raw = Selector(cfg).raw
    for u in pilot(60, seed=2):
        s = engine.select(u)
        assert_is_raw(s, u, raw)
        engine.observe_and_prepare(u, s)


@settings(max_examples=12, deadline=None)
@given(
    raws=sticks,
    selector=st.sampled_from(["posterior", "nearest"]),
    beta=st.sampled_from([0.0, 8.0, 64.0]),
    belief=st.sampled_from(["predictive", "reward"]),
)
def test_full_authority_for_any_history(raws, selector, beta, belief):
    cfg = dataclasses.replace(FAST, selector=selector, beta=beta, belief_model=belief)
    engine = IntentEngine(cfg, seed=1)
    fly(engine, raws)
    assert_full_authority(engine)


@settings(max_examples=10, deadline=None)
@given(raws=sticks, adapt=st.sampled_from(["yaw", "all"]))
def test_belief_and_everything_leaving_a_step_is_finite(raws, adapt):
    cfg = dataclasses.replace(FAST, adapt=adapt, n_primitives=41)
    engine = IntentEngine(cfg, seed=2)
    # alternate the given input with extremes to stress the models
    raws = [r for u in raws for r in (u, -np.sign(u))]
    sels, recs = fly(engine, raws)
    for s, r in zip(sels, recs, strict=True):
        assert np.isfinite(s.stick).all() and np.isfinite(s.action).all()
        row = r.as_flat_dict(compute_us=1.0)
        assert all(math.isfinite(float(v)) for v in row.values())
        assert np.all(r.belief_lower <= r.belief_mean + 1e-12)
        assert np.all(r.belief_mean <= r.belief_upper + 1e-12)
        for logb in r.prepared.log_belief:
            assert np.isfinite(logb).all() and (logb <= 1e-12).all()
            assert np.exp(logb).sum() <= 1.0 + 1e-9


@pytest.mark.parametrize("bad", [[math.nan, 0.0, 0.0], [0.0, math.inf, 0.0], [0.0, 0.0, -math.inf]])
def test_non_finite_input_is_rejected_before_any_state_change(bad):
    raws = pilot(30, seed=4)
    engine, twin = IntentEngine(FAST, seed=9), IntentEngine(FAST, seed=9)
    fly(engine, raws[:15])
    fly(twin, raws[:15])
    before = state_bytes(engine)
    good = engine.select(raws[15])
    with pytest.raises(ValueError, match="raw_action"):
        engine.observe_and_prepare(np.array(bad), good)
    with pytest.raises(ValueError, match="raw_action"):
        engine.select(np.array(bad))
    broken = dataclasses.replace(good, stick=np.array(bad))
    with pytest.raises(ValueError, match="selection"):
        engine.observe_and_prepare(raws[15], broken)
    with pytest.raises(ValueError, match="shape"):
        engine.observe_and_prepare(np.zeros(2), good)
    assert state_bytes(engine) == before
    assert fly(engine, raws[15:])[1] == fly(twin, raws[15:])[1]


def test_same_seed_and_inputs_give_bit_identical_records():
    raws = pilot(40, seed=6)
    a = fly(IntentEngine(CFG, seed=11), raws)
    b = fly(IntentEngine(CFG, seed=11), raws)
    assert a[1] == b[1] and a[0] == b[0]
    c = fly(IntentEngine(CFG, seed=12), raws)
    assert c[1] != a[1]  # the seed drives the training draws and the resampling


def test_state_dict_round_trip_continues_identically():
    raws = pilot(70, seed=7)
    engine = IntentEngine(CFG, seed=21)
    fly(engine, raws[:40])
    snapshot = pickle.loads(pickle.dumps(engine.state_dict()))
    expected = fly(engine, raws[40:])
    restored = IntentEngine(CFG, seed=999)
    restored.load_state_dict(snapshot)
    assert restored.tick == 40
    assert fly(restored, raws[40:]) == expected
    again = IntentEngine(CFG, seed=0)
    again.load_state_dict(snapshot)  # the snapshot was not consumed or mutated
    assert fly(again, raws[40:]) == expected


def test_load_state_dict_rejects_other_configs_and_reset_restarts():
    engine = IntentEngine(FAST, seed=3)
    raws = pilot(20, seed=8)
    first = fly(engine, raws)
    with pytest.raises(ValueError, match="different EngineConfig"):
        IntentEngine(dataclasses.replace(FAST, beta=1.0)).load_state_dict(engine.state_dict())
    engine.reset()
    assert engine.tick == 0 and fly(engine, raws) == first


def test_memory_is_bounded_by_the_queue_not_the_flight():
    engine = IntentEngine(FAST_REWARD, seed=4)
    raws = pilot(260, seed=9)
    fly(engine, raws[:60])
    size_60 = len(state_bytes(engine))
    fly(engine, raws[60:])
    size_260 = len(state_bytes(engine))
    assert size_260 <= 1.05 * size_60
    state = engine.state_dict()["reward"]
    assert len(state["pending"][0]) == FAST.label_delay
    assert len(state["raw"][0]) == FAST.label_delay
    assert len(state["queue"]["models"]) == FAST.queue_length


def test_predictive_memory_is_bounded_by_the_noise_queue_not_the_flight():
    # the noise queue learns when it sizes the prior (centre_width=noise)
    cfg = dataclasses.replace(FAST, noise_queue_length=20, centre_width="noise")
    engine = IntentEngine(cfg, seed=4)
    raws = pilot(400, seed=9)
    fly(engine, raws[:100])
    size_100 = len(state_bytes(engine))
    fly(engine, raws[100:])
    assert len(state_bytes(engine)) <= 1.05 * size_100
    noise = engine.state_dict()["predictive"]["noise"]
    assert len(noise["sticks"]) == 2 * cfg.noise_window + 1
    assert len(noise["queue"]["models"]) == cfg.noise_queue_length
    (centre,) = engine.state_dict()["predictive"]["centre_models"]
    assert len(centre["pending"]) == int(np.ceil(3 * cfg.centre_label_sigma)) + 1
    assert len(centre["theta"]) == cfg.centre_taps


def test_front_model_covers_the_dense_set_with_trustworthy_fields():
    """Section 4's warning: with the reference's forgetting (0.999) no field is ever trusted."""
    raws = pilot(160, seed=10)
    recs = fly(IntentEngine(REWARD, seed=1), raws)[1]
    trusted = np.array([r.trusted_fraction[1] for r in recs[40:]])
    assert trusted.mean() >= 0.9
    assert np.median([r.conf_median[1] for r in recs[40:]]) > 0.0
    reference = dataclasses.replace(
        REWARD, lwpr_init_lambda=0.999, lwpr_final_lambda=0.99999, lwpr_tau_lambda=0.9999
    )
    cold = fly(IntentEngine(reference, seed=1), raws[:80])[1]
    assert max(r.trusted_fraction[1] for r in cold) == 0.0


def test_learning_pulls_the_selection_towards_the_pilot_beyond_the_prior():
    raws = pilot(200, seed=12)

    def lag(cfg):
        sels = fly(IntentEngine(cfg, seed=2), raws)[0]
        err = np.array([s.stick[1] for s in sels]) - raws[:, 1]
        return float(np.sqrt(np.mean(err[60:] ** 2)))

    assert lag(REWARD) < lag(dataclasses.replace(REWARD, beta=0.0))


def test_three_adapted_dimensions_each_have_their_own_set_and_model():
    cfg = dataclasses.replace(FAST, adapt="all", n_primitives=21)
    engine = IntentEngine(cfg, seed=5)
    recs = fly(engine, pilot(40, seed=13))[1]
    assert recs[-1].prepared.dims == (0, 1, 2)
    assert all(n >= 3 for n in recs[-1].n_available)
    assert all(f > 0 for f in recs[-1].trusted_fraction)
    for d in range(3):
        u = np.zeros(3)
        u[d] = -1.0
        assert engine.select(u).stick[d] == -1.0


@pytest.mark.parametrize(
    "variant",
    [
        dict(selector="nearest", label_delay=1, bases="squared"),
        dict(candidate_input=True),
        dict(n_available=7, prior="uniform"),
        dict(eps=1.0),
        dict(window=1),
    ],
)
def test_variants_run_and_keep_full_authority(variant):
    cfg = dataclasses.replace(FAST, **variant)
    engine = IntentEngine(cfg, seed=6)
    recs = fly(engine, pilot(25, seed=14))[1]
    assert all(np.isfinite(r.belief_mean).all() for r in recs)
    assert engine.select(np.array([0.0, 1.0, 0.0])).stick[1] == 1.0


def test_the_prepared_set_drives_an_identical_selection_in_another_process():
    engine = IntentEngine(CFG, seed=8)
    _, recs = fly(engine, pilot(30, seed=15))
    prepared = pickle.loads(pickle.dumps(recs[-1].prepared))
    remote = Selector(CFG)
    for u in pilot(20, seed=16):
        assert remote.select(prepared, u) == engine.select(u)
    record = pickle.loads(pickle.dumps(recs[-1]))
    assert isinstance(record, TickRecord) and record == recs[-1]


def test_flat_record_keys_are_stable_whatever_the_config():
    rec_yaw = fly(IntentEngine(FAST), pilot(3))[1][-1].as_flat_dict(compute_us=12.5)
    rec_all = fly(IntentEngine(dataclasses.replace(FAST, adapt="all")), pilot(3))[1][
        -1
    ].as_flat_dict()
    assert list(rec_yaw) == list(rec_all)
    assert rec_yaw["compute_us"] == 12.5 and rec_all["compute_us"] == 0.0
    for key in (
        "raw_yaw",
        "sel_yaw",
        "sel_yaw_rate_rad_s",
        "belief_mean_yaw",
        "belief_lo_yaw",
        "belief_hi_yaw",
        "front_n_rfs_yaw",
        "trusted_frac_yaw",
        "assisted",
    ):
        assert key in rec_yaw
