"""The reward model: hindsight labels delayed by H ticks, stratified training draws, coverage."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.bases import evaluate_bases, summarize_window
from intent.config import EngineConfig
from intent.primitives import symmetric_grid
from intent.reward import RewardModel, hindsight_labels, stratified_indices


def test_labels_peak_at_the_mean_of_the_following_sticks():
    future = np.array([0.1, 0.3, 0.2])
    c = np.array([0.2, 0.25, 0.15, 0.7])
    y = hindsight_labels(c, future, sigma_u=0.05)
    assert y[0] == 1.0
    assert y[1] == pytest.approx(np.exp(-0.5)) and y[2] == pytest.approx(y[1])
    assert y[3] < 1e-20


@settings(max_examples=40, deadline=None)
@given(n_dense=st.integers(3, 1001), n_draws=st.integers(1, 40), seed=st.integers(0, 2**32 - 1))
def test_stratified_draw_takes_one_candidate_per_stratum(n_dense, n_draws, seed):
    idx = stratified_indices(np.random.default_rng(seed), n_dense, n_draws)
    assert idx.shape == (n_draws,) and (idx >= 0).all() and (idx < n_dense).all()
    i = np.arange(n_draws)
    lower = (i * n_dense) // n_draws  # stratum i is [i N / n, (i + 1) N / n)
    upper = ((i + 1) * n_dense - 1) // n_draws
    assert (lower <= idx).all() and (idx <= upper).all()


def step(model, raws, summaries, rng):
    """One tick as the engine runs it: learn and predict, then each dimension's training draw."""
    preds = model.learn_and_predict(raws, summaries)
    for g, summary in enumerate(summaries):
        model.draw_training(g, summary, rng)
    return preds


@pytest.mark.parametrize("groups", [1, 2])
def test_candidates_are_labelled_h_ticks_later_with_the_pilots_own_action(groups):
    cfg = EngineConfig(queue_length=3, train_samples=5, label_delay=4)
    dense = symmetric_grid(cfg.n_primitives)
    model = RewardModel(cfg, [dense] * groups, [False] * groups)
    seen = []
    original = model.queue.update

    def spy(X, Y):  # the real queue still learns; the spy only keeps what it was given
        seen.append((np.array(X).reshape(groups, -1, 3), np.array(Y).reshape(groups, -1)))
        original(X, Y)

    model.queue.update = spy
    rng = np.random.default_rng(0)
    # every dimension its own stick: dimension g is the first one scaled by (1 - 0.5 g)
    raws = np.linspace(-0.5, 0.5, 12)[:, None] * (1.0 - 0.5 * np.arange(groups))
    summaries = []
    for t, r in enumerate(raws):
        window = raws[max(0, t - cfg.window + 1) : t + 1]  # the flown selections = raw here
        summaries.append(
            [summarize_window(window[:, g], np.full(len(window), 0.5)) for g in range(groups)]
        )
        preds = step(model, r.tolist(), summaries[-1], rng)
        assert model.n_labelled == max(0, t + 1 - cfg.label_delay) == model.queue.ticks
        assert len(preds) == groups
        for pred in preds:
            assert pred.mean.shape == (dense.size,) and 0.0 <= pred.coverage.trusted_fraction <= 1.0
    H = cfg.label_delay
    for k, (X, Y) in enumerate(seen):
        t = k + H  # the tick at which the candidates of tick t - H got their labels
        for g in range(groups):
            future = raws[t - H + 1 : t + 1, g]
            own = raws[t - H + 1, g]
            summary = summaries[t - H][g]
            assert X[g].shape == (cfg.train_samples, 3)
            np.testing.assert_allclose(X[g, -1], evaluate_bases(summary, np.array([own]))[0])
            label = hindsight_labels(np.array([own]), future, cfg.sigma_u)[0]
            assert Y[g, -1] == pytest.approx(label)
            candidates = X[g, :, 0] + summary.last  # signed smoothness basis = c - a_t
            expected = hindsight_labels(candidates, future, cfg.sigma_u)
            np.testing.assert_allclose(Y[g], expected, atol=1e-12)


def test_state_round_trip_and_reset():
    cfg = EngineConfig(queue_length=3, train_samples=4, label_delay=2)
    dense = symmetric_grid(cfg.n_primitives)
    a = RewardModel(cfg, [dense, dense], [True, False])
    rng = np.random.default_rng(1)
    s = [summarize_window(np.array([0.1, 0.2]), np.array([0.5, 0.5]))] * 2
    for r in (0.1, 0.2, 0.3, 0.25):
        step(a, [r, -r], s, rng)
    b = RewardModel(cfg, [dense, dense], [True, False])
    b.load_state_dict(a.state_dict())
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    for _ in range(3):
        pa, pb = step(a, [0.2, 0.1], s, rng_a), step(b, [0.2, 0.1], s, rng_b)
        for x, y in zip(pa, pb, strict=True):
            np.testing.assert_array_equal(x.mean, y.mean)
            np.testing.assert_array_equal(x.conf, y.conf)
    with pytest.raises(ValueError, match="2 dimension"):
        b.load_state_dict(RewardModel(cfg, [dense], [False]).state_dict())
    a.reset()
    assert a.n_labelled == 0 and a.queue.front_n_rfs == 0
