"""Belief (Eq. 2) and available set: finite normalised weights, cold start = prior."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from intent.belief import (
    available_indices,
    belief_moments,
    log_likelihood,
    log_prior,
    normalize_log,
    systematic_counts,
)

big = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(log_w=arrays(float, st.integers(1, 300), elements=big))
def test_normalised_weights_are_finite_non_negative_and_sum_to_one(log_w):
    w, lw = normalize_log(log_w)
    assert np.isfinite(w).all() and np.isfinite(lw).all()
    assert (w >= 0).all()
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.exp(lw), w, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(
    data=arrays(float, (3, 51), elements=st.floats(allow_nan=True, allow_infinity=True)),
    trusted=arrays(bool, 51),
    beta=st.floats(0, 50),
)
def test_likelihood_is_finite_bounded_and_zero_where_untrusted(data, trusted, beta):
    ll = log_likelihood(data[0], data[1], trusted, beta, conf_cap=0.5)
    assert np.isfinite(ll).all()
    assert (ll[~trusted] == 0).all()
    assert (ll >= 0).all() and (ll <= beta + 0.5 * (0.5 * beta) ** 2 + 1e-9).all()


def test_likelihood_widens_with_confidence_and_vanishes_for_beta_zero():
    mean = np.array([0.5, 0.5])
    ll = log_likelihood(mean, np.array([0.0, 0.2]), np.array([True, True]), 8.0, 0.5)
    assert ll[0] == pytest.approx(4.0) and ll[1] == pytest.approx(4.0 + 0.5 * (1.6**2))
    assert (log_likelihood(mean, mean, np.array([True, True]), 0.0, 0.5) == 0).all()


def test_prior_is_gaussian_around_last_or_uniform():
    c = np.linspace(-1, 1, 101)
    lp = log_prior(c, 0.2, "gaussian", 0.02)
    assert np.argmax(lp) == 60 and lp[60] == pytest.approx(0.0, abs=1e-20)
    assert lp[61] == pytest.approx(-0.5)
    assert (log_prior(c, 0.2, "uniform", 0.02) == 0).all()
    assert (log_prior(c, None, "gaussian", 0.02) == 0).all()  # no history yet


def test_cold_start_belief_with_uniform_prior_is_uniform():
    c = np.linspace(-1, 1, 101)
    ll = log_likelihood(np.zeros(101), np.full(101, 1e20), np.zeros(101, bool), 8.0, 0.5)
    w, _ = normalize_log(ll + log_prior(c, 0.3, "uniform", 0.02))
    np.testing.assert_array_equal(w, np.full(101, w[0]))


@settings(max_examples=80, deadline=None)
@given(
    w=arrays(float, st.integers(2, 200), elements=st.floats(0, 1)).filter(lambda a: a.sum() > 1e-6),
    n_draws=st.integers(1, 600),
    eps=st.floats(0, 1),
    offset=st.floats(0, 1, exclude_max=True),
)
def test_systematic_counts_are_low_variance_and_total_exact(w, n_draws, eps, offset):
    w = w / w.sum()
    counts = systematic_counts(w, n_draws, eps, offset)
    assert counts.sum() == n_draws and (counts >= 0).all()
    expected = n_draws * ((1 - eps) * w + eps / w.size)
    assert np.all(np.abs(counts - expected) < 1.0 + 1e-9)  # the systematic-resampling property


@settings(max_examples=40, deadline=None)
@given(n=st.sampled_from([3, 101, 501]), offset=st.floats(0, 1, exclude_max=True))
def test_uniform_weights_draw_every_candidate_exactly_once(n, offset):
    counts = systematic_counts(np.full(n, 1.0 / n), n, 0.05, offset)
    np.testing.assert_array_equal(counts, np.ones(n, dtype=np.int64))


def test_available_set_always_holds_extremes_and_zero():
    counts = np.zeros(11, dtype=np.int64)
    counts[7] = 11
    idx = available_indices(counts, np.array([0, 5, 10]))
    np.testing.assert_array_equal(idx, [0, 5, 7, 10])


def test_belief_moments():
    m, s = belief_moments(np.array([-1.0, 0.0, 1.0]), np.array([0.25, 0.5, 0.25]))
    assert m == 0.0 and s == pytest.approx(np.sqrt(0.5))
