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


def grouped_workload(rng, groups, ticks, S, n_in):
    """One drifting stream per group (each its own phase), as (G, S, n_in) and (G, S) per tick."""
    streams = [
        workload(np.random.default_rng(rng.integers(2**32)), ticks, S, n_in) for _ in range(groups)
    ]
    for parts in zip(*streams, strict=True):
        X = np.stack([X for X, _ in parts]) + 0.3 * np.arange(groups)[:, None, None]
        yield X, np.stack([Y for _, Y in parts]) * (1.0 + 0.5 * np.arange(groups))[:, None]


def run_grouped(groups, k, n_in, S, ticks, seed, params):
    """A queue of ``groups`` groups beside groups x k independent LWPR models fed the same
    samples; asserts counts and confidences on the way and returns the worst mean difference."""
    rng = np.random.default_rng(seed)
    queue = ModelQueue(k, n_in, groups=groups, **params)
    models = [deque(LWPR(n_in, **params) for _ in range(k)) for _ in range(groups)]
    cand = rng.uniform(-1, 1, (13, n_in))
    worst = 0.0
    for X, Y in grouped_workload(rng, groups, ticks, S, n_in):
        if groups == 1:  # the plain queue's API: (S, n_in), (S,)
            queue.update(X[0], Y[0])
        else:
            queue.update(X, Y)
        for g, group in enumerate(models):
            for m in group:
                m.update_batch(X[g], Y[g])
            pred = queue.predict_front(cand, group=g) if groups > 1 else queue.predict_front(cand)
            mean, conf = group[0].predict_conf(cand)
            worst = max(worst, float(np.max(np.abs(pred.mean - mean))))
            np.testing.assert_allclose(pred.conf, conf, rtol=1e-9, atol=1e-9)
            assert pred.n_rfs == group[0].n_rfs == queue.front_n_rfs_of(g)
            assert queue.n_rfs_of(g) == [m.n_rfs for m in group]
            assert queue.capacity_hits_of(g) >= sum(m.capacity_hits for m in group)
        queue.rotate()
        for group in models:
            group.popleft()
            group.append(LWPR(n_in, **params))
    assert queue.n_rfs == [n for g in range(groups) for n in queue.n_rfs_of(g)]
    if groups == 1:
        assert queue.front_n_rfs == models[0][0].n_rfs
    return queue, worst


def test_queue_equals_independent_models_at_the_papers_size():
    _, worst = run_grouped(1, 10, 3, 12, ticks=30, seed=1, params=PARAMS)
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


@pytest.mark.parametrize("k", [0, -1, 2.5, True])
def test_bad_queue_length(k):
    with pytest.raises(ValueError, match="k="):
        ModelQueue(k, 2)


@settings(max_examples=18, deadline=None)
@given(
    groups=st.integers(1, 3),
    k=st.integers(1, 5),
    n_in=st.integers(1, 3),
    S=st.integers(1, 6),
    seed=st.integers(0, 10_000),
    meta=st.booleans(),
    diag_only=st.booleans(),
)
def test_queue_equals_independent_models(groups, k, n_in, S, seed, meta, diag_only):
    """groups = 1 is the plain queue (one shared input per sample); more groups, one bank."""
    params = {**PARAMS, "meta": meta, "diag_only": diag_only}
    _, worst = run_grouped(groups, k, n_in, S, ticks=3 * k + 3, seed=seed, params=params)
    assert worst <= 1e-9


def test_grouped_queue_equals_independent_models_at_the_engines_size():
    """The engine's --dims 3 queue (3 groups, k = 10, 12 samples), with pruning (w_prune 0.5)."""
    queue, worst = run_grouped(3, 10, 3, 12, ticks=24, seed=2, params={**PARAMS, "w_prune": 0.5})
    assert queue._bank.n_pruned.sum() > 0  # the pruning branch ran
    assert worst <= 1e-9


def test_grouped_capacity_is_counted_per_group():
    queue = ModelQueue(2, 1, groups=2, max_rfs=3, init_D=400.0)
    X = np.stack([np.linspace(-1, 1, 10), np.zeros(10)])[:, :, None]  # group 1: one point
    queue.update(X, np.zeros((2, 10)))
    assert queue.n_rfs_of(0) == [3, 3] and queue.n_rfs_of(1) == [1, 1]
    assert queue.capacity_hits_of(0) == 14 and queue.capacity_hits_of(1) == 0
    queue.rotate()
    assert queue.n_rfs == [3, 0, 1, 0] and queue.capacity_hits == 14  # counts survive rotation
    for bad in (2, -1, 1.0, True):
        with pytest.raises(ValueError, match="group="):
            queue.front_n_rfs_of(bad)


