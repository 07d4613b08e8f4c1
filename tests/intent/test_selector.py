"""Selector: full authority for any belief, uniform belief = raw, posterior and nearest."""

import bisect
import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from intent.config import EngineConfig
from intent.primitives import symmetric_grid
from intent.selector import PreparedSet, Selector, decision_table

CFG = EngineConfig()
DENSE = symmetric_grid(101)
stick = st.floats(-1.2, 1.2, allow_nan=False)


def full_set(cfg=CFG):
    n = cfg.n_primitives
    g = symmetric_grid(n)
    return PreparedSet(
        1,
        cfg.adapted_dims,
        (g,) * len(cfg.adapted_dims),
        (np.full(n, -np.log(n)),) * len(cfg.adapted_dims),
    )


@st.composite
def prepared_sets(draw):
    """Any available subset of the dense set (always with extremes and zero) and any log-belief."""
    mask = draw(arrays(bool, 101))
    mask[[0, 50, 100]] = True
    values = DENSE[mask]
    logb = draw(arrays(float, values.size, elements=st.floats(-1e4, 0)))
    return PreparedSet(draw(st.integers(0, 10**6)), (1,), (values,), (logb,))


@settings(max_examples=100, deadline=None)
@given(
    p=prepared_sets(),
    side=st.sampled_from([-1.0, 1.0]),
    depth=st.floats(0.0, 0.0099),
    selector=st.sampled_from(["posterior", "nearest"]),
)
def test_full_deflection_selects_the_extreme_for_any_belief(p, side, depth, selector):
    sel = Selector(dataclasses.replace(CFG, selector=selector))
    for u in (side * (1.0 - depth), side * 1.7):
        s = sel.select(p, np.array([0.0, u, 0.0]))
        assert s.stick[1] == side and s.action[1] == side * CFG.yaw_rate_max_rad_s
        assert s.authority and s.assisted


@settings(max_examples=100, deadline=None)
@given(
    p=prepared_sets(),
    u=st.floats(-0.0099, 0.0099),
    selector=st.sampled_from(["posterior", "nearest"]),
)
def test_centred_stick_selects_zero_for_any_belief(p, u, selector):
    s = Selector(dataclasses.replace(CFG, selector=selector)).select(p, np.array([0.3, u, -0.2]))
    assert s.stick[1] == 0.0 and s.authority


def test_centre_band_widens_the_zero_rule():
    cfg = dataclasses.replace(CFG, centre_band=0.1)
    p = PreparedSet(
        1, (1,), (np.array([-1.0, 0.0, 0.08, 1.0]),), (np.array([-9.0, -9.0, 0.0, -9.0]),)
    )
    assert Selector(cfg).select(p, np.array([0, 0.08, 0])).stick[1] == 0.0
    assert Selector(CFG).select(p, np.array([0, 0.08, 0])).stick[1] == 0.08


@settings(max_examples=100, deadline=None)
@given(
    u=st.tuples(stick, stick, stick).map(np.array),
    selector=st.sampled_from(["posterior", "nearest"]),
)
def test_uniform_belief_over_the_dense_set_reproduces_raw_input(u, selector):
    sel = Selector(dataclasses.replace(CFG, selector=selector))
    s = sel.select(full_set(), u)
    r = sel.raw(u)
    dist = np.abs(DENSE - np.clip(u[1], -1, 1))
    assert abs(s.stick[1] - np.clip(u[1], -1, 1)) <= dist.min() + 1e-12  # a nearest dense primitive
    if (
        np.sort(dist)[1] - dist.min() > 1e-9
    ):  # unique nearest (not a tie): exactly the raw primitive
        np.testing.assert_array_equal(s.stick, r.stick)
    np.testing.assert_array_equal(s.stick[[0, 2]], r.stick[[0, 2]])
    assert r.assisted is False and s.assisted is True


