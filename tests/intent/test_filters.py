"""Baseline filters: analytic step responses, the 1€ reduction to an LPF, and output safety."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.filters import LowPassFilter, OneEuroFilter, Px4Shaping, make_filter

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


def test_make_filter_rejects_bad_parameters_by_name():
    with pytest.raises(ValueError, match="lpf.weight"):
        make_filter("lpf", DT_S, weight=1.0)
    with pytest.raises(ValueError, match="one_euro.speed"):
        make_filter("one_euro", DT_S, speed=1.0)
    with pytest.raises(ValueError, match="kind"):
        make_filter("kalman", DT_S)


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from(["lpf", "one_euro", "px4_shaping"]),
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