def test_grouped_rejected_input_leaves_the_queue_unchanged():
    queue, _ = run_grouped(2, 3, 2, 4, ticks=4, seed=5, params=PARAMS)
    before = json.dumps(queue.to_dict())
    for X, Y in [
        (np.zeros((2, 3, 2)), np.array([[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]])),
        (np.full((2, 1, 2), np.inf), np.zeros((2, 1))),
        (np.zeros((3, 1, 2)), np.zeros((3, 1))),  # three groups
        (np.zeros((2, 2, 3)), np.zeros((2, 2))),  # three inputs
        (np.zeros((2, 2, 2)), np.zeros((2, 3))),  # S differs
        (np.zeros((2, 2)), np.zeros(2)),  # the one-group shape
    ]:
        with pytest.raises(ValueError):
            queue.update(X, Y)
    with pytest.raises(ValueError, match="group="):
        queue.predict_front(np.zeros((1, 2)), group=2)
    assert json.dumps(queue.to_dict()) == before


@pytest.mark.parametrize("groups", [1, 3])
def test_serialise_copy_and_reset(groups):
    queue, _ = run_grouped(groups, 3, 2, 4, ticks=7, seed=3, params=PARAMS)
    state = json.loads(json.dumps(queue.to_dict()))
    if groups > 1:
        assert state["groups"] == 3 and [len(g) for g in state["models"]] == [3, 3, 3]
    clone = ModelQueue.from_dict(state)
    twin = queue.copy()
    rng = np.random.default_rng(9)
    cand = rng.uniform(-1, 1, (9, 2))
    for X, Y in grouped_workload(rng, groups, 4, 4, 2):
        for q in (queue, clone, twin):
            q.update(X, Y)
        for g in range(groups):
            preds = [q.predict_front(cand, group=g) for q in (queue, clone, twin)]
            for p in preds[1:]:
                np.testing.assert_array_equal(p.mean, preds[0].mean)
                np.testing.assert_array_equal(p.conf, preds[0].conf)
        for q in (queue, clone, twin):
            q.rotate()
    assert json.dumps(clone.to_dict()) == json.dumps(queue.to_dict())
    front = queue.front_model(group=groups - 1)
    last = queue.predict_front(cand, group=groups - 1).mean
    np.testing.assert_array_equal(front.predict(cand), last)
    queue.reset()
    assert queue.n_rfs == [0] * (3 * groups) and queue.capacity_hits == 0 and queue.ticks == 0
    assert twin.n_rfs == clone.n_rfs  # copies are independent of the reset original


def test_one_group_keeps_the_plain_queue_layout():
    queue, _ = run_grouped(1, 3, 2, 4, ticks=5, seed=4, params=PARAMS)
    state = queue.to_dict()
    assert "groups" not in state and isinstance(state["retired_capacity_hits"], int)
    assert [len(m["rfs"]["c"]) for m in state["models"]] == queue.n_rfs
    X, Y = next(workload(np.random.default_rng(1), 1, 4, 2))
    twin = queue.copy()
    queue.update(X, Y)
    twin.update(X[None], Y[None])  # the (1, S, n_in) form learns the same
    assert json.dumps(twin.to_dict()) == json.dumps(queue.to_dict())


@pytest.mark.parametrize("groups", [1, 3])
def test_bench_queue_prints_one_json_object_per_workload(groups, capsys):
    from daemon.cli import main

    args = ["bench", "queue", "--json", "--ticks", "6", "--warmup", "2", "--k", "3"]
    assert main([*args, "--groups", str(groups)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["groups"] == groups and result["k"] == 3 and result["ticks"] == 6
    stats = result["us_per_tick"]
    assert 0 < stats["p50"] <= stats["p99"] <= stats["max"]
    assert result["front_n_rfs_mean"] > 0 and 0.0 <= result["trusted_fraction_mean"] <= 1.0
    assert main([*args, "--groups", "0"]) == 2