def test_posterior_trades_belief_against_stick_distance_nearest_ignores_belief():
    values = np.array([-1.0, 0.0, 0.2, 0.3, 1.0])
    logb = np.log(np.array([0.01, 0.01, 0.9, 0.07, 0.01]))
    p = PreparedSet(3, (1,), (values,), (logb,))
    u = np.array([0.0, 0.27, 0.0])
    assert Selector(CFG).select(p, u).stick[1] == 0.2  # belief pulls towards 0.2
    assert Selector(dataclasses.replace(CFG, selector="nearest")).select(p, u).stick[1] == 0.3
    wide = dataclasses.replace(CFG, sigma_sel=0.001)  # a precise stick overrides the belief
    assert Selector(wide).select(p, u).stick[1] == 0.3


def test_non_adapted_dimensions_pick_the_nearest_level():
    s = Selector(CFG).select(full_set(), np.array([0.27, 0.5, -0.96]))
    assert s.stick[0] == pytest.approx(0.2) and s.stick[2] == pytest.approx(-1.0)
    assert s.action[0] == pytest.approx(0.2 * CFG.speed_max_m_s)


def test_all_three_dimensions_adapted_select_over_their_own_sets():
    cfg = EngineConfig(adapt="all", n_primitives=21)
    g = np.linspace(-1, 1, 21)
    p = PreparedSet(
        1, (0, 1, 2), (g, g[[0, 10, 14, 20]], g), tuple(np.zeros(n) for n in (21, 4, 21))
    )
    s = Selector(cfg).select(p, np.array([0.33, 0.33, -0.33]))
    np.testing.assert_allclose(s.stick, [0.3, 0.4, -0.3])


@pytest.mark.parametrize("bad", [[math.nan, 0, 0], [0, math.inf, 0], [0, 0, -math.inf]])
def test_non_finite_raw_actions_are_rejected(bad):
    sel = Selector(CFG)
    with pytest.raises(ValueError, match="raw_action"):
        sel.select(full_set(), np.array(bad))
    with pytest.raises(ValueError, match="raw_action"):
        sel.raw(np.array(bad))


def test_misshaped_raw_and_mismatched_set_are_rejected():
    sel = Selector(CFG)
    with pytest.raises(ValueError, match="shape"):
        sel.select(full_set(), np.zeros(2))
    with pytest.raises(ValueError, match="dimensions"):
        sel.select(full_set(EngineConfig(adapt="all")), np.zeros(3))


def test_prepared_set_and_selection_survive_pickling():
    p = full_set()
    s = Selector(CFG).select(p, np.array([0.1, 0.2, 0.3]))
    assert pickle.loads(pickle.dumps(p)) == p
    assert pickle.loads(pickle.dumps(s)) == s


@settings(max_examples=150, deadline=None)
@given(
    p=prepared_sets(),
    u=st.floats(-1, 1),
    sigma=st.sampled_from([0.01, 0.05, 0.3]),
    selector=st.sampled_from(["posterior", "nearest"]),
)
def test_decision_table_picks_what_the_direct_rule_picks(p, u, sigma, selector):
    values, logb = p.values[0], p.log_belief[0]
    breaks, chosen = decision_table(values, logb, selector, sigma)
    if selector == "nearest":
        score = -np.abs(values - u)
    else:
        score = logb - (u - values) ** 2 / (2 * sigma * sigma)
    picked = chosen[bisect.bisect_left(breaks, u)]
    best = score.max()
    # the table's choice is a maximiser of the rule's score (up to rounding at exact ties)
    assert score[np.flatnonzero(values == picked)[0]] >= best - 1e-9 * max(1.0, abs(best))


def test_sets_built_for_another_rule_are_reinterpreted_by_the_selector():
    values = np.array([-1.0, 0.0, 0.2, 0.3, 1.0])
    logb = np.log(np.array([0.01, 0.01, 0.9, 0.07, 0.01]))
    built = PreparedSet.build(3, (1,), (values,), (logb,), "posterior", 0.05)
    u = np.array([0.0, 0.27, 0.0])
    assert Selector(CFG).select(built, u).stick[1] == 0.2
    assert Selector(dataclasses.replace(CFG, selector="nearest")).select(built, u).stick[1] == 0.3
