"""The lost pilot comes back: far from the course the pilot steers on the heading error.

Flown in the sim's own closed loop (``sim.runner.run_trial``: the quadrotor dynamics, the
daemon's setpoint conversion, the ``raw`` condition), started 5 m off every course of
``sim.paths`` at headings all round, at every profile; and, near the course, the law is the
old pure pursuit bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from intent.config import EngineConfig
from sim.conditions import BUILTIN_CONDITIONS
from sim.paths import PATH_NAMES, make_path
from sim.pilot import PROFILE_NAMES, PilotModel, _clamp, _recovery_weight, profile
from sim.runner import TrialSetup, check_feasible, run_trial

ENGINE = EngineConfig(speed_max_m_s=1.25, yaw_rate_max_rad_s=2.0)
RAW = BUILTIN_CONDITIONS["raw"]
OFFSET_M = 5.0
BACK_WITHIN_M = 0.3
BACK_BY_S = 20.0
PATHS = {name: make_path(name) for name in PATH_NAMES}


def _pure_pursuit(self: PilotModel, pos_ne: np.ndarray, yaw_rad: float, speed_m_s: float):
    """The pilot's steering law before the recovery: pure pursuit alone (the reference)."""
    p = self.profile
    self.progress_m = self.path.project(pos_ne, self.progress_m)
    lookahead = self._lookahead_m(speed_m_s)
    los = self.path.point_at(self.progress_m + lookahead) - pos_ne
    eta = math.atan2(los[1], los[0]) - yaw_rad
    eta = (eta + math.pi) % (2.0 * math.pi) - math.pi
    distance = max(float(np.hypot(*los)), 1e-3)
    yaw_rate = p.steering_gain * p.speed_m_s * 2.0 * math.sin(eta) / distance
    return _clamp(yaw_rate / self.yaw_rate_max_rad_s)


def _headings(course: str, pilot: str) -> tuple[int, int]:
    """Two opposite headings (eighths of a turn) per course and pilot, chosen so that every
    course and every pilot is started at all eight headings across the grid."""
    first = (PATH_NAMES.index(course) + PROFILE_NAMES.index(pilot)) % 8
    return first, (first + 4) % 8


@pytest.mark.parametrize("pilot", PROFILE_NAMES)
@pytest.mark.parametrize("course", PATH_NAMES)
def test_started_5_m_off_the_pilot_is_back_on_the_course_within_20_s(course, pilot):
    path = PATHS[course]
    prof = profile(pilot)
    window = TrialSetup(path=path, pilot=prof, engine=ENGINE)
    try:
        check_feasible(window)
    except ValueError as refused:  # the runner refuses the course at this pilot's pace
        pytest.skip(str(refused))
    for eighth in _headings(course, pilot):
        side = OFFSET_M if eighth % 2 == 0 else -OFFSET_M  # right of the start, or left
        setup = TrialSetup(
            path=path,
            pilot=prof,
            engine=ENGINE,
            # fly the 20 s the pilot has (a trial also ends when the course is done)
            timeout_factor=BACK_BY_S * prof.speed_m_s / path.length_m,
            start_offset_m=side,
            start_heading_offset_rad=eighth * math.pi / 4.0,
        )
        result = run_trial(setup, RAW, seed=eighth)
        distance = result.distance_3d_m if path.is_3d else result.distance_m
        assert distance[0] > OFFSET_M - 0.5, "the trial did not start off the course"
        back = np.nonzero(distance <= BACK_WITHIN_M)[0]
        assert back.size, (
            f"{course}/{pilot} heading {eighth * 45} deg: never within {BACK_WITHIN_M} m in "
            f"{result.n_ticks * result.dt_s:.1f} s (closest {distance.min():.2f} m)"
        )
        assert back[0] * result.dt_s <= BACK_BY_S


@pytest.mark.parametrize("pilot", PROFILE_NAMES)
def test_near_the_course_the_sticks_are_the_pure_pursuits_bit_for_bit(pilot, monkeypatch):
    path = make_path("lemniscate", a_m=1.1)  # the population's lemniscate: every pace flies it
    prof = profile(pilot)
    setup = TrialSetup(path=path, pilot=prof, engine=ENGINE)
    lookahead_m = max(prof.min_lookahead_m, prof.preview_s * prof.speed_m_s)
    # the first seed whose flight stays within the look-ahead (a lapsing pilot's may not)
    for seed in range(10):
        new = run_trial(setup, RAW, seed=seed)
        if new.distance_m.max() < lookahead_m:
            break
    assert new.distance_m.max() < lookahead_m, "no flight of ten stayed within the look-ahead"
    monkeypatch.setattr(PilotModel, "_desired_yaw_stick", _pure_pursuit)
    old = run_trial(setup, RAW, seed=seed)
    np.testing.assert_array_equal(new.stick, old.stick)
    np.testing.assert_array_equal(new.pos_ned_m, old.pos_ned_m)


def test_far_off_the_pilot_turns_at_full_stick_toward_the_course():
    path = PATHS["circle"]  # from (0, 0) north, turning right; centre (0, 0.8)
    pilot = PilotModel(
        profile("expert"), 0, path=path, dt_s=0.02, speed_max_m_s=1.25, yaw_rate_max_rad_s=2.0
    )
    here = np.array([0.0, -5.0])  # 5 m west of the start, facing west: away from the course
    # facing west and a little south: the course is behind on the left, so hard left...
    assert pilot._desired_yaw_stick(here, -math.pi / 2.0 - 0.3, 0.5) == -1.0
    pilot.reset()  # ...and facing west and a little north: hard right
    assert pilot._desired_yaw_stick(here, -math.pi / 2.0 + 0.3, 0.5) == 1.0
    pilot.reset()
    facing = float(np.arctan2(*(path.point_at(0.5) - here)[::-1]))  # toward its target
    assert abs(pilot._desired_yaw_stick(here, facing, 0.5)) < 1e-9


def test_the_blend_has_no_jump_at_the_look_ahead():
    lookahead_m = 0.5
    assert _recovery_weight(0.0, lookahead_m) == 0.0
    assert _recovery_weight(lookahead_m, lookahead_m) == 0.0
    assert _recovery_weight(2.0 * lookahead_m, lookahead_m) == 1.0
    assert _recovery_weight(9.0, lookahead_m) == 1.0
    off = np.linspace(0.0, 3.0 * lookahead_m, 3001)
    weight = np.array([_recovery_weight(float(d), lookahead_m) for d in off])
    assert np.all(np.diff(weight) >= 0.0)
    # smoothstep: slope at most 1.5 / band, so neighbouring samples differ by little
    assert np.max(np.abs(np.diff(weight))) <= 1.5 / lookahead_m * (off[1] - off[0]) + 1e-12
    # and the yaw intent along a line out from the course changes as smoothly
    path = PATHS["slalom"]
    pilot = PilotModel(
        profile("novice"), 0, path=path, dt_s=0.02, speed_max_m_s=1.25, yaw_rate_max_rad_s=2.0
    )
    sticks = []
    for east in np.linspace(0.0, 1.5, 1501):
        pilot.reset()
        sticks.append(pilot._desired_yaw_stick(np.array([0.3, -east]), 1.2, 0.5))
    assert np.max(np.abs(np.diff(sticks))) < 0.02
