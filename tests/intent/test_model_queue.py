"""The batched model queue equals k independent LWPR models fed the same way."""

import json
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.lwpr import LWPR
from intent.model_queue import ModelQueue

PARAMS = dict(
    init_D=9.0, init_alpha=50.0, w_gen=0.2, init_lambda=0.95, final_lambda=0.999, tau_lambda=0.99
)


def workload(rng, ticks, S, n_in):
    """A drifting stream of S samples per tick, like the engine's hindsight samples."""
    for t in range(ticks):
        centre = 0.5 * np.sin(0.2 * t + np.arange(n_in))
        X = centre + 0.3 * rng.uniform(-1, 1, (S, n_in))
        Y = np.exp(-4.0 * np.sum((X - centre) ** 2, axis=1)) + 0.02 * rng.standard_normal(S)
        yield X, Y


def run_both(k, n_in, S, ticks, seed, params):
    rng = np.random.default_rng(seed)
    queue = ModelQueue(k, n_in, **params)
    models = deque(LWPR(n_in, **params) for _ in range(k))
    cand = rng.uniform(-1, 1, (17, n_in))
    worst = 0.0
    for X, Y in workload(rng, ticks, S, n_in):
        queue.update(X, Y)
        for m in models:
            m.update_batch(X, Y)
        pred = queue.predict_front(cand)
        mean, conf = models[0].predict_conf(cand)
        worst = max(worst, float(np.max(np.abs(pred.mean - mean))))
        np.testing.assert_allclose(pred.conf, conf, rtol=1e-9, atol=1e-9)
        assert pred.n_rfs == models[0].n_rfs == queue.front_n_rfs
        assert queue.n_rfs == [m.n_rfs for m in models]
        queue.rotate()
        models.popleft()
        models.append(LWPR(n_in, **params))
    return queue, worst


@settings(max_examples=12, deadline=None)
@given(
    k=st.integers(1, 6),
    n_in=st.integers(1, 3),
    S=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    meta=st.booleans(),
    diag_only=st.booleans(),
)
def test_queue_equals_independent_models(k, n_in, S, seed, meta, diag_only):
    params = {**PARAMS, "meta": meta, "diag_only": diag_only}
    _, worst = run_both(k, n_in, S, ticks=3 * k + 4, seed=seed, params=params)
    assert worst <= 1e-9


def test_queue_equals_independent_models_at_the_papers_size():
    _, worst = run_both(10, 3, 12, ticks=30, seed=1, params=PARAMS)
    assert worst <= 1e-9


def test_front_model_has_seen_exactly_the_last_k_ticks():
    k, S = 4, 5
    queue = ModelQueue(k, 2, **PARAMS)
    rng = np.random.default_rng(0)
    for t, (X, Y) in enumerate(workload(rng, 12, S, 2)):
        queue.update(X, Y)
        assert queue.front_model().n_data == min(t + 1, k) * S
        queue.rotate()
    assert queue.ticks == 12


def test_trusted_flags_need_a_trustworthy_rf_with_error_statistics():
    queue = ModelQueue(3, 2, **PARAMS)
    cand = np.array([[0.0, 0.0], [5.0, 5.0]])
    assert not queue.predict_front(cand).trusted.any()
    rng = np.random.default_rng(0)
    for X, Y in workload(rng, 3, 12, 2):
        queue.update(0.1 * X, Y)
    pred = queue.predict_front(cand)
    assert pred.trusted[0] and not pred.trusted[1]
    assert pred.conf[1] == 1e20 and pred.mean[1] == 0.0
    assert 0.0 < pred.trusted_fraction <= 1.0


def test_capacity_is_bounded_and_counted():
    queue = ModelQueue(2, 1, max_rfs=3, init_D=400.0)
    X = np.linspace(-1, 1, 10)[:, None]
    queue.update(X, np.zeros(10))
    assert queue.n_rfs == [3, 3]
    assert queue.capacity_hits == 2 * 7
    queue.rotate()
    assert queue.n_rfs == [3, 0] and queue.capacity_hits == 14  # counts survive rotation


def test_rejected_input_leaves_the_queue_unchanged():
    queue = ModelQueue(3, 2, **PARAMS)
    rng = np.random.default_rng(2)
    for X, Y in workload(rng, 4, 6, 2):
        queue.update(X, Y)
    before = json.dumps(queue.to_dict())
    for X, Y in [
        (np.array([[0.0, np.nan]]), [1.0]),
        (np.zeros((2, 3)), [0.0, 0.0]),
        (np.zeros((2, 2)), [0.0]),
        (np.zeros((1, 2)), [np.inf]),
    ]:
        with pytest.raises(ValueError):
            queue.update(X, Y)
    with pytest.raises(ValueError):
        queue.predict_front(np.zeros((1, 3)))
    assert json.dumps(queue.to_dict()) == before


def test_serialise_copy_and_reset():
    queue, _ = run_both(4, 2, 5, ticks=9, seed=3, params=PARAMS)
    clone = ModelQueue.from_dict(json.loads(json.dumps(queue.to_dict())))
    twin = queue.copy()
    rng = np.random.default_rng(9)
    cand = rng.uniform(-1, 1, (9, 2))
    for X, Y in workload(rng, 5, 5, 2):
        for q in (queue, clone, twin):
            q.update(X, Y)
        preds = [q.predict_front(cand) for q in (queue, clone, twin)]
        for p in preds[1:]:
            np.testing.assert_array_equal(p.mean, preds[0].mean)
            np.testing.assert_array_equal(p.conf, preds[0].conf)
        for q in (queue, clone, twin):
            q.rotate()
    assert json.dumps(clone.to_dict()) == json.dumps(queue.to_dict())
    queue.reset()
    assert queue.n_rfs == [0] * 4 and queue.capacity_hits == 0 and queue.ticks == 0
    assert twin.n_rfs == clone.n_rfs  # copies are independent of the reset original


@pytest.mark.parametrize("k", [0, -1, 2.5, True])
def test_bad_queue_length(k):
    with pytest.raises(ValueError, match="k="):
        ModelQueue(k, 2)
