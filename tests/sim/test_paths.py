"""Reference paths: arc length, curvature, distance to path on hand-placed points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.paths import PATH_NAMES, circle, lemniscate, make_path, rounded_square, slalom


def test_lemniscate_matches_the_paper_geometry():
    p = lemniscate(0.95)
    # length of Bernoulli's lemniscate = 2 * lemniscate constant (2.62206) * a
    assert p.length_m == pytest.approx(2 * 2.622057554 * 0.95, rel=1e-3)
    assert p.max_abs_curvature_1_m == pytest.approx(3 / 0.95, rel=0.01)  # tips: radius a/3
    assert p.distance_to(np.zeros(2)) == pytest.approx(0.0, abs=1e-6)  # the crossing
    # the two lobes turn opposite ways: net turning over a lap is zero
    assert p.heading_rad[-1] - p.heading_rad[0] == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("name", PATH_NAMES)
def test_distance_is_zero_on_the_path(name):
    p = make_path(name)
    s = np.linspace(0.0, p.length_m, 37)
    np.testing.assert_allclose(p.distance_to(p.point_at(s)), 0.0, atol=1e-9)


def test_circle_hand_placed_points():
    p = circle(0.8)
    centre = np.array([0.0, 0.8])
    assert p.distance_to(centre) == pytest.approx(0.8, abs=1e-4)
    assert p.distance_to(centre + [1.1, 0.0]) == pytest.approx(0.3, abs=1e-4)
    assert np.allclose(p.curvature_1_m, 1 / 0.8, rtol=1e-3)  # clockwise: right turns
    assert p.heading_rad[-1] - p.heading_rad[0] == pytest.approx(2 * math.pi, abs=1e-3)


def test_rounded_square_hand_placed_points():
    p = rounded_square(1.6, 0.35)
    assert p.length_m == pytest.approx(4 * (1.6 - 0.7) + 2 * math.pi * 0.35, rel=1e-4)
    assert p.distance_to(np.array([0.45, 0.8])) == pytest.approx(0.8, abs=1e-4)  # centre
    assert p.distance_to(np.array([0.45, -0.25])) == pytest.approx(0.25, abs=1e-4)  # off a side
    assert p.max_abs_curvature_1_m == pytest.approx(1 / 0.35, rel=0.02)


def test_slalom_is_open_and_crosses_its_axis_at_the_gates():
    p = slalom(6.0, 0.4, 4)
    assert not p.closed
    for x in (0.0, 1.5, 3.0, 4.5, 6.0):
        assert p.distance_to(np.array([x, 0.0])) == pytest.approx(0.0, abs=1e-6)
    assert p.distance_to(np.array([3.0, 2.0])) > 1.5


def test_project_stays_on_its_branch_at_the_crossing():
    p = lemniscate(0.95)
    # just after the start and just before the end both sit at the crossing
    s = p.project(p.point_at(0.05), s_hint_m=0.0)
    assert s == pytest.approx(0.05, abs=0.01)
    s_end = p.project(p.point_at(p.length_m - 0.05), s_hint_m=p.length_m - 0.1)
    assert s_end == pytest.approx(p.length_m - 0.05, abs=0.01)
    s_wrapped = p.project(p.point_at(0.05), s_hint_m=p.length_m - 0.02)
    assert s_wrapped == pytest.approx(p.length_m + 0.05, abs=0.01)  # progress keeps counting


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(-0.2, 0.2))
def test_offset_along_the_normal_is_the_distance(fraction, offset_m):
    p = circle(1.0)
    s = fraction * p.length_m
    h = float(p.heading_at(s))
    normal = np.array([-math.sin(h), math.cos(h)])
    q = p.point_at(s) + offset_m * normal
    assert p.distance_to(q) == pytest.approx(abs(offset_m), abs=2e-4)


def test_bad_path_parameters_are_named():
    with pytest.raises(ValueError, match="path.circle.radius_m"):
        make_path("circle", radius_m=-1.0)
    with pytest.raises(
        ValueError, match="path: value 'spiral' is not allowed; expected one of 'lemniscate'"
    ):
        make_path("spiral")


def test_random_course_is_seeded_smooth_open_and_of_the_set_curvature():
    a = make_path("random_course", seed=7, length_m=8.0, curvature_1_m=2.5)
    b = make_path("random_course", seed=7, length_m=8.0, curvature_1_m=2.5)
    c = make_path("random_course", seed=8, length_m=8.0, curvature_1_m=2.5)
    np.testing.assert_array_equal(a.points_m, b.points_m)  # the seed is the course
    assert not np.allclose(a.points_m[-1], c.points_m[-1], atol=0.1)
    assert not a.closed and a.length_m == pytest.approx(8.0, rel=1e-3)
    assert a.max_abs_curvature_1_m == pytest.approx(2.5, rel=0.02)  # the set curvature
    assert a.start_pose()[1] == pytest.approx(0.0, abs=1e-3)  # starts heading north
    assert abs(float(a.curvature_at(0.05))) < 0.05  # eased in from straight
    # smooth: the curvature changes by no more than its peak over a turn length (0.6 m)
    ds = float(a.s_m[1])
    assert np.max(np.abs(np.diff(a.curvature_1_m))) / ds < 2.5 / 0.6 * 2.0
    # never repeating: no lag of the curvature signal beyond two turn lengths matches it
    k = a.curvature_1_m - a.curvature_1_m.mean()
    for lag_m in (1.2, 2.0, 3.0, 4.0):
        lag = int(round(lag_m / ds))
        r = np.corrcoef(k[:-lag], k[lag:])[0, 1]
        assert r < 0.8, (lag_m, r)
    # turns both ways
    assert a.curvature_1_m.max() > 0.3 and a.curvature_1_m.min() < -0.3


def test_random_course_rejects_bad_parameters_by_name():
    with pytest.raises(ValueError, match="curvature_1_m"):
        make_path("random_course", curvature_1_m=0.0)
    with pytest.raises(ValueError, match="turn_length_m"):
        make_path("random_course", turn_length_m=50.0)
