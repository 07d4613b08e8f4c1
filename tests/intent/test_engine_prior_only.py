"""The prior-only engine (beta = 0) skips the reward model yet selects as a learning one would."""

import dataclasses
import pickle

import numpy as np

from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.model_queue import ModelQueue
from tests.support.engine_flight import fly

FAST = EngineConfig(queue_length=4, train_samples=6, label_delay=3, belief_model="reward")
#: learns and predicts, but beta * mu <= 1e-300 and (beta * s)^2 underflows to 0, so its belief
#: is the prior's to the last bit: the selections the prior-only engine had while it still learned
VANISHING_BETA = 1e-300


def pilot(n_ticks, seed):
    """Smooth yaw with noise, steady speed and climb, in stick units."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / 50.0
    yaw = 0.6 * np.sin(2 * np.pi * 0.2 * t) + 0.05 * rng.standard_normal(n_ticks)
    return np.stack([np.full(n_ticks, 0.5), np.clip(yaw, -1, 1), np.zeros(n_ticks)], axis=1)


def counting(monkeypatch, calls):
    """Count ModelQueue.update/predict_front/rotate/tick calls per queue instance."""
    for name in ("update", "predict_front", "rotate", "tick"):
        original = getattr(ModelQueue, name)

        def wrapper(self, *args, _original=original, _name=name, **kwargs):
            calls[(id(self), _name)] = calls.get((id(self), _name), 0) + 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(ModelQueue, name, wrapper)


def test_prior_only_selects_as_before_without_touching_the_model(monkeypatch):
    calls: dict = {}
    counting(monkeypatch, calls)
    raws = pilot(90, seed=3)
    prior_only = IntentEngine(dataclasses.replace(FAST, beta=0.0), seed=7)
    learner = IntentEngine(dataclasses.replace(FAST, beta=VANISHING_BETA), seed=7)
    sels0, recs0 = fly(prior_only, raws)
    sels1, recs1 = fly(learner, raws)

    assert sels0 == sels1
    for a, b in zip(recs0, recs1, strict=True):
        np.testing.assert_array_equal(a.belief_mean, b.belief_mean)
        assert a.prepared == b.prepared
    queue0 = prior_only.reward_model.queue
    queue1 = learner.reward_model.queue
    assert not any(key[0] == id(queue0) for key in calls)
    assert calls[(id(queue1), "tick")] == 90  # learn (once labels are due), predict, rotate
    assert queue1.ticks == 90 - FAST.label_delay
    assert queue0.ticks == 0 and queue0.n_rfs == [0] * FAST.queue_length
    assert max(r.front_n_rfs[1] for r in recs1) > 0  # the learner did grow fields
    for r in recs0:
        assert r.front_n_rfs.tolist() == [0, 0, 0] and r.n_labelled == 0
        assert r.trusted_fraction.tolist() == [0.0, 0.0, 0.0]
        assert r.conf_median.tolist() == [0.0, 0.0, 0.0]


def test_prior_only_state_is_empty_and_replays_identically():
    cfg = dataclasses.replace(FAST, beta=0.0, adapt="all", n_primitives=21)
    raws = pilot(50, seed=4)
    engine = IntentEngine(cfg, seed=2)
    fly(engine, raws[:30])
    snapshot = pickle.loads(pickle.dumps(engine.state_dict()))
    reward = snapshot["reward"]
    assert reward["raw"] == [[]] * 3 and reward["pending"] == [[]] * 3
    assert reward["n_labelled"] == 0
    for group in reward["queue"]["models"]:
        assert all(model["rfs"]["c"] == [] for model in group)
    expected = fly(engine, raws[30:])
    restored = IntentEngine(cfg, seed=99)
    restored.load_state_dict(snapshot)
    assert fly(restored, raws[30:]) == expected
    twin = IntentEngine(cfg, seed=2)
    assert fly(twin, raws)[0][30:] == expected[0]
