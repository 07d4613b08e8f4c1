"""Golden regression: LWPR and the model queue reproduce their frozen behaviour to 1e-10.

The reference-trace test covers two configurations; this one pins a spread of them (diagonal and
full metric, meta on/off, both kernels, pruning, n_in 1..4, projections added, capacity hits,
normalisation, the engine's parameters) so that speed work on ``intent/lwpr.py`` cannot change
results unnoticed. The fixture ``data/lwpr_golden.json`` holds, at checkpoints of a seeded stream,
probe predictions and confidences, RF counts and per-field sums of the RF state. It was written
by this module (``python tests/intent/test_lwpr_golden.py --write``) from the code as it was
before the speed work (intent/lwpr.py of commit a8032ef); rewrite it only for an intended change
of behaviour. Every case runs on both backends (the numpy reference and the compiled kernel).
"""

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from intent.lwpr import LWPR
from intent.model_queue import ModelQueue

FIXTURE = Path(__file__).parent / "data" / "lwpr_golden.json"
RTOL, ATOL = 1e-10, 1e-12
# The confidence of a young RF is ill-conditioned: sigma^2 has s^2 / SSs2 with SSs2 starting at
# init_S2 = 1e-10, so a last-bit difference in s (a different but equally exact summation order)
# moves it by ~1e-9 relative. Predictions, counts and state keep the 1e-10 bound.
CONF_RTOL = 1e-8

ENGINE = dict(
    init_D=25.0,
    init_alpha=50.0,
    init_lambda=0.95,
    final_lambda=0.999,
    tau_lambda=0.99,
    w_gen=0.2,
    w_prune=1.0,
)

#: name -> (n_in, n_out, LWPR parameters); streams of 300 samples
LWPR_CASES: dict[str, tuple[int, int, dict[str, Any]]] = {
    "engine_3d": (3, 1, ENGINE),
    "diag_1d": (1, 1, dict(init_D=20.0, init_alpha=40.0, penalty=1e-4)),
    "diag_2d_cross": (2, 1, dict(init_D=50.0, init_alpha=250.0, w_gen=0.2, init_lambda=0.99)),
    "full_meta_2d": (
        2,
        1,
        dict(
            init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True, init_lambda=0.99
        ),
    ),
    "full_nometa_3d": (
        3,
        1,
        dict(init_D=9.0, init_alpha=100.0, w_gen=0.2, diag_only=False, init_lambda=0.98),
    ),
    "diag_meta_3d": (
        3,
        1,
        dict(init_D=9.0, init_alpha=100.0, w_gen=0.2, meta=True, init_lambda=0.98),
    ),
    "bisquare_diag_2d": (
        2,
        1,
        dict(init_D=4.0, init_alpha=50.0, w_gen=0.3, kernel="bisquare", init_lambda=0.99),
    ),
    "bisquare_full_meta_3d": (
        3,
        1,
        dict(
            init_D=4.0,
            w_gen=0.3,
            kernel="bisquare",
            diag_only=False,
            meta=True,
            penalty=1e-4,
            init_lambda=0.98,
        ),
    ),
    "prune_2d": (2, 1, dict(init_D=4.0, init_alpha=50.0, w_gen=0.4, w_prune=0.6)),
    "prune_full_3d": (
        3,
        1,
        dict(init_D=4.0, w_gen=0.4, w_prune=0.7, diag_only=False, init_lambda=0.95),
    ),
    "projections_4d": (
        4,
        1,
        dict(
            init_D=2.0,
            init_alpha=20.0,
            w_gen=0.2,
            add_threshold=0.95,
            init_lambda=0.9,
            final_lambda=0.99,
            tau_lambda=0.99,
        ),
    ),
    "capacity_2d": (2, 1, dict(init_D=100.0, w_gen=0.2, max_rfs=12, init_lambda=0.95)),
    "two_outputs_norm_2d": (
        2,
        2,
        dict(
            init_D=[[16.0, 2.0], [2.0, 9.0]],
            norm_in=[2.0, 0.5],
            norm_out=3.0,
            diag_only=False,
            meta=True,
            init_lambda=0.98,
        ),
    ),
    "fixed_metric_3d": (3, 1, dict(init_D=9.0, update_D=False, w_gen=0.2, init_lambda=0.98)),
    "metric_start_3d": (3, 1, {**ENGINE, "metric_start": 0.01, "init_D": 9.0}),
}

