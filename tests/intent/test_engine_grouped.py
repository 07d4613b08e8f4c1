"""Three adapted dimensions learn in one grouped queue, with the records of one queue each.

The per-dimension engine below is the engine before the grouping: one single-group reward model
(a plain queue) per adapted dimension, learned one after the other, with the same generator
draws. It swaps the engine's reward model for an adapter (the engine's only collaborator there)
and writes the state layout of engine state version 2, which the engine must still load.
"""

import dataclasses
import pickle

import numpy as np
import pytest

from intent.config import EngineConfig
from intent.engine import STATE_VERSION, IntentEngine
from intent.reward import RewardModel
from tests.support.engine_flight import fly

#: the grouping under test is the reward model's (intent.reward), so the reward belief
FAST = EngineConfig(
    queue_length=4,
    train_samples=6,
    label_delay=3,
    adapt="all",
    n_primitives=41,
    belief_model="reward",
)


class PerDimensionRewards:
    """One plain-queue reward model per adapted dimension, behind the grouped model's calls."""

    def __init__(self, cfg, dense, is_speed):
        self.models = [RewardModel(cfg, [g], [s]) for g, s in zip(dense, is_speed, strict=True)]

    def learn_and_predict(self, raw_values, summaries):
        pairs = zip(self.models, raw_values, summaries, strict=True)
        return tuple(m.learn_and_predict([r], [s])[0] for m, r, s in pairs)

    def draw_training(self, group, summary, rng):
        self.models[group].draw_training(0, summary, rng)

    @property
    def n_labelled(self):
        return self.models[0].n_labelled

    def state_dict(self):
        """Engine state version 2's layout: a plain queue and flat buffers per dimension."""
        out = []
        for m in self.models:
            s = m.state_dict()
            out.append({**s, "raw": s["raw"][0], "pending": s["pending"][0]})
        return out


def per_dimension_engine(cfg, seed):
    engine = IntentEngine(cfg, seed=seed)
    is_speed = [d == 0 for d in cfg.adapted_dims]
    engine._reward = PerDimensionRewards(
        cfg, [engine.library.grids[d] for d in cfg.adapted_dims], is_speed
    )
    return engine


def pilot(n_ticks, seed):
    """Every dimension moves: speed, yaw and climb profiles plus noise, in stick units."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / 50.0
    speed = 0.5 + 0.3 * np.sin(2 * np.pi * 0.1 * t) + 0.03 * rng.standard_normal(n_ticks)
    yaw = 0.6 * np.sin(2 * np.pi * 0.2 * t) + 0.05 * rng.standard_normal(n_ticks)
    climb = 0.4 * np.sin(2 * np.pi * 0.15 * t + 1.0) + 0.03 * rng.standard_normal(n_ticks)
    return np.clip(np.stack([speed, yaw, climb], axis=1), -1, 1)


@pytest.mark.parametrize(
    "cfg",
    [
        EngineConfig(adapt="all", belief_model="reward"),
        dataclasses.replace(FAST, bases="squared", label_delay=1, lwpr_w_prune=0.6, hold_ticks=0),
    ],
    ids=["defaults", "squared-H1-pruning"],
)
def test_grouped_engine_records_equal_the_per_dimension_engine(cfg):
    raws = pilot(300, seed=1)
    grouped = fly(IntentEngine(cfg, seed=5), raws)
    separate = fly(per_dimension_engine(cfg, seed=5), raws)
    assert grouped[0] == separate[0]
    assert grouped[1] == separate[1]  # TickRecord equality: every field, arrays exactly
    late = grouped[1][-1]
    assert late.n_labelled == 300 - cfg.label_delay and (late.front_n_rfs > 0).all()
    assert (late.trusted_fraction > 0).all()  # every dimension learned, not just the prior


def test_a_version_2_state_loads_and_continues_identically():
    raws = pilot(140, seed=2)
    old = per_dimension_engine(FAST, seed=3)
    fly(old, raws[:80])
    state = old.state_dict()
    state["version"] = 2
    state["rewards"] = state.pop("reward")
    state = pickle.loads(pickle.dumps(state))
    expected = fly(old, raws[80:])
    restored = IntentEngine(FAST, seed=0)
    restored.load_state_dict(state)
    assert fly(restored, raws[80:]) == expected
    assert restored.state_dict()["version"] == STATE_VERSION == 3


def test_other_state_versions_and_layouts_are_refused():
    engine = IntentEngine(FAST, seed=1)
    fly(engine, pilot(10, seed=3))
    state = engine.state_dict()
    before = pickle.dumps(engine.state_dict())
    with pytest.raises(ValueError, match="version 1 is not supported: expected 2 or 3"):
        engine.load_state_dict({**state, "version": 1})
    one_dim = IntentEngine(dataclasses.replace(FAST, adapt="yaw"), seed=1).state_dict()
    with pytest.raises(ValueError, match="3 dimension"):
        engine.load_state_dict({**state, "reward": one_dim["reward"]})
    v2 = {**state, "version": 2, "rewards": [state["reward"]]}
    with pytest.raises(ValueError, match="3 reward state"):
        engine.load_state_dict(v2)
    assert pickle.dumps(engine.state_dict()) == before
