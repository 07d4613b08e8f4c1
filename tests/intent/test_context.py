"""The vehicle context argument of ``observe_and_prepare``: validated, picklable, and inert in
the engine that does not use it (None and any context give today's engine bit for bit)."""

import hashlib
import math
import pickle

import numpy as np
import pytest

from intent.config import EngineConfig
from intent.context import VehicleContext
from intent.engine import IntentEngine
from vehicle.state import VehicleState

#: today's engine before the context existed (commit b07f43a), on ``_sticks(400, 2)``, seed 7:
#: the digest of every selection and prepared set (the engine without the context must keep it)
GOLDEN = {
    "yaw": "0d8f42457b215597208d2508b6c87947a06720f6c246c3f01f50fbf29667d0b7",
    "all": "40639a7973b0932647b53f6a71bcf0dbc2fa880cbce04f92bcc0af57c744a6de",
}


def _sticks(n_ticks, seed, rate_hz=50.0):
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / rate_hz
    yaw = 0.6 * np.sin(2 * np.pi * 0.2 * t) + 0.3 * np.sin(2 * np.pi * 0.53 * t)
    yaw += 0.05 * rng.standard_normal(n_ticks)
    speed = 0.5 + 0.2 * np.sin(2 * np.pi * 0.1 * t)
    climb = 0.3 * np.sin(2 * np.pi * 0.15 * t)
    return np.clip(np.stack([speed, yaw, climb], axis=1), -1, 1)


def _contexts(n_ticks, seed):
    """A vehicle flying a wobbly circle: position, velocity, heading and rates per tick."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_ticks):
        a = 0.02 * k
        out.append(
            VehicleContext(
                (3.0 * math.cos(a), 3.0 * math.sin(a), -2.0 + 0.01 * rng.standard_normal()),
                (-0.06 * math.sin(a) * 50, 0.06 * math.cos(a) * 50, 0.0),
                math.atan2(math.sin(a + math.pi / 2), math.cos(a + math.pi / 2)),
                tuple(0.1 * rng.standard_normal(3)),
            )
        )
    return out


def _digest(cfg, contexts=None, seed=7):
    engine = IntentEngine(cfg, seed=seed)
    h = hashlib.sha256()
    for k, u in enumerate(_sticks(400, 2)):
        s = engine.select(u)
        r = engine.observe_and_prepare(u, s, None if contexts is None else contexts[k])
        h.update(s.stick.tobytes())
        for v, b in zip(r.prepared.values, r.prepared.log_belief, strict=True):
            h.update(v.tobytes())
            h.update(b.tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("adapt", ["yaw", "all"])
def test_no_context_is_todays_engine_bit_for_bit(adapt):
    cfg = EngineConfig(adapt=adapt)
    assert _digest(cfg) == GOLDEN[adapt]


@pytest.mark.parametrize("adapt", ["yaw", "all"])
def test_a_context_changes_nothing_in_the_engine_that_does_not_use_it(adapt):
    cfg = EngineConfig(adapt=adapt)
    assert _digest(cfg, _contexts(400, 3)) == GOLDEN[adapt]


def test_the_default_engine_with_context_is_deterministic_given_the_seed():
    cfg = EngineConfig()
    ctx = _contexts(400, 3)
    assert _digest(cfg, ctx, seed=4) == _digest(cfg, ctx, seed=4)


def test_a_bad_context_is_refused_and_changes_nothing():
    engine = IntentEngine(EngineConfig(), seed=1)
    u = np.array([0.3, 0.2, 0.0])
    before = pickle.dumps(engine.state_dict())
    with pytest.raises(ValueError, match="context must be a VehicleContext"):
        engine.observe_and_prepare(u, engine.select(u), {"pos": (0, 0, 0)})
    assert pickle.dumps(engine.state_dict()) == before


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"pos_ned_m": (0.0, float("nan"), 0.0)}, "pos_ned_m"),
        ({"vel_ned_m_s": (1.0, 2.0)}, "vel_ned_m_s"),
        ({"yaw_rad": float("inf")}, "yaw_rad"),
        ({"body_rates_rad_s": "abc"}, "body_rates_rad_s"),
    ],
)
def test_a_context_with_bad_fields_names_the_field(kwargs, name):
    with pytest.raises(ValueError, match=f"context.{name}="):
        VehicleContext(**kwargs)


def test_context_from_a_vehicle_state_and_over_the_wire():
    state = VehicleState(
        yaw_rad=0.4,
        roll_rate_rad_s=0.1,
        pitch_rate_rad_s=-0.2,
        yaw_rate_rad_s=0.3,
        vel_ned_m_s=(1.0, 0.5, -0.1),
        pos_ned_m=(4.0, -3.0, -2.0),
    )
    ctx = VehicleContext.from_state(state)
    assert ctx.pos_ned_m == (4.0, -3.0, -2.0) and ctx.vel_ned_m_s == (1.0, 0.5, -0.1)
    assert ctx.yaw_rad == 0.4 and ctx.body_rates_rad_s == (0.1, -0.2, 0.3)
    assert all(type(v) is float for v in ctx.pos_ned_m + ctx.vel_ned_m_s)
    assert VehicleContext.from_wire(ctx.to_wire()) == ctx
    assert VehicleContext.from_wire(None) is None
    assert pickle.loads(pickle.dumps(ctx)) == ctx
    assert ctx.speed_m_s == pytest.approx(math.hypot(1.0, 0.5))
