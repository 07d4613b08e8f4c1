"""JSE against analytic values and a hand-worked case; path, lap and latency metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.metrics import (
    entropy_of_errors,
    intent_change_latency_ticks,
    jse_alpha,
    lap_time_s,
    path_rms_m,
    resample_uniform,
    steering_entropy,
    taylor_prediction_errors,
)

DT_S = 0.02


def _sine(seconds: float = 300.0, hz: float = 0.3) -> np.ndarray:
    t = np.arange(0.0, seconds, DT_S)
    return np.sin(2.0 * math.pi * hz * t)


def test_hand_worked_twelve_samples():
    # already on the 150 ms grid, so resampling is the identity
    x = np.array([0, 0, 0, 1, 1, 1, 0, 0, 0, 1, 0, 0], dtype=float)
    errors = taylor_prediction_errors(x)
    np.testing.assert_allclose(errors, [1, -1.5, 0.5, -1, 1.5, -0.5, 1, -2.5, 2])
    # alpha = 1: centre {0.5, -0.5}; (0.5, 1] {1, 1}; [-1, -0.5) {-1}; (1, 2.5] {1.5, 2};
    # [-2.5, -1) {-1.5, -2.5}: probabilities 2/9 x 4 and 1/9
    expected = -(4 * (2 / 9) * math.log(2 / 9) + (1 / 9) * math.log(1 / 9)) / math.log(9)
    assert steering_entropy(x, 0.15, alpha=1.0) == pytest.approx(expected, abs=1e-12)
    # the self-alpha is the 90th percentile of |e| (linear interpolation): 2.1
    assert jse_alpha(x, 0.15) == pytest.approx(2.1)


def test_self_alpha_sine_and_white_noise_match_their_error_distributions():
    # sine: arcsine-distributed errors -> 0.6286; Gaussian errors -> 0.5423
    assert steering_entropy(_sine(), DT_S) == pytest.approx(0.6286, abs=0.01)
    noise = np.random.default_rng(1).standard_normal(60000)
    assert steering_entropy(noise, 0.15) == pytest.approx(0.5423, abs=0.01)


def test_self_alpha_depends_on_shape_only():
    noise = np.random.default_rng(2).standard_normal(20000)
    a = steering_entropy(noise, 0.15)
    assert steering_entropy(7.5 * noise + 3.0, 0.15) == pytest.approx(a, abs=1e-12)


def test_shared_alpha_from_a_smooth_baseline():
    smooth = _sine()
    noisy = smooth + 0.05 * np.random.default_rng(3).standard_normal(smooth.size)
    alpha_smooth = jse_alpha(smooth, DT_S)
    alpha_noisy = jse_alpha(noisy, DT_S)
    assert alpha_noisy > alpha_smooth > 0.0
    # baseline = the noisy (raw) condition: the smooth one is then almost perfectly predictable
    assert steering_entropy(smooth, DT_S, alpha=alpha_noisy) < 0.02
    # baseline = the smooth signal: the noisy one scatters into the outer bins
    assert steering_entropy(noisy, DT_S, alpha=alpha_smooth) > 0.3


def test_pooled_alpha_over_trials():
    rng = np.random.default_rng(4)
    trials = [rng.standard_normal(3000) for _ in range(3)]
    pooled = jse_alpha(trials, 0.15)
    errors = np.concatenate([taylor_prediction_errors(t) for t in trials])
    assert pooled == pytest.approx(np.percentile(np.abs(errors), 90))


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=0, max_size=300),
    st.floats(0.0, 2.0, allow_nan=False),
)
def test_entropy_is_bounded(values, alpha):
    h = entropy_of_errors(np.array(values), alpha)
    assert 0.0 <= h <= 1.0 + 1e-12


def test_zero_alpha_constant_signal_is_zero_entropy():
    assert steering_entropy(np.full(500, 0.3), DT_S, alpha=0.0) == 0.0


def test_resample_uniform_is_linear_interpolation():
    x = np.arange(16, dtype=float)  # ramp at 50 Hz
    y = resample_uniform(x, DT_S, 0.15)
    np.testing.assert_allclose(y, np.arange(y.size) * 7.5)


def test_path_rms_and_lap_time():
    assert path_rms_m(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    progress = np.linspace(0.0, 6.0, 301)
    assert lap_time_s(progress, DT_S, 5.0) == pytest.approx((np.argmax(progress >= 5.0) + 1) * DT_S)
    assert lap_time_s(progress, DT_S, 7.0) == math.inf


def test_intent_change_latency_counts_ticks_to_ninety_percent():
    intended = np.r_[np.zeros(10), np.ones(30), np.zeros(30)]
    selected = np.zeros_like(intended)
    # first-order response reaching 0.9 at exactly 4 ticks after the step
    selected[10:40] = [0.5, 0.7, 0.85, 0.89, 0.95] + [1.0] * 25
    selected[40:] = [0.5, 0.2, 0.05] + [0.0] * 27
    np.testing.assert_array_equal(intent_change_latency_ticks(intended, selected), [4, 2])
    # a selection that never follows the step is censored, not counted
    assert intent_change_latency_ticks(intended, np.zeros_like(intended)).size == 1
