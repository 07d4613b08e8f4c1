"""The arc figures (sim/arcs.py) and the estimate's error (sim/flight_metrics.py) on tracks whose
answers are known: a circle, a walking circle, a slipping one, an estimate off by a known amount."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.arcs import arc_figures, fit_circle, lap_bounds
from sim.flight_metrics import estimate_error_figures

PERIOD_S = 0.02


def circle_track(radius_m, speed_m_s, seconds, drift_ne_m_s=(0.0, 0.0), slip_m_s=0.0, noise_m=0.0):
    """A vehicle flying a circle of ``radius_m`` at ``speed_m_s`` (turning right), its centre
    walking at ``drift_ne_m_s``, heading ``slip_m_s`` off its velocity's direction."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, seconds, PERIOD_S)
    rate = speed_m_s / radius_m
    course = rate * t
    centre = np.outer(t, drift_ne_m_s)
    pos = centre + radius_m * np.column_stack([np.sin(course), 1.0 - np.cos(course)])
    pos += noise_m * rng.standard_normal(pos.shape)
    vel = speed_m_s * np.column_stack([np.cos(course), np.sin(course)]) + np.asarray(drift_ne_m_s)
    slip_angle = math.asin(slip_m_s / speed_m_s)
    yaw = course - slip_angle  # the nose points left of the track: the velocity slips right
    n = len(t)
    return pos, vel, yaw, np.full(n, speed_m_s), np.full(n, rate)


def test_fit_circle_finds_a_noisy_circle_and_refuses_a_line() -> None:
    pos, *_ = circle_track(2.0, 0.5, 30.0, noise_m=0.01)
    cn, ce, r, rms = fit_circle(pos)
    assert (cn, ce, r) == pytest.approx((0.0, 2.0, 2.0), abs=0.01)
    assert rms == pytest.approx(0.01, rel=0.2)
    assert all(math.isnan(v) for v in fit_circle(np.array([[0.0, 0.0], [1.0, 1.0]])))


def test_a_clean_arc_flies_its_radius_without_drift_or_slip() -> None:
    figures = arc_figures(*circle_track(1.0, 0.5, 40.0))
    assert figures["radius_m"] == pytest.approx(1.0, abs=1e-6)
    assert figures["radius_commanded_m"] == pytest.approx(1.0)
    assert abs(figures["radius_error_fraction"]) < 1e-6
    assert figures["laps"] == 3.0  # 40 s at 2 pi s a lap... 3 whole ones (12.57 s each)
    assert figures["centre_drift_m_per_lap"] < 1e-6
    assert abs(figures["side_slip_rms_m_s"]) < 1e-9


def test_a_walking_circle_drifts_by_its_walk_per_lap() -> None:
    lap_s = 2 * math.pi * 1.0 / 0.5
    figures = arc_figures(*circle_track(1.0, 0.5, 40.0, drift_ne_m_s=(0.01, 0.0)))
    assert figures["centre_drift_m_per_lap"] == pytest.approx(0.01 * lap_s, rel=0.05)


def test_side_slip_is_measured_across_the_heading() -> None:
    figures = arc_figures(*circle_track(2.0, 0.5, 30.0, slip_m_s=0.05))
    assert figures["side_slip_mean_m_s"] == pytest.approx(0.05, rel=1e-3)
    assert figures["side_slip_rms_m_s"] == pytest.approx(0.05, rel=1e-3)


def test_laps_are_cut_at_every_full_turn_either_way() -> None:
    yaw = np.linspace(0.0, -4.5 * math.pi, 451)
    laps = lap_bounds(yaw)  # 0.01 pi a step: a lap is 200 steps (one either side of rounding)
    assert len(laps) == 2 and all(abs((b - a) - 200) <= 1 for a, b in laps)
    assert lap_bounds(np.zeros(5)) == []


def test_estimate_error_figures() -> None:
    n = 500
    truth = np.zeros((n, 3))
    estimate = truth + np.array([0.3, 0.4, -0.1])  # 0.5 m off horizontally, 0.1 m in height
    vel_t, vel_e = np.zeros((n, 3)), np.tile([0.0, 0.2, 0.0], (n, 1))
    yaw_t = np.full(n, math.pi - 0.01)
    yaw_e = np.full(n, -math.pi + 0.01)  # 0.02 rad across the wrap
    truth[:50] = np.nan  # no truth yet: left out
    figures = estimate_error_figures(truth, estimate, vel_t, vel_e, yaw_t, yaw_e)
    assert figures["estimate_pos_rms_m"] == pytest.approx(0.5)
    assert figures["estimate_height_rms_m"] == pytest.approx(0.1)
    assert figures["estimate_vel_rms_m_s"] == pytest.approx(0.2)
    assert figures["estimate_yaw_rms_deg"] == pytest.approx(math.degrees(0.02))
    none = estimate_error_figures(
        np.full((3, 3), np.nan), estimate[:3], vel_t[:3], vel_e[:3], yaw_t[:3], yaw_e[:3]
    )
    assert math.isnan(none["estimate_pos_rms_m"])