#: name -> (k, n_in, samples per tick, ticks, queue parameters)
QUEUE_CASES: dict[str, tuple[int, int, int, int, dict[str, Any]]] = {
    "engine_queue": (10, 3, 12, 60, ENGINE),
    "meta_full_queue": (4, 2, 6, 30, {**ENGINE, "diag_only": False, "meta": True}),
    "bisquare_capacity_queue": (
        3,
        2,
        8,
        25,
        {**ENGINE, "kernel": "bisquare", "init_D": 100.0, "max_rfs": 6},
    ),
}


def target(X: np.ndarray, n_out: int, rng: np.random.Generator) -> np.ndarray:
    """A smooth function of all inputs plus noise, one column per output."""
    base = np.sin(2.0 * X[:, 0]) + np.exp(-4.0 * np.sum(X**2, axis=1))
    cols = [
        base + 0.3 * X[:, -1] * (j + 1) + 0.05 * rng.standard_normal(len(X)) for j in range(n_out)
    ]
    return np.column_stack(cols)


def fingerprint(state: dict[str, Any]) -> dict[str, Any]:
    """RF count and, per RF field, the plain and the index-weighted sum over the RFs, each with
    the same sum of magnitudes (the scale a sum that cancels is compared on)."""
    rfs = state["rfs"]
    n = len(rfs["c"])
    idx = np.arange(1, n + 1, dtype=float)
    sums = {}
    for name, values in rfs.items():
        arr = np.array(values, dtype=float).reshape(n, -1)
        mag = np.abs(arr)
        sums[name] = [
            float(arr.sum()),
            float(idx @ arr.sum(axis=1)),
            float(mag.sum()),
            float(idx @ mag.sum(axis=1)),
        ]
    return {
        "n_rfs": n,
        "capacity_hits": state["capacity_hits"],
        "n_pruned": state["n_pruned"],
        "sums": sums,
    }


BACKENDS = ("numpy", "numba")


