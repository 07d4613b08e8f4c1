"""The vehicle context argument of ``observe_and_prepare``: validated, picklable, and inert in
the engine that does not use it.

"The engine without context is today's engine" is held two ways:

- within one process, bit for bit: the engine with ``context=None``, the same engine handed a
  context it ignores, and a reference run of the same seed (a fresh engine, and one restored
  from a mid-run ``state_dict``) give identical selections and prepared sets. This holds on
  every machine, because it compares two runs of one machine.
- across machines, on figures that do not hang on one bit (``data/engine_figures.json``,
  written by ``python tests/intent/test_context.py --write`` from the engine as it is; rewrite
  it only for an intended change of behaviour): the prepared sets of the first ticks, before
  any resampling has had a chance to diverge, to ``rtol=1e-9``; and over 400 ticks the RMS of
  the command, its JSE on the stick's alpha and the mean width of the prepared sets, within the
  tolerances below. A float digest of 400 ticks holds on one machine only: OpenBLAS picks its
  kernel per processor, so the last bit of a product differs between CPUs, and a resampled
  belief may carry that bit into a later selection.
"""

import json
import math
import pickle
import sys
from pathlib import Path

import numpy as np
import pytest

import intent.reward as reward_module
from intent.config import EngineConfig
from intent.context import VehicleContext
from intent.engine import IntentEngine
from intent.metrics import stick_and_command_jse
from vehicle.state import VehicleState

