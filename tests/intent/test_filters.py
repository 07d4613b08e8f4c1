"""Baseline filters: analytic step responses, the 1€ reduction to an LPF, and output safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.filters import AlphaBetaFilter, LowPassFilter, OneEuroFilter, Px4Shaping, make_filter

DT_S = 0.02


def test_lpf_step_response_is_geometric():
    f = LowPassFilter(DT_S, weight=0.9)
    f(np.zeros(3))
    ys = [f(np.ones(3))[1] for _ in range(20)]
    np.testing.assert_allclose(ys, 1.0 - 0.9 ** np.arange(1, 21))


def test_one_euro_with_zero_beta_is_a_fixed_low_pass():
    f = OneEuroFilter(DT_S, min_cutoff_hz=2.0, beta=0.0)
    a = 1.0 / (1.0 + 1.0 / (2.0 * math.pi * 2.0) / DT_S)
    f(np.zeros(1))
    y = [f(np.ones(1))[0] for _ in range(10)]
    np.testing.assert_allclose(y, 1.0 - (1.0 - a) ** np.arange(1, 11))


def test_one_euro_follows_fast_moves_faster_with_beta():
    slow = OneEuroFilter(DT_S, min_cutoff_hz=1.0, beta=0.0)
    fast = OneEuroFilter(DT_S, min_cutoff_hz=1.0, beta=5.0)
    for f in (slow, fast):
        f(np.zeros(1))
    y_slow = [slow(np.ones(1))[0] for _ in range(5)][-1]
    y_fast = [fast(np.ones(1))[0] for _ in range(5)][-1]
    assert y_fast > y_slow


def test_px4_shaping_settles_on_the_expo_curve():
    f = Px4Shaping(DT_S, expo=0.6, tau_s=0.08)
    f(np.zeros(3))
    x = np.array([0.5, -0.2, 1.0])
    for _ in range(200):
        y = f(x)
    np.testing.assert_allclose(y, 0.4 * x + 0.6 * x**3, atol=1e-9)


def _alpha_beta_by_hand(u: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """The issue's recurrence written out: x- = x + v dt; r = u - x-; x += a r; v += b r / dt."""
    x, v = float(u[0]), 0.0
    out = [x]
    for value in u[1:]:
        predicted = x + v * DT_S
        r = value - predicted
        x = predicted + alpha * r
        v = v + beta * r / DT_S
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize(("alpha", "beta"), [(0.2, 0.01), (0.05, 0.002), (0.5, 0.1), (1.0, 1.0)])
def test_alpha_beta_is_its_recurrence(alpha, beta):
    rng = np.random.default_rng(3)
    u = 0.4 * np.sin(np.arange(300) * 0.05) + 0.05 * rng.standard_normal(300)
    f = AlphaBetaFilter(DT_S, alpha=alpha, beta=beta)
    y = np.array([f(np.array([x]))[0] for x in u])
    np.testing.assert_allclose(y, _alpha_beta_by_hand(u, alpha, beta), rtol=0, atol=1e-12)


def test_alpha_beta_tracks_a_ramp_without_steady_state_lag():
    # a type-2 loop: the estimate of a ramp converges to the ramp itself, and v to its slope
    slope = 0.25  # stick units per second
    f = AlphaBetaFilter(DT_S, alpha=0.2, beta=0.01)
    lpf = LowPassFilter(DT_S, weight=0.9)
    t = np.arange(1500) * DT_S
    u = -0.9 + slope * t[t * slope < 1.8]
    for x in u:
        y = f(np.array([x]))[0]
        y_lpf = lpf(np.array([x]))[0]
    assert abs(y - u[-1]) < 1e-6
    assert abs(f.rate[0] - slope) < 1e-6
    # the low-pass lags a ramp by w / (1 - w) ticks of slope in steady state
    assert y_lpf == pytest.approx(u[-1] - 9 * slope * DT_S, abs=1e-6)


def test_alpha_beta_step_settles_at_the_input_with_the_stable_poles():
    alpha, beta = 0.2, 0.01
    f = AlphaBetaFilter(DT_S, alpha=alpha, beta=beta)
    f(np.zeros(1))
    # a step to 0.5: the overshoot stays inside [-1, 1], so the output is the unclipped state
    err = np.array([0.5 - f(np.full(1, 0.5))[0] for _ in range(400)])
    assert abs(err[-1]) < 1e-6 and abs(f.rate[0]) < 1e-6
    # error dynamics e_{k+1} = (2 - a - b) e_k - (1 - a) e_{k-1}: the response is that recurrence
    e_next = (2.0 - alpha - beta) * err[1:-1] - (1.0 - alpha) * err[:-2]
    np.testing.assert_allclose(err[2:], e_next, atol=1e-12)
    poles = np.roots([1.0, -(2.0 - alpha - beta), 1.0 - alpha])
    assert np.all(np.abs(poles) < 1.0)


def test_alpha_beta_prediction_extrapolates_the_rate():
    f = AlphaBetaFilter(DT_S, alpha=0.5, beta=0.2)
    assert f.predict(0.15) is None and f.rate is None
    for k in range(400):
        f(np.array([0.001 * k]))
    assert f.predict(0.15)[0] == pytest.approx(0.001 * 399 + 0.15 * 0.001 / DT_S, abs=1e-9)


def test_make_filter_rejects_bad_parameters_by_name():
    with pytest.raises(ValueError, match="lpf.weight"):
        make_filter("lpf", DT_S, weight=1.0)
    with pytest.raises(ValueError, match="one_euro.speed"):
        make_filter("one_euro", DT_S, speed=1.0)
    with pytest.raises(ValueError, match="alpha_beta.alpha"):
        make_filter("alpha_beta", DT_S, alpha=0.0)
    with pytest.raises(ValueError, match="kind"):
        make_filter("kalman", DT_S)


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from(["lpf", "one_euro", "alpha_beta", "px4_shaping"]),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=60),
)
def test_outputs_finite_and_in_range(kind, values):
    f = make_filter(kind, DT_S)
    for v in values:
        y = f(np.array([v, 0.0, -v]))
        assert np.all(np.isfinite(y)) and np.all(np.abs(y) <= 1.0)


def test_reset_makes_runs_repeatable():
    f = make_filter("one_euro", DT_S)
    u = np.sin(np.arange(100) * 0.3)
    first = [f(np.array([x]))[0] for x in u]
    f.reset()
    second = [f(np.array([x]))[0] for x in u]
    assert first == second
