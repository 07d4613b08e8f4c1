"""The mock's physics against closed-loop teleopd flights on the real autopilots.

The daemon's own flight logs of ``teleopd sim --external ... --duration 60`` against PX4 v1.16
SITL (SIH) and ArduCopter 4.7-dev SITL, trimmed (``tests/vehicle/data/README.md``), are cut into
1 s windows; each window's captured setpoints are flown through ``vehicle.dynamics.Quadrotor``
with the flavour's parameter set from the window's captured state (``sim.flight_replay``), and
the change over the window of roll, pitch, heading and heading-frame forward and lateral speed
is compared with the capture's.

What is held: the RMS of model minus capture within a bound (the replay's figures with about
25 % margin), and well below the capture's own change (the model explains most of what the
vehicle did); and the physics before the physics refit (drag 0.2 /s) is told apart on PX4.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sim.flight_replay import load_flight, replay_figures, replay_windows
from vehicle.dynamics import QuadrotorParams

DATA = Path(__file__).parent / "data"
PX4_FLIGHT = DATA / "px4-1.16-sih-teleopd-flight.csv.gz"
ARDUPILOT_FLIGHT = DATA / "arducopter-4.7dev-sitl-teleopd-flight.csv.gz"


@pytest.fixture(scope="module")
def px4_figures() -> dict[str, float]:
    return replay_figures(replay_windows(load_flight(PX4_FLIGHT), QuadrotorParams.px4_sih()))


@pytest.fixture(scope="module")
def ardupilot_figures() -> dict[str, float]:
    flight = load_flight(ARDUPILOT_FLIGHT)
    return replay_figures(replay_windows(flight, QuadrotorParams.arducopter_sitl(), "climb_rate"))


PX4_BOUNDS = {
    "rms_roll_rad": 0.015,
    "rms_pitch_rad": 0.012,
    "rms_yaw_rad": 0.13,
    "rms_forward_m_s": 0.095,
    "rms_lateral_m_s": 0.175,
}


def test_px4_capture_is_a_minute_of_turning_flight(px4_figures):
    assert px4_figures["windows"] >= 55
    assert px4_figures["signal_yaw_rad"] > 0.4  # heading changes of ~0.65 rad per second
    assert px4_figures["signal_lateral_m_s"] > 0.2


@pytest.mark.parametrize("figure", sorted(PX4_BOUNDS))
def test_px4_replay_within_bounds(px4_figures, figure):
    assert px4_figures[figure] <= PX4_BOUNDS[figure], px4_figures


@pytest.mark.parametrize(
    "quantity, share",
    [("roll_rad", 0.4), ("yaw_rad", 0.25), ("forward_m_s", 0.6), ("lateral_m_s", 0.55)],
)
def test_px4_model_explains_most_of_the_change(px4_figures, quantity, share):
    assert px4_figures[f"rms_{quantity}"] <= share * px4_figures[f"signal_{quantity}"]


def test_px4_replay_tells_the_old_drag_apart(px4_figures):
    old = dataclasses.replace(QuadrotorParams.px4_sih(), drag_n_per_m_s=0.2)
    before = replay_figures(replay_windows(load_flight(PX4_FLIGHT), old))
    assert before["rms_forward_m_s"] >= 3.0 * px4_figures["rms_forward_m_s"]


@pytest.mark.parametrize(
    "quantity, share, bound",
    [
        ("roll_rad", 0.6, 0.032),
        ("yaw_rad", 0.25, 0.21),
        ("forward_m_s", 0.6, 0.165),
        ("lateral_m_s", 0.8, 0.31),
    ],
)
def test_ardupilot_replay(ardupilot_figures, quantity, share, bound):
    figures = ardupilot_figures
    assert figures["windows"] >= 50
    assert figures[f"rms_{quantity}"] <= bound, figures
    assert figures[f"rms_{quantity}"] <= share * figures[f"signal_{quantity}"], figures