FIXTURE = Path(__file__).parent / "data" / "engine_figures.json"
ADAPTS = ("yaw", "all")
#: the engines of the recorded figures: today's default on one and on three axes, and the
#: paper's Eq. 2 belief, the one that reads the reward bases
CASES = {
    "yaw": {"adapt": "yaw"},
    "all": {"adapt": "all"},
    "reward": {"adapt": "yaw", "belief_model": "reward"},
}
SEEDS = (7, 8, 9)
N_TICKS = 400
DT_S = 0.02
#: ticks compared value by value: the belief has not yet been resampled into a different set
EARLY_TICKS = 10
EARLY_RTOL, EARLY_ATOL = 1e-9, 1e-12
#: tolerances of the 400-tick figures. A changed resampling draw moves them by well under
#: these (a one-ulp change of one stick value moves none of them by more than 0.1 %, tested
#: below); a change of behaviour (a prior width, a basis, a centre) moves at least one by more.
FIGURE_TOLERANCES = {
    "cmd_rms": ("rel", 0.005),
    "cmd_jse_yaw": ("abs", 0.01),
    "cmd_minus_stick_mean_abs": ("rel", 0.01),
    "prepared_width_mean": ("rel", 0.005),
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


def _fly(engine, sticks, contexts=None, start=0):
    """Selections, prepared values and log beliefs of every tick from ``start`` on."""
    ticks = []
    for k in range(start, len(sticks)):
        u = sticks[k]
        s = engine.select(u)
        r = engine.observe_and_prepare(u, s, None if contexts is None else contexts[k])
        values = [v.copy() for v in r.prepared.values]
        beliefs = [b.copy() for b in r.prepared.log_belief]
        ticks.append((s.stick.copy(), values, beliefs))
    return ticks


def _run(cfg, contexts=None, seed=SEEDS[0], sticks=None):
    sticks = _sticks(N_TICKS, 2) if sticks is None else sticks
    return _fly(IntentEngine(cfg, seed=seed), sticks, contexts)


def _assert_identical(a, b, what):
    """Two runs of this process tick for tick: every array equal bit for bit."""
    assert len(a) == len(b), what
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert np.array_equal(x[0], y[0]), f"{what}: selection differs at tick {k}"
        for name, xs, ys in (("prepared values", x[1], y[1]), ("log belief", x[2], y[2])):
            assert len(xs) == len(ys), f"{what}: {name} differ at tick {k}"
            for p, q in zip(xs, ys, strict=True):
                assert p.tobytes() == q.tobytes(), f"{what}: {name} differ at tick {k}"


@pytest.mark.parametrize("adapt", ADAPTS)
def test_no_context_and_an_ignored_context_fly_the_reference_run_bit_for_bit(adapt):
    """None, an ignored context and a second engine of the same seed: one run, in one process."""
    cfg = EngineConfig(adapt=adapt)
    reference = _run(cfg)
    _assert_identical(_run(cfg), reference, "a second engine of the same seed")
    _assert_identical(_run(cfg, _contexts(N_TICKS, 3)), reference, "the engine given a context")


@pytest.mark.parametrize("adapt", ADAPTS)
def test_an_engine_restored_mid_run_continues_the_reference_run_bit_for_bit(adapt):
    cfg = EngineConfig(adapt=adapt)
    sticks = _sticks(N_TICKS, 2)
    reference = _run(cfg, sticks=sticks)
    first = IntentEngine(cfg, seed=SEEDS[0])
    _fly(first, sticks[:150])
    restored = IntentEngine(cfg, seed=SEEDS[0])
    restored.load_state_dict(pickle.loads(pickle.dumps(first.state_dict())))
    _assert_identical(_fly(restored, sticks, start=150), reference[150:], "the restored engine")


def test_the_default_engine_with_context_is_deterministic_given_the_seed():
    cfg = EngineConfig()
    ctx = _contexts(N_TICKS, 3)
    _assert_identical(_run(cfg, ctx, seed=4), _run(cfg, ctx, seed=4), "two runs of seed 4")


# --- across machines: figures that do not hang on one bit ----------------------------------


def _early(ticks):
    """The first ticks value by value, as plain lists (JSON)."""
    return [
        {
            "selection": x[0].tolist(),
            "values": [v.tolist() for v in x[1]],
            "log_belief": [b.tolist() for b in x[2]],
        }
        for x in ticks[:EARLY_TICKS]
    ]


def _figures(ticks, sticks):
    """Per-run figures that a last-bit difference cannot move by more than the tolerances."""
    command = np.array([x[0] for x in ticks])
    widths = [np.mean([np.ptp(v) for v in x[1]]) for x in ticks]
    _, cmd_jse_yaw = stick_and_command_jse(sticks[:, 1], command[:, 1], DT_S)
    return {
        "cmd_rms": np.sqrt(np.mean(command**2, axis=0)).tolist(),
        "cmd_jse_yaw": float(cmd_jse_yaw),
        "cmd_minus_stick_mean_abs": np.mean(np.abs(command - sticks), axis=0).tolist(),
        "prepared_width_mean": float(np.mean(widths)),
    }


def _compute(case, seed, cfg=None, sticks=None):
    cfg = EngineConfig(**CASES[case]) if cfg is None else cfg
    sticks = _sticks(N_TICKS, 2) if sticks is None else sticks
    ticks = _run(cfg, seed=seed, sticks=sticks)
    return {"early": _early(ticks), "figures": _figures(ticks, sticks)}


def compute_all():
    """The whole fixture, recomputed by the current engine."""
    return {f"{case}/{seed}": _compute(case, seed) for case in CASES for seed in SEEDS}


def _early_mismatches(got, want):
    out = []
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        for key in ("selection", "values", "log_belief"):
            gs, ws = g[key], w[key]
            if key != "selection":
                if [len(v) for v in gs] != [len(v) for v in ws]:
                    out.append(
                        f"tick {k} {key}: set sizes {[len(v) for v in gs]} != "
                        f"{[len(v) for v in ws]}"
                    )
                    continue
                gs, ws = np.concatenate(gs), np.concatenate(ws)
            gs, ws = np.asarray(gs, float), np.asarray(ws, float)
            if not np.allclose(gs, ws, rtol=EARLY_RTOL, atol=EARLY_ATOL):
                err = np.max(np.abs(gs - ws) / (np.abs(ws) + EARLY_ATOL))
                out.append(f"tick {k} {key}: moved by up to {err:.3g} relative (rtol {EARLY_RTOL})")
    return out


def _figure_mismatches(got, want):
    out = []
    for name, (kind, tol) in FIGURE_TOLERANCES.items():
        g, w = np.atleast_1d(got[name]), np.atleast_1d(want[name])
        err = np.abs(g - w) if kind == "abs" else np.abs(g - w) / np.maximum(np.abs(w), 1e-12)
        if np.any(err > tol):
            out.append(
                f"{name}: {np.round(g, 6).tolist()} against {np.round(w, 6).tolist()}, "
                f"moved by {np.max(err):.3g} ({kind}; tolerance {tol})"
            )
    return out


def _mismatches(got, want):
    return _early_mismatches(got["early"], want["early"]) + _figure_mismatches(
        got["figures"], want["figures"]
    )


FIGURES = json.loads(FIXTURE.read_text()) if FIXTURE.exists() else None


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("seed", SEEDS)
def test_the_engine_reproduces_its_recorded_figures_on_any_machine(case, seed):
    assert FIGURES is not None, f"missing fixture {FIXTURE}"
    moved = _mismatches(_compute(case, seed), FIGURES[f"{case}/{seed}"])
    assert not moved, f"{case} engine {CASES[case]}, seed {seed}: " + "; ".join(moved)


def test_a_one_ulp_change_of_one_stick_value_moves_no_figure_past_its_tolerance():
    """The tolerances are wide enough for a last-bit difference, wherever it enters."""
    assert FIGURES is not None
    for case, tick, axis in (("yaw", 120, 1), ("all", 200, 0), ("all", 60, 1), ("reward", 90, 1)):
        sticks = _sticks(N_TICKS, 2)
        sticks[tick, axis] = np.nextafter(sticks[tick, axis], 2.0)
        got = _compute(case, SEEDS[0], sticks=sticks)["figures"]
        moved = _figure_mismatches(got, FIGURES[f"{case}/{SEEDS[0]}"]["figures"])
        assert not moved, f"one ulp at tick {tick}, axis {axis} ({case}): " + "; ".join(moved)


@pytest.mark.parametrize(
    "change",
    [
        {"predict_std": 0.9},
        {"centre_width_scale": 0.6},
        {"predict_centre": "extrapolated"},
    ],
    ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()),
)
def test_a_change_of_behaviour_fails_the_recorded_figures(change):
    """The comparison is not blind: a different prior width or centre is caught and named."""
    assert FIGURES is not None
    moved = []
    for case in ("yaw", "all"):
        got = _compute(case, SEEDS[0], cfg=EngineConfig(**CASES[case], **change))
        moved += _mismatches(got, FIGURES[f"{case}/{SEEDS[0]}"])
    assert moved, f"{change} moved no figure past its tolerance"


@pytest.mark.parametrize("column", [0, 1], ids=["step", "offset"])
def test_a_wrong_sign_in_one_reward_basis_fails_the_recorded_figures(monkeypatch, column):
    """The Eq. 2 engine reads the bases: one basis with its sign flipped is caught."""
    assert FIGURES is not None
    evaluate = reward_module.evaluate_bases

    def flipped(*args, **kwargs):
        out = evaluate(*args, **kwargs)
        out[:, column] = -out[:, column]
        return out

    monkeypatch.setattr(reward_module, "evaluate_bases", flipped)
    moved = _mismatches(_compute("reward", SEEDS[0]), FIGURES[f"reward/{SEEDS[0]}"])
    assert moved, f"basis {column} with its sign flipped moved no figure past its tolerance"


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


if __name__ == "__main__" and "--write" in sys.argv:
    FIXTURE.write_text(json.dumps(compute_all(), separators=(",", ":")))
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")
