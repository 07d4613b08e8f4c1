"""The mock's physics against the autopilots' own open-loop step responses.

The captured command sequences (PX4 v1.16 SIH and ArduCopter 4.7-dev SITL, offboard
attitude-rate mode; trimmed copies of ``shared/data/*-sitl/*-steps.jsonl.gz``, see
``tests/vehicle/data/README.md``) are replayed through ``vehicle.dynamics.Quadrotor`` with
each flavour's parameter set, and the model's telemetry is compared with the captured one.

Bounds (the physics refit's targets, and RMS bounds with about 30 % margin over the fit's
residuals in docs/vehicle-math.md):

- forward speed at the end of the first 4 s of each tilt hold within 10 % of the capture;
- yaw-rate t63 of the 30 and 60 deg/s steps within 40 ms of the capture;
- RMS of model minus capture: forward speed over each pitch segment, roll over the roll
  pulses, yaw rate over the yaw steps, climb rate over the thrust steps (``RMS_BOUNDS``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.step_replay import compare, load_step_capture, replay_segment
from vehicle.dynamics import QuadrotorParams

DATA = Path(__file__).parent / "data"

FLAVOURS = {
    "px4": (DATA / "px4-1.16-sih-steps.csv.gz", QuadrotorParams.px4_sih(), "collective"),
    "ardupilot": (
        DATA / "arducopter-4.7dev-sitl-steps.csv.gz",
        QuadrotorParams.arducopter_sitl(),
        "climb_rate",
    ),
}

RMS_BOUNDS = {
    "px4": {
        "rms_forward_speed_m_s": 0.09,
        "rms_roll_rad": 0.009,
        "rms_yaw_rate_rad_s": 0.035,
        "rms_climb_rate_m_s": 0.10,
    },
    "ardupilot": {
        "rms_forward_speed_m_s": 0.05,
        "rms_roll_rad": 0.006,
        "rms_yaw_rate_rad_s": 0.03,
        "rms_climb_rate_m_s": 0.04,
    },
}


@pytest.fixture(scope="module", params=sorted(FLAVOURS))
def replayed(request):
    path, params, meaning = FLAVOURS[request.param]
    capture = load_step_capture(path)
    figures = {
        name: compare(segment, replay_segment(segment, params, meaning))
        for name, segment in capture.items()
    }
    return request.param, figures


def test_capture_has_every_segment(replayed):
    _, figures = replayed
    assert set(figures) == {
        "pitch_-5deg",
        "pitch_-10deg",
        "roll_pulses",
        "yaw_steps",
        "thrust_steps",
    }


def test_forward_speed_after_each_tilt_hold_within_10_percent(replayed):
    _, figures = replayed
    for name in ("pitch_-5deg", "pitch_-10deg"):
        fig = figures[name]
        captured = fig["capture_forward_speed_end_m_s"]
        assert captured > 0.5  # the vehicle did fly forward
        assert fig["model_forward_speed_end_m_s"] == pytest.approx(captured, rel=0.10), name


def test_yaw_rate_delay_within_40_ms(replayed):
    _, figures = replayed
    fig = figures["yaw_steps"]
    for step in ("yaw_30dps", "yaw_60dps"):
        captured = fig[f"capture_{step}_t63_s"]
        assert 0.2 < captured < 0.6
        assert abs(fig[f"model_{step}_t63_s"] - captured) <= 0.040, step


def test_rms_of_model_minus_capture_within_bounds(replayed):
    flavour, figures = replayed
    checked = 0
    for name, fig in figures.items():
        for key, bound in RMS_BOUNDS[flavour].items():
            if key in fig:
                assert fig[key] <= bound, (name, key, fig[key])
                checked += 1
    assert checked == 5  # two pitch segments, roll, yaw, thrust


def test_the_old_physics_fail_the_px4_capture():
    # the pre-fit mock (drag 0.2, SIH's 20 N) flies 2.7 times too fast after the -10 deg hold:
    # the replay tells a bad parameter set from a good one
    path, _, meaning = FLAVOURS["px4"]
    segment = load_step_capture(path)["pitch_-10deg"]
    old = QuadrotorParams(drag_n_per_m_s=0.2, vertical_drag_n_per_m_s=0.2, max_thrust_n=20.0)
    fig = compare(segment, replay_segment(segment, old, meaning))
    assert fig["model_forward_speed_end_m_s"] > 2.0 * fig["capture_forward_speed_end_m_s"]
