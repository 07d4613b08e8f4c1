"""The compiled LWPR kernel (numba) and the numpy reference give the same models.

Tolerance: relative 1e-9 on predictions and update values (absolute 1e-10 of the outputs'
scale of 1 where they pass near zero: a fit of 5e-4 is a difference of terms of order 1), 1e-7
of each RF field's largest magnitude on that field's elements, 1e-6 on confidences, exact on RF
counts; confidences squared to 1e-6 (absolute 1e-12), as the reference-trace test compares them.
The state gets more room than the predictions because a full metric with fast
forgetting (lambda 0.9-0.95) carries the rounding differences along: measured on one such
stream (seed 6035013, 105 samples), U drifted to 1.4e-9 and mean_x to 6e-10 of their scale while
the predictions stayed within 1e-9; early fields that are differences of nearly equal terms
(SXresYres right after an RF's first sample) even show 1e-6 of their then tiny scale. An
algorithmic difference shows as 1e-3 or as a different RF count.

Neither backend uses fastmath, and the kernel sums in the reference's order (first input, RF,
direction first) and associates products as the numpy code writes them, so the two differ only
where numpy's own routines round differently (its SIMD exp, einsum and matmul orders): single
ulps, which a stream carries along (the golden fixture's 1e-10 holds for both). Confidences get
more room because a young
direction's SSs2 starts at init_S2 = 1e-10, so sigma^2 ~ s^2 / SSs2 magnifies a last-bit
difference in s (the golden test allows 1e-8 for the same reason; random streams reach younger
directions). RF counts must match exactly: a threshold decision that flipped would show.
"""

import json
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import intent
import intent.lwpr_compiled as lwpr_compiled
from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.lwpr import LWPR
from intent.model_queue import ModelQueue

# ATOL: 1e-10 of the outputs' scale (the targets are of order 1), for values that pass near zero
RTOL, ATOL = 1e-9, 1e-10
# RF fields, relative to each field's largest magnitude (see the module docstring)
STATE_RTOL = 1e-7
CONF_RTOL = 1e-6


def assert_same_conf(got: np.ndarray, want: np.ndarray) -> None:
    """Confidences compared squared, as the reference-trace test does: conf is the square root
    of a difference that can cancel to ~1e-16, whose root (1e-8) is rounding, not signal."""
    np.testing.assert_allclose(np.square(got), np.square(want), CONF_RTOL, 1e-12)


