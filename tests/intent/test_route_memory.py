"""The route memory (intent.route_memory) inside the engine: no harm where it knows nothing,
out of the way within half a second when the pilot leaves the route, bounded, replayable."""

import dataclasses
import math
import pickle

import numpy as np
import pytest

from intent.config import EngineConfig
from intent.context import VehicleContext
from intent.engine import IntentEngine
from intent.route_memory import RouteMemory
from tests.support.engine_flight import assert_full_authority

#: the memory on, with the engine's cheaper learner settings (same code paths)
MEM = EngineConfig(memory_enabled=True, queue_length=4, train_samples=6, label_delay=3)
OFF = dataclasses.replace(MEM, memory_enabled=False)
RATE_HZ = MEM.rate_hz
SPEED_M_S = 0.5
#: the circle's yaw stick: v / R over the yaw range (R = 1 m)
CIRCLE_STICK = SPEED_M_S / 1.0 / MEM.yaw_rate_max_rad_s


class Unicycle:
    """A vehicle that flies the selected yaw rate at a constant speed (the test's stand-in for
    the closed loop: the context follows what the engine selected)."""

    def __init__(self, yaw_rad: float = 0.0, north_m: float = 0.0, east_m: float = 0.0):
        self.north, self.east, self.yaw = north_m, east_m, yaw_rad

    def context(self) -> VehicleContext:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return VehicleContext(
            (self.north, self.east, -2.0), (SPEED_M_S * c, SPEED_M_S * s, 0.0), self.yaw
        )

    def fly(self, yaw_stick: float, yaw_rate_max_rad_s: float) -> None:
        dt = 1.0 / RATE_HZ
        self.yaw += yaw_stick * yaw_rate_max_rad_s * dt
        self.north += SPEED_M_S * math.cos(self.yaw) * dt
        self.east += SPEED_M_S * math.sin(self.yaw) * dt


def circle_stick(n_ticks: int, seed: int, yaw: float = CIRCLE_STICK) -> np.ndarray:
    """A pilot holding a circle: the circle's yaw stick plus a little tremor, speed 0.4."""
    rng = np.random.default_rng(seed)
    out = np.zeros((n_ticks, 3))
    out[:, 0] = 0.4
    out[:, 1] = yaw + 0.03 * rng.standard_normal(n_ticks)
    return out


def fly(engine: IntentEngine, raws: np.ndarray, vehicle: Unicycle) -> tuple[list, list]:
    """Fly the engine in the unicycle's loop; the selections, records and memory weights."""
    recs, weights = [], []
    for u in raws:
        sel = engine.select(u)
        recs.append(engine.observe_and_prepare(u, sel, vehicle.context()))
        weights.append(engine.memory_weight[0])
        vehicle.fly(float(sel.stick[1]), engine.config.yaw_rate_max_rad_s)
    return recs, weights


LAP_TICKS = int(round(2.0 * math.pi * 1.0 / SPEED_M_S * RATE_HZ))  # ~628


def test_a_first_pass_is_the_engine_without_memory_bit_for_bit():
    # most of a first lap of a circle and a place never flown (a straight line on from it): the
    # memory has nothing there, so every record and prepared set equals the engine's without
    raws = circle_stick(int(0.8 * LAP_TICKS), seed=1)
    straight = circle_stick(300, seed=2, yaw=0.0)
    raws = np.vstack([raws, straight])
    on, off = IntentEngine(MEM, seed=4), IntentEngine(OFF, seed=4)
    rec_on, w_on = fly(on, raws, Unicycle())
    rec_off, _ = fly(off, raws, Unicycle())
    assert max(w_on) == 0.0
    assert rec_on == rec_off  # TickRecord equality: every array exactly equal
    for a, b in zip(rec_on, rec_off, strict=True):
        for va, vb in zip(a.prepared.values, b.prepared.values, strict=True):
            np.testing.assert_array_equal(va, vb)
        for la, lb in zip(a.prepared.log_belief, b.prepared.log_belief, strict=True):
            np.testing.assert_array_equal(la, lb)
    assert on.route_memory.size > 0  # it did remember the pass


def test_later_laps_use_the_memory_and_suggest_the_route_s_shape():
    engine = IntentEngine(MEM, seed=2)
    recs, weights = fly(engine, circle_stick(4 * LAP_TICKS, seed=3), Unicycle())
    later = np.array(weights[2 * LAP_TICKS :])
    assert later.mean() > 0.5
    s = engine._suggestion
    assert s is not None and s.passes >= 2
    # the remembered curvature times the speed: the circle's yaw stick (within the tremor)
    assert s.stick[1] == pytest.approx(CIRCLE_STICK, abs=0.03)
    off = IntentEngine(OFF, seed=2)
    rec_off, _ = fly(off, circle_stick(4 * LAP_TICKS, seed=3), Unicycle())
    assert recs[-1] != rec_off[-1]  # the memory changed the flight


@pytest.mark.parametrize("how", ["turn_off", "other_way"])
def test_leaving_the_route_drops_the_weight_below_a_tenth_within_half_a_second(how):
    engine = IntentEngine(MEM, seed=1)
    vehicle = Unicycle()
    _, weights = fly(engine, circle_stick(3 * LAP_TICKS, seed=5), vehicle)
    assert weights[-1] > 0.3  # it was following the memory
    if how == "turn_off":
        raws = circle_stick(int(RATE_HZ), seed=6, yaw=-0.5)  # steer out of the circle
    else:
        vehicle.yaw += math.pi  # the same circle, the other way round
        raws = circle_stick(int(RATE_HZ), seed=6, yaw=-CIRCLE_STICK)
    _, weights = fly(engine, raws, vehicle)
    half_s = int(0.5 * RATE_HZ)
    assert max(weights[half_s:]) < 0.1
    assert weights[half_s - 1] < 0.1