def run_lwpr_case(name: str, backend: str = "numpy") -> dict[str, Any]:
    """Checkpoints of one LWPR case: probe predictions/confidences and state fingerprints."""
    n_in, n_out, params = LWPR_CASES[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    X = rng.uniform(-1.0, 1.0, (300, n_in))
    Y = target(X, n_out, rng)
    probes = rng.uniform(-1.2, 1.2, (9, n_in))
    model = LWPR(n_in, n_out, backend=backend, **params)
    assert model.backend == backend
    checkpoints = []
    values = []
    for i in range(len(X)):
        values.append(model.update(X[i], Y[i]).tolist())
        if (i + 1) % 50 == 0:
            mean, conf = model.predict_conf(probes)
            checkpoints.append(
                {
                    "step": i + 1,
                    "mean": np.asarray(mean).tolist(),
                    "conf": np.asarray(conf).tolist(),
                    "predict": np.asarray(model.predict(probes, cutoff=0.2)).tolist(),
                    "models": [fingerprint(s) for s in model.to_dict()["sub_models"]],
                }
            )
    return {"checkpoints": checkpoints, "update_values": values}


def run_queue_case(name: str, backend: str = "numpy") -> dict[str, Any]:
    """Per tick: the front model's predictions, confidences, trusted flags and RF counts."""
    k, n_in, S, ticks, params = QUEUE_CASES[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    params = dict(params)
    queue = ModelQueue(k, n_in, max_rfs=params.pop("max_rfs", 200), backend=backend, **params)
    assert queue.backend == backend
    cand = rng.uniform(-1.0, 1.0, (15, n_in))
    out = []
    for t in range(ticks):
        centre = 0.5 * np.sin(0.2 * t + np.arange(n_in))
        X = centre + 0.4 * rng.uniform(-1, 1, (S, n_in))
        Y = target(X - centre, 1, rng)[:, 0]
        queue.update(X, Y)
        pred = queue.predict_front(cand)
        out.append(
            {
                "mean": pred.mean.tolist(),
                "conf": pred.conf.tolist(),
                "trusted": pred.trusted.astype(int).tolist(),
                "n_rfs": queue.n_rfs,
                "capacity_hits": queue.capacity_hits,
            }
        )
        if t % 10 == 9:
            out[-1]["models"] = [fingerprint(s) for s in queue.to_dict()["models"]]
        queue.rotate()
    return {"ticks": out}


def compute_all() -> dict[str, Any]:
    """The whole fixture, recomputed by the current code."""
    return {
        "lwpr": {name: run_lwpr_case(name) for name in LWPR_CASES},
        "queue": {name: run_queue_case(name) for name in QUEUE_CASES},
    }


GOLDEN = json.loads(FIXTURE.read_text()) if FIXTURE.exists() else None


def assert_same(got: Any, want: Any, where: str) -> None:
    """Equal structure; counts exactly, floats to RTOL relative (ATOL near zero), field sums
    relative to their sums of magnitudes, confidences to CONF_RTOL."""
    if ".sums." in where:
        value, weighted, mag, mag_weighted = want
        bound = RTOL * np.array([mag, mag_weighted]) + ATOL
        err = np.abs(np.array(got[:2]) - np.array([value, weighted]))
        assert np.all(err <= bound), f"{where}: {got[:2]} != {want[:2]} (bound {bound})"
        np.testing.assert_allclose(got[2:], want[2:], rtol=RTOL, atol=ATOL, err_msg=where)
    elif isinstance(want, dict):
        assert sorted(got) == sorted(want), where
        for key in want:
            assert_same(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list) and want and isinstance(want[0], dict | list):
        assert len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            assert_same(g, w, f"{where}[{i}]")
    elif isinstance(want, int) or (isinstance(want, list) and all(type(v) is int for v in want)):
        assert got == want, where
    else:
        rtol = CONF_RTOL if where.endswith(".conf") else RTOL
        np.testing.assert_allclose(
            np.array(got), np.array(want), rtol=rtol, atol=ATOL, err_msg=where
        )


RUNNERS = {"lwpr": run_lwpr_case, "queue": run_queue_case}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    "kind, name", [("lwpr", n) for n in sorted(LWPR_CASES)] + [("queue", n) for n in QUEUE_CASES]
)
def test_reproduces_golden(kind, name, backend):
    assert GOLDEN is not None, f"missing fixture {FIXTURE}"
    got = json.loads(json.dumps(RUNNERS[kind](name, backend)))
    assert_same(got, GOLDEN[kind][name], name)


def test_golden_covers_the_rare_branches():
    """The fixture exercises what it claims: pruning, capacity hits, projections added."""
    assert GOLDEN is not None
    last = lambda name: GOLDEN["lwpr"][name]["checkpoints"][-1]["models"][0]  # noqa: E731
    for name in LWPR_CASES:  # metric learning and error statistics ran in every case
        assert last(name)["sums"]["err_ready"][0] > 0, name
    assert last("prune_2d")["n_pruned"] > 0 and last("prune_full_3d")["n_pruned"] > 0
    assert last("capacity_2d")["capacity_hits"] > 0
    assert GOLDEN["queue"]["bisquare_capacity_queue"]["ticks"][-1]["capacity_hits"] > 0
    n_reg = last("projections_4d")["sums"]["n_reg"][0]
    assert n_reg > 2 * last("projections_4d")["n_rfs"]  # some RFs grew past the initial 2


if __name__ == "__main__" and "--write" in sys.argv:
    FIXTURE.write_text(json.dumps(compute_all(), separators=(",", ":")))
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes)")
