"""The diagnostic: prediction errors against the intention, on synthetic and flown trials."""

from __future__ import annotations

import numpy as np
import pytest

from sim.conditions import resolve_conditions
from sim.diagnose import PREDICTORS, horizon_ticks, prediction_errors
from sim.paths import make_path
from sim.pilot import profile
from sim.runner import TrialResult, TrialSetup, run_trial


def _synthetic(intended: np.ndarray, belief_mean: np.ndarray) -> TrialResult:
    n = intended.size
    stick = np.zeros((n, 3))
    stick[:, 1] = intended
    selected = stick.copy()
    zeros = np.zeros(n)
    return TrialResult(
        condition="synthetic",
        seed=0,
        dt_s=0.02,
        stick=stick,
        intended_yaw=intended,
        selected=selected,
        cmd_yaw_rate_rad_s=zeros,
        pos_ned_m=np.zeros((n, 3)),
        progress_m=zeros,
        distance_m=zeros,
        belief_mean=belief_mean,
        belief_lower=belief_mean,
        belief_upper=belief_mean,
        belief_mode=belief_mean,
        events={},
        path_length_m=1.0,
    )


def test_horizons_are_the_next_tick_and_150_ms():
    assert horizon_ticks(50.0) == (1, 8)  # 7.5 ticks, rounded half to even
    assert horizon_ticks(100.0) == (1, 15)


def test_a_belief_that_knows_the_future_has_zero_error_and_a_hold_pays_the_ramp():
    t = np.arange(3000) * 0.02  # long enough for the alpha-beta's start-up transient to fade
    intended = 0.5 * np.sin(0.5 * t)
    ahead = 3
    oracle = np.append(intended[ahead:], np.full(ahead, intended[-1]))
    d = prediction_errors([_synthetic(intended, oracle)], (ahead,))
    rms = {name: d["rms"][name][str(ahead)] for name in PREDICTORS}
    n = intended.size - ahead
    assert rms["belief_mean"] == pytest.approx(0.0, abs=1e-12)
    assert rms["belief_mode"] == pytest.approx(0.0, abs=1e-12)
    # the last selection (the intention itself here) lags by the horizon
    hold = np.sqrt(np.mean((intended[:n] - intended[ahead:]) ** 2))
    assert rms["last_selection"] == pytest.approx(hold) and hold > 0.01
    # on a smooth signal the rate extrapolation beats the hold
    assert rms["alpha_beta_extrapolated"] < rms["last_selection"]
    assert d["per_trial"]["raw_stick"][str(ahead)] == [pytest.approx(hold)]


def test_a_flown_raw_trial_selects_its_stick_to_the_grid():
    setup = TrialSetup(path=make_path("circle", radius_m=0.4), pilot=profile("novice"))
    (raw,) = resolve_conditions(["raw"])
    r = run_trial(setup, raw, 0)
    d = prediction_errors([r], horizon_ticks(50.0))
    for h in ("1", "8"):
        sel, stick = d["rms"]["last_selection"][h], d["rms"]["raw_stick"][h]
        assert abs(sel - stick) <= 0.01  # raw's selection is the stick on a 0.02 grid
        assert d["rms"]["belief_mean"][h] == pytest.approx(sel)  # no belief: the selection
    assert d["rms"]["raw_stick"]["8"] > d["rms"]["raw_stick"]["1"]


def test_paired_comparison_counts_wins_and_brackets_the_ratio():
    from sim.stats import paired_comparison

    a = [1.0, 2.0, 3.0, 4.0]
    b = [2.0, 2.5, 2.0, 8.0]
    p = paired_comparison(a, b)
    assert p["wins"] == 3 and p["pairs"] == 4
    assert p["ratio"] == pytest.approx(10.0 / 14.5)
    lo, hi = p["ci95"]
    assert lo <= p["ratio"] <= hi
    assert paired_comparison(a, b) == p  # seeded: the same interval every time
    same = paired_comparison(b, b)
    assert same["wins"] == 0 and same["ci95"] == [pytest.approx(1.0), pytest.approx(1.0)]
    with pytest.raises(ValueError, match="equal"):
        paired_comparison(a, b[:3])