def assert_same_state(a: dict, b: dict) -> None:
    """Two LWPR/queue states: same structure, counts exact, every float field to RTOL of that
    field's largest magnitude (as the golden fixture compares field sums to their sums of
    magnitudes): an element far below its field's scale, say one entry of a full metric M, is
    a difference of products of the larger ones and keeps their absolute rounding, not its own
    relative one."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b)
        for key in a:
            assert_same_state(a[key], b[key])
    elif isinstance(a, list) and a and isinstance(a[0], dict | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_same_state(x, y)
    elif isinstance(a, int | str | bool) or a is None:
        assert a == b
    else:
        want = np.array(b, float)
        scale = float(np.max(np.abs(want), initial=0.0))
        atol = ATOL + STATE_RTOL * scale
        np.testing.assert_allclose(np.array(a, float), want, rtol=STATE_RTOL, atol=atol)


lwpr_params = st.fixed_dictionaries(
    {
        "init_D": st.sampled_from([2.0, 9.0, 25.0]),
        "init_alpha": st.sampled_from([20.0, 50.0, 250.0]),
        "w_gen": st.sampled_from([0.2, 0.4]),
        "w_prune": st.sampled_from([1.0, 0.7]),
        "diag_only": st.booleans(),
        "meta": st.booleans(),
        "kernel": st.sampled_from(["gaussian", "bisquare"]),
        "init_lambda": st.sampled_from([0.9, 0.95, 0.99]),
        "metric_start": st.sampled_from([0.1, 0.01]),
        "add_threshold": st.sampled_from([0.5, 0.95]),
        "penalty": st.sampled_from([1e-6, 1e-4]),
    }
)


@settings(max_examples=40, deadline=None)
@given(
    n_in=st.integers(1, 4),
    n_out=st.integers(1, 2),
    params=lwpr_params,
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(20, 250),
)
def test_lwpr_backends_agree_on_random_streams(n_in, n_out, params, seed, n):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n, n_in))
    Y = np.sin(3.0 * X[:, :1]) + 0.3 * X[:, -1:] * np.arange(1, n_out + 1)
    Y = Y + 0.05 * rng.standard_normal((n, n_out))
    probes = rng.uniform(-1.2, 1.2, (11, n_in))
    ref = LWPR(n_in, n_out, backend="numpy", **params)
    fast = LWPR(n_in, n_out, backend="numba", **params)
    assert (ref.backend, fast.backend) == ("numpy", "numba")
    half = n // 2
    for i in range(half):  # one sample at a time, then the rest as one batch
        np.testing.assert_allclose(fast.update(X[i], Y[i]), ref.update(X[i], Y[i]), RTOL, ATOL)
    np.testing.assert_allclose(
        fast.update_batch(X[half:], Y[half:]), ref.update_batch(X[half:], Y[half:]), RTOL, ATOL
    )
    assert fast.n_rfs_per_output == ref.n_rfs_per_output
    assert fast.capacity_hits == ref.capacity_hits
    for cutoff in (0.001, 0.2):
        mean_r, conf_r = ref.predict_conf(probes, cutoff)
        mean_f, conf_f = fast.predict_conf(probes, cutoff)
        np.testing.assert_allclose(mean_f, mean_r, RTOL, ATOL)
        assert_same_conf(conf_f, conf_r)
        np.testing.assert_allclose(fast.predict(probes, cutoff), mean_r, RTOL, ATOL)
    assert_same_state(fast.to_dict(), ref.to_dict())


@settings(max_examples=15, deadline=None)
@given(
    groups=st.integers(1, 3),
    k=st.integers(1, 6),
    n_in=st.integers(1, 4),
    S=st.integers(1, 12),
    seed=st.integers(0, 2**31 - 1),
    diag_only=st.booleans(),
    meta=st.booleans(),
    kernel=st.sampled_from(["gaussian", "bisquare"]),
)
def test_queue_backends_agree_tick_by_tick(groups, k, n_in, S, seed, diag_only, meta, kernel):
    """The compiled queue through ``tick`` (one kernel call) against the numpy queue through
    update, predict_front and rotate, including ticks with nothing to learn."""
    params = dict(
        init_D=25.0, init_lambda=0.95, final_lambda=0.999, tau_lambda=0.99, w_gen=0.2,
        diag_only=diag_only, meta=meta, kernel=kernel, max_rfs=30,
    )  # fmt: skip
    ref = ModelQueue(k, n_in, groups=groups, backend="numpy", **params)
    fast = ModelQueue(k, n_in, groups=groups, backend="numba", **params)
    rng = np.random.default_rng(seed)
    for t in range(2 * k + 4):
        centre = 0.5 * np.sin(0.2 * t + np.arange(n_in)) + 0.3 * np.arange(groups)[:, None]
        X = centre[:, None, :] + 0.4 * rng.uniform(-1, 1, (groups, S, n_in))
        Y = np.exp(-4.0 * np.sum((X - centre[:, None, :]) ** 2, axis=2))
        cand = [rng.uniform(-1, 1, (9, n_in)) for _ in range(groups)]
        learn = t % 4 != 3
        if learn:
            ref.update(X, Y)
        want = [ref.predict_front(c, group=g) for g, c in enumerate(cand)]
        ref.rotate()
        got = fast.tick(X if learn else None, Y if learn else None, cand)
        for w, g in zip(want, got, strict=True):
            assert g.n_rfs == w.n_rfs
            np.testing.assert_allclose(g.mean, w.mean, RTOL, ATOL)
            assert_same_conf(g.conf, w.conf)
            np.testing.assert_array_equal(g.trusted, w.trusted)
        assert fast.n_rfs == ref.n_rfs and fast.capacity_hits == ref.capacity_hits
        assert fast.ticks == ref.ticks
    assert_same_state(fast.to_dict(), ref.to_dict())


def test_copies_and_states_keep_the_backend():
    queue = ModelQueue(3, 2, backend="numba")
    queue.update(np.zeros((4, 2)), np.ones(4))
    again = ModelQueue.from_dict(queue.to_dict(), backend="numba")
    assert queue.copy().backend == again.backend == queue.front_model().backend == "numba"
    assert ModelQueue.from_dict(queue.to_dict(), backend="numpy").backend == "numpy"
    with pytest.raises(ValueError, match="backend='fortran' is not allowed"):
        LWPR(2, backend="fortran")


def test_engine_backend_is_a_config_key():
    fast = IntentEngine(EngineConfig(), seed=0)
    ref = IntentEngine(EngineConfig(lwpr_backend="numpy"), seed=0)
    assert fast._reward.queue.backend == "numba" and ref._reward.queue.backend == "numpy"
    with pytest.raises(ValueError, match="engine.lwpr_backend"):
        EngineConfig.from_mapping({"lwpr_backend": "cython"})


def test_missing_numba_falls_back_to_numpy_with_one_warning(monkeypatch):
    """numba absent (its import fails): every model runs on numpy, one RuntimeWarning says so."""
    monkeypatch.setattr(lwpr_compiled, "_kernel", None)
    monkeypatch.setattr(lwpr_compiled, "_status", {})
    monkeypatch.setitem(sys.modules, "numba", None)  # `import numba` raises ImportError
    monkeypatch.delitem(sys.modules, "intent.lwpr_kernel", raising=False)
    monkeypatch.delattr(intent, "lwpr_kernel", raising=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = LWPR(2)
        queue = ModelQueue(3, 2)
        engine = IntentEngine(EngineConfig(), seed=0)
    relevant = [w for w in caught if "numba LWPR kernel is unavailable" in str(w.message)]
    assert len(relevant) == 1 and relevant[0].category is RuntimeWarning
    assert "numpy backend" in str(relevant[0].message)
    assert model.backend == queue.backend == engine._reward.queue.backend == "numpy"
    status = lwpr_compiled.kernel_status()
    assert status["available"] is False and "numba" in status["error"]
    model.update(np.zeros(2), 1.0)  # and it learns
    assert model.n_rfs == 1


def test_bench_queue_runs_both_backends_alternating_on_one_stream(capsys):
    from daemon.cli import main

    args = ["bench", "queue", "--json", "--ticks", "6", "--warmup", "2", "--k", "3"]
    assert main([*args, "--backend", "both", "--groups", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    numba, numpy_ = result["backends"]["numba"], result["backends"]["numpy"]
    assert result["backend"] == "both" and set(result["speedup_cpu"]) == {"p50", "p99"}
    assert numba["front_n_rfs_mean"] == numpy_["front_n_rfs_mean"] > 0  # the same models
    for block in (numba, numpy_):
        assert 0 < block["us_per_tick"]["p50"] <= block["us_per_tick"]["p99"]
