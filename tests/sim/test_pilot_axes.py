"""The three-axis pilot: the speed law, the height intent, 2-D paths unchanged, and a
short three-axis trial that is deterministic given its seed."""

from __future__ import annotations

import math
import types
from dataclasses import replace

import numpy as np
import pytest

from sim.conditions import resolve_conditions
from sim.paths import make_path
from sim.pilot import FEASIBLE_SHARE, PilotModel, SpeedLaw, pilot_axes, profile
from sim.runner import TrialSetup, run_trial

DT_S = 0.02


def _law(path, window_m: float = 0.0, **kw) -> SpeedLaw:
    args = dict(pace_m_s=0.5, exponent=1.0 / 3.0, window_m=window_m, speed_max_m_s=1.25)
    args.update(yaw_rate_max_rad_s=2.0, climb_rate_max_m_s=1.0, **kw)
    return SpeedLaw(path, **args)


def test_speed_follows_the_two_thirds_power_law_where_the_envelope_does_not_cap_it():
    path = make_path("lemniscate")
    law = _law(path)
    kappa = np.abs(path.curvature_1_m)
    cap = np.minimum(1.25, FEASIBLE_SHARE * 2.0 / np.maximum(kappa, 1e-12))
    free = law.speed_m_s < cap - 1e-9
    assert free.mean() > 0.5  # most of the lemniscate is flown under the law, not at a cap
    # v = K kappa^(-1/3): twice the curvature, 2^(-1/3) the speed
    np.testing.assert_allclose(law.speed_m_s[free] * kappa[free] ** (1.0 / 3.0), law.gain)
    assert np.all(law.speed_m_s <= cap + 1e-12)
    # the pace is kept: the lap at this speed profile takes length / pace
    lap_s = float(np.mean(1.0 / law.speed_m_s) * path.length_m)
    assert lap_s == pytest.approx(path.length_m / 0.5, rel=1e-6)


def test_speed_slows_before_a_turn_when_the_window_looks_ahead():
    path = make_path("rounded_square")
    near, ahead = _law(path), _law(path, window_m=0.5)
    corner = int(np.argmax(np.abs(path.curvature_1_m) > 1.0))  # first sample of the first arc
    before = corner - int(0.25 / path.s_m[1])  # a quarter metre before the turn
    assert ahead.speed_m_s[before] < near.speed_m_s[before]


def _obs_on(path, s: float, height: float, speed: float = 0.5):
    ne = path.point_at(s)
    yaw = float(path.heading_at(s))
    vel = np.array([speed * math.cos(yaw), speed * math.sin(yaw), 0.0])
    return types.SimpleNamespace(
        pos_ned_m=np.array([ne[0], ne[1], -(2.0 + height)]), yaw_rad=yaw, vel_ned_m_s=vel
    )


def _pilot(prof, path, seed: int = 0) -> PilotModel:
    return PilotModel(
        prof,
        seed,
        path=path,
        dt_s=DT_S,
        speed_max_m_s=1.25,
        yaw_rate_max_rad_s=2.0,
        hold_altitude_m=2.0,
        climb_rate_max_m_s=1.0,
    )


def test_height_intent_climbs_below_the_profile_and_descends_above_it():
    path = make_path("climbing_lemniscate")
    quiet = replace(profile("expert"), noise_floor=0.0, sdn_gain=0.0, tremor_rms=0.0)
    s = path.length_m / 4.0  # the top of the north lobe: 0.4 m up, level
    lookahead = max(quiet.min_lookahead_m, quiet.preview_s * 0.5)  # the yaw axis's preview
    target = float(path.height_at(s + lookahead))
    for height, sign in ((0.0, 1.0), (0.8, -1.0)):
        pilot = _pilot(quiet, path)
        for k in range(100):
            pilot.stick(_obs_on(path, s, height), k * DT_S)
        # the vertical pursuit: reach the preview point's height in preview_s (range 1 m/s)
        expected = (target - height) / quiet.preview_s
        assert sign * pilot.intended_stick[2] > 0.0
        assert pilot.intended_stick[2] == pytest.approx(expected, abs=quiet.revise_threshold)


def test_a_2d_path_keeps_the_yaw_only_pilot():
    path = make_path("circle", radius_m=0.8)
    novice = profile("novice")
    assert pilot_axes(novice, path) == "yaw"
    assert pilot_axes(novice, make_path("gate_slalom")) == "all"
    auto, yaw_only = _pilot(novice, path, 3), _pilot(replace(novice, axes="yaw"), path, 3)
    obs = _obs_on(path, 0.3, 0.0)
    a = np.array([auto.stick(obs, k * DT_S) for k in range(150)])
    b = np.array([yaw_only.stick(obs, k * DT_S) for k in range(150)])
    np.testing.assert_array_equal(a, b)
    # constant speed stick (0.5 of 1.25 m/s, quantized) once the hand has settled
    assert np.ptp(a[50:, 0]) == 0.0
    assert a[-1, 0] == pytest.approx(0.4, abs=novice.stick_resolution)


def test_a_short_three_axis_trial_tracks_the_height_profile_and_repeats_given_its_seed():
    path = make_path("climbing_lemniscate", a_m=0.6, climb_amplitude_m=0.3)
    setup = TrialSetup(path=path, pilot=profile("expert"))
    (raw,) = resolve_conditions(["raw"])
    first, again = run_trial(setup, raw, 5), run_trial(setup, raw, 5)
    assert first.completed
    np.testing.assert_array_equal(first.stick, again.stick)
    np.testing.assert_array_equal(first.pos_ned_m, again.pos_ned_m)
    height = -first.pos_ned_m[:, 2] - setup.altitude_m
    profile_h = path.height_at(first.progress_m)
    assert np.corrcoef(height, profile_h)[0, 1] > 0.8
    assert np.sqrt(np.mean(first.height_error_m**2)) < 0.5 * 0.3
    assert np.ptp(first.intended_stick[:, 0]) > 0.05  # the speed intention changes on the course
