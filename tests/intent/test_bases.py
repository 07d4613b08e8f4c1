"""Hindsight bases: exact quadratic extrapolation; squared forms are functions of signed ones."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.bases import evaluate_bases, extrapolation_weights, summarize_window

window = st.lists(st.floats(-1, 1, allow_nan=False), min_size=0, max_size=12).map(np.array)


@settings(max_examples=40, deadline=None)
@given(coef=st.tuples(*[st.floats(-1, 1)] * 3), n=st.integers(3, 20))
def test_extrapolation_is_exact_for_a_quadratic_in_time(coef, n):
    t = np.arange(n + 1, dtype=float)
    series = coef[0] + coef[1] * t / n + coef[2] * (t / n) ** 2
    assert extrapolation_weights(n) @ series[:n] == pytest.approx(series[n], abs=1e-9)


@pytest.mark.parametrize("n", [1, 2])
def test_short_windows_extrapolate_the_last_value(n):
    vals = np.array([0.3, -0.2])[:n]
    assert summarize_window(vals, np.zeros(n)).extrapolated == vals[-1]


@settings(max_examples=60, deadline=None)
@given(hist=window)
def test_squared_bases_are_the_papers_statement_of_the_signed_ones(hist):
    cands = np.linspace(-1, 1, 21)
    s = summarize_window(hist, np.full(hist.size, 0.5))
    signed = evaluate_bases(s, cands, form="signed")
    squared = evaluate_bases(s, cands, form="squared")
    last = hist[-1] if hist.size else 0.0
    np.testing.assert_allclose(signed[:, 0], cands - last)
    np.testing.assert_allclose(squared[:, 1], signed[:, 1] ** 2)
    for j, c in enumerate(cands):
        extended = np.append(hist if hist.size else [0.0], c)
        assert squared[j, 0] == pytest.approx(np.mean(np.diff(extended) ** 2), abs=1e-12)
    np.testing.assert_array_equal(signed[:, 2], squared[:, 2])
    assert np.isfinite(signed).all() and np.isfinite(squared).all()


def test_time_basis_is_inverse_mean_speed_floored_into_unit_interval():
    cands = np.linspace(-1, 1, 5)
    fast = evaluate_bases(summarize_window(np.zeros(4), np.full(4, 0.5)), cands, speed_floor=0.05)
    np.testing.assert_allclose(fast[:, 2], 0.05 / 0.5)  # constant over yaw candidates
    still = evaluate_bases(summarize_window(np.zeros(4), np.zeros(4)), cands, speed_floor=0.05)
    np.testing.assert_array_equal(still[:, 2], 1.0)
    as_speed = evaluate_bases(
        summarize_window(np.full(4, 0.5), np.full(4, 0.5)), cands, is_speed=True, speed_floor=0.05
    )
    mean = (2.0 + np.abs(cands)) / 5
    np.testing.assert_allclose(as_speed[:, 2], 0.05 / mean)
    assert np.all((as_speed[:, 2] > 0) & (as_speed[:, 2] <= 1))


def test_candidate_input_appends_the_candidate_and_bad_form_is_rejected():
    s = summarize_window(np.array([0.1, 0.2, 0.3]), np.ones(3))
    x = evaluate_bases(s, np.array([0.5, -0.5]), candidate_input=True)
    assert x.shape == (2, 4)
    np.testing.assert_array_equal(x[:, 3], [0.5, -0.5])
    assert x[0, 1] == pytest.approx(0.5 - 0.4)  # the line through the window extrapolates to 0.4
    with pytest.raises(ValueError, match="form"):
        evaluate_bases(s, np.zeros(2), form="cubed")
