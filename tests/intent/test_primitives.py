"""Forward-arc primitives and dense libraries: exact unicycle arcs, grids with 0 and extremes."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.config import EngineConfig
from intent.primitives import PrimitiveLibrary, arc_poses, symmetric_grid

finite = st.floats(-5.0, 5.0, allow_nan=False)


def test_zero_yaw_rate_is_an_exact_straight_line():
    poses = arc_poses(np.array([[0.8, 0.0, 0.0]]), horizon_s=1.0, n_poses=4)
    s = np.array([0.25, 0.5, 0.75, 1.0])
    np.testing.assert_array_equal(poses[0, :, 0], 0.8 * s)
    np.testing.assert_array_equal(poses[0, :, 1], np.zeros(4))
    np.testing.assert_array_equal(poses[0, :, 3], np.zeros(4))


@settings(max_examples=60, deadline=None)
@given(v=finite, w=st.floats(0.01, 5.0) | st.floats(-5.0, -0.01), c=st.floats(-1, 1))
def test_arc_matches_the_unicycle_closed_form(v, w, c):
    poses = arc_poses(np.array([[v, w, c]]), horizon_s=1.0, n_poses=10, climb_rate_max_m_s=2.0)[0]
    s = np.arange(1, 11) / 10.0
    np.testing.assert_allclose(poses[:, 0], v / w * np.sin(w * s), atol=1e-12)
    np.testing.assert_allclose(poses[:, 1], v / w * (1 - np.cos(w * s)), atol=1e-9)
    np.testing.assert_allclose(poses[:, 2], c * 2.0 * s, atol=1e-12)
    np.testing.assert_allclose(poses[:, 3], w * s, atol=1e-12)


def test_arc_is_continuous_through_zero_yaw_rate():
    near = arc_poses(np.array([[1.0, 1e-9, 0.0], [1.0, -1e-9, 0.0]]), 1.0, 5)
    straight = arc_poses(np.array([[1.0, 0.0, 0.0]]), 1.0, 5)
    np.testing.assert_allclose(near, np.repeat(straight, 2, axis=0), atol=1e-8)
    assert np.isfinite(near).all()


@pytest.mark.parametrize("n", [1, 3, 11, 101, 501])
def test_grid_is_even_symmetric_and_holds_zero_and_extremes(n):
    g = symmetric_grid(n)
    assert g.size == n
    assert g[n // 2] == 0.0
    if n > 1:
        assert g[0] == -1.0 and g[-1] == 1.0
        np.testing.assert_allclose(np.diff(g), 2.0 / (n - 1))
        np.testing.assert_array_equal(g, -g[::-1])


def test_library_dense_on_adapted_dimensions_and_levels_elsewhere():
    lib = PrimitiveLibrary.from_config(EngineConfig(speed_levels=5, climb_levels=3))
    assert [g.size for g in lib.grids] == [5, 101, 3]
    assert lib.adapted == (False, True, False)
    lib3 = PrimitiveLibrary.from_config(EngineConfig(adapt="all", n_primitives=51))
    assert [g.size for g in lib3.grids] == [51, 51, 51]
    with pytest.raises(ValueError):
        lib.grids[1][0] = 3.0  # built once, read-only


@settings(max_examples=80, deadline=None)
@given(u=st.floats(-1.5, 1.5, allow_nan=False), n=st.sampled_from([3, 11, 101]))
def test_nearest_index_is_the_nearest_grid_point(u, n):
    lib = PrimitiveLibrary.from_config(EngineConfig(n_primitives=n))
    g = lib.grids[1]
    j = lib.nearest_index(1, u)
    assert abs(g[j] - np.clip(u, -1, 1)) <= np.min(np.abs(g - np.clip(u, -1, 1))) + 1e-12


def test_physical_units_are_linear_and_symmetric():
    cfg = EngineConfig(speed_max_m_s=0.5, yaw_rate_max_rad_s=2.0)
    lib = PrimitiveLibrary.from_config(cfg)
    np.testing.assert_allclose(lib.to_physical(np.array([1.0, -1.0, 0.5])), [0.5, -2.0, 0.5])
    np.testing.assert_array_equal(lib.to_physical(np.zeros(3)), np.zeros(3))


def test_collection_sweeps_yaw_per_speed_and_climb_level():
    cfg = EngineConfig(speed_levels=3, climb_levels=3, n_primitives=11, n_poses=6)
    actions, poses = PrimitiveLibrary.from_config(cfg).collection(cfg)
    assert actions.shape == (9, 11, 3) and poses.shape == (9, 11, 6, 4)
    np.testing.assert_allclose(actions[4, :, 1], np.linspace(-2, 2, 11))
    assert np.all(actions[4, :, 0] == 0.0)  # the middle library is hover-speed
    np.testing.assert_allclose(poses[:, :, -1, 3], actions[..., 1] * cfg.horizon_s)
