"""3-D courses: the height profiles, their slopes, and the 3-D distance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.paths import PATH_NAMES, climbing_lemniscate, gate_slalom, lemniscate, make_path


def test_climbing_lemniscate_is_the_lemniscate_with_a_height_sine():
    flat, p = lemniscate(0.95), climbing_lemniscate(0.95, climb_amplitude_m=0.4, climb_waves=1)
    np.testing.assert_array_equal(p.points_m, flat.points_m)  # same horizontal course
    expected = 0.4 * np.sin(2.0 * math.pi * p.s_m / p.length_m)
    np.testing.assert_allclose(p.height_m, expected, atol=1e-12)
    # dh/ds of the sine, steepest at the crossing (s = 0 and L/2)
    assert p.max_abs_climb_slope == pytest.approx(0.4 * 2.0 * math.pi / p.length_m, rel=1e-3)
    assert p.is_3d and not flat.is_3d


def test_gate_slalom_is_level_at_gates_of_different_heights():
    p = gate_slalom(6.0, 0.4, 4, gate_height_m=0.4)
    gates = [(k + 0.5) * 6.0 / 4 for k in range(4)]
    heights = []
    for x in gates:
        s = float(p.s_m[np.argmin(np.abs(p.points_m[:, 0] - x))])
        heights.append(float(p.height_at(s)))
        assert p.climb_slope_at(s) == pytest.approx(0.0, abs=0.01)
    np.testing.assert_allclose(heights, [0.4, -0.3, 0.2, -0.1], atol=1e-3)
    assert p.height_at(0.0) == pytest.approx(0.0) and p.height_at(p.length_m) == pytest.approx(0.0)


@pytest.mark.parametrize("name", PATH_NAMES)
def test_distance_3d_is_zero_on_the_path_and_the_height_error_off_it(name):
    p = make_path(name)
    s = np.linspace(0.0, p.length_m, 23)
    on = np.column_stack([p.point_at(s), p.height_at(s)])
    np.testing.assert_allclose(p.distance_3d_to(on), 0.0, atol=1e-9)
    if not p.is_3d:  # a 2-D path keeps height 0: 3-D distance = hypot(horizontal, height)
        assert p.distance_3d_to(np.array([*p.point_at(1.0), 0.25])) == pytest.approx(0.25)


def test_3d_course_parameters_are_validated():
    with pytest.raises(ValueError, match="climb_waves"):
        make_path("climbing_lemniscate", climb_waves=0)
    with pytest.raises(ValueError, match="gate_height_m"):
        make_path("gate_slalom", gate_height_m=100.0)