def test_memory_stays_under_its_cap_over_an_hour_of_flight():
    # the memory alone, fed an hour of contexts on a repeating course (at 10 Hz, so cheap)
    cfg = EngineConfig(memory_enabled=True, rate_hz=10.0, memory_max_samples=600)
    memory = RouteMemory(cfg)
    dt = 1.0 / cfg.rate_hz
    omega = 1.0 / 1.5  # a circle of 1.5 m at 1 m/s
    sizes = []
    for k in range(int(3600 * cfg.rate_hz)):
        th = omega * k * dt
        ctx = VehicleContext(
            (1.5 * math.sin(th), 1.5 * (1.0 - math.cos(th)), -2.0),
            (math.cos(th), math.sin(th), 0.0),
            th,
        )
        memory.observe(np.array([0.8, 0.33, 0.0]), ctx, k * dt)
        if k % 997 == 0:
            sizes.append(memory.size)
    assert memory.n_stored > 10 * cfg.memory_max_samples  # it kept storing for the hour
    assert max(sizes) <= cfg.memory_max_samples and memory.size == cfg.memory_max_samples
    assert sum(len(m) for m in memory._cells.values()) == memory.size  # the grid follows the ring


def test_full_authority_holds_with_the_memory_on():
    engine = IntentEngine(MEM, seed=3)
    _, weights = fly(engine, circle_stick(3 * LAP_TICKS, seed=7), Unicycle())
    assert weights[-1] > 0.3  # the memory is moving the belief now
    assert_full_authority(engine, speed_stick=0.4)


def test_a_uniform_belief_stays_raw_input_with_the_memory_on():
    cfg = dataclasses.replace(MEM, prior="uniform")
    engine = IntentEngine(cfg, seed=3)
    vehicle = Unicycle()
    for u in circle_stick(3 * LAP_TICKS, seed=8):
        s = engine.select(u)
        nearest = engine.selector.raw(u).stick[1]
        assert s.stick[1] == nearest or abs(s.stick[1] - u[1]) == pytest.approx(
            abs(nearest - u[1]), abs=1e-12
        )
        engine.observe_and_prepare(u, s, vehicle.context())
        vehicle.fly(float(s.stick[1]), cfg.yaw_rate_max_rad_s)
    assert engine._suggestion is not None and engine._suggestion.confidence > 0.5


def test_all_three_axes_get_a_suggestion_under_adapt_all():
    cfg = dataclasses.replace(MEM, adapt="all")
    engine = IntentEngine(cfg, seed=1)
    raws = circle_stick(3 * LAP_TICKS, seed=9)
    raws[:, 2] = 0.2
    fly(engine, raws, Unicycle())
    s = engine._suggestion
    assert s is not None and min(engine.memory_weight) > 0.3
    assert s.stick[0] == pytest.approx(0.4, abs=1e-9)
    assert s.stick[2] == pytest.approx(0.2, abs=1e-9)


def test_state_dict_round_trip_continues_identically():
    raws = circle_stick(3 * LAP_TICKS, seed=10)
    engine, vehicle = IntentEngine(MEM, seed=6), Unicycle()
    fly(engine, raws[: 2 * LAP_TICKS], vehicle)
    state = pickle.loads(pickle.dumps(engine.state_dict()))
    assert state["memory"] is not None and len(state["memory"]["seq"]) > 0
    twin = IntentEngine(MEM, seed=0)
    twin.load_state_dict(state)
    twin_vehicle = Unicycle(vehicle.yaw, vehicle.north, vehicle.east)
    rec_a, w_a = fly(engine, raws[2 * LAP_TICKS :], vehicle)
    rec_b, w_b = fly(twin, raws[2 * LAP_TICKS :], twin_vehicle)
    assert max(w_a) > 0.3
    assert rec_a == rec_b and w_a == w_b


def test_a_memory_state_of_another_capacity_is_refused():
    engine = IntentEngine(MEM, seed=0)
    state = engine.state_dict()
    memory = RouteMemory(dataclasses.replace(MEM, memory_max_samples=64))
    with pytest.raises(ValueError, match="memory_max_samples"):
        memory.load_state_dict(state["memory"])


@pytest.mark.parametrize(
    ("key", "value", "allowed"),
    [
        ("memory_radius_m", 0.0, "(0, 10]"),
        ("memory_heading_tol_rad", 4.0, "(0, 3.14159]"),
        ("memory_lookahead_m", -1.0, "(0, 10]"),
        ("memory_spacing_m", 2.0, "(0, 1]"),
        ("memory_max_samples", 8, "[16, 1e+06]"),
        ("memory_exclude_s", -1.0, "[0, 3600]"),
        ("memory_half_life_s", 0.0, "(0, 1e+06]"),
        ("memory_min_passes", 0.5, "[1, 100]"),
        ("memory_spread", 0.0, "(0, 2]"),
        ("memory_track_m", 11.0, "[0, 10]"),
        ("memory_agree", 0.0, "(0, 2]"),
        ("memory_agree_tau_s", math.nan, "[0, 10]"),
        ("memory_pull", 1.5, "[0, 1]"),
        ("memory_narrow", 0.99, "[0, 0.95]"),
        ("memory_enabled", 1, "true or false"),
    ],
)
def test_bad_memory_values_name_the_key_and_the_allowed_range(key, value, allowed):
    with pytest.raises(ValueError, match=f"engine.{key}: value .* is not allowed") as err:
        EngineConfig.from_mapping({key: value})
    assert allowed in str(err.value)


def test_the_memory_needs_the_predictive_belief():
    with pytest.raises(ValueError, match="memory_enabled.*belief_model"):
        EngineConfig(memory_enabled=True, belief_model="reward")
