"""The autopilot-only guard and the HEARTBEAT mode decoding the link uses instead of MAVSDK's.

The modes are checked against the mock's own encoders (the numbers PX4 and ArduCopter put on
the wire) and MAVSDK 4.1's names, which the daemon compares against ("OFFBOARD", "HOLD"...).
"""

from __future__ import annotations

import pytest

from vehicle.flight_modes import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_PX4,
    flight_mode_name,
    heartbeat_armed,
    heartbeat_mode,
    landed_state_name,
)
from vehicle.mock.ardupilot import AP_MODES
from vehicle.mock.px4 import PX4_MODES, px4_custom_mode
from vehicle.source_guard import AutopilotSource

PX4_AS_MAVSDK = {"RTL": "RETURN_TO_LAUNCH"}
ARDUCOPTER_AS_MAVSDK = {
    "STABILIZE": "STABILIZED",
    "ALT_HOLD": "ALTCTL",
    "GUIDED": "OFFBOARD",
    "LOITER": "HOLD",
    "RTL": "RETURN_TO_LAUNCH",
    "LAND": "LAND",
    "BRAKE": "HOLD",
}


@pytest.mark.parametrize("mode", sorted(PX4_MODES))
def test_px4_modes_decode_to_mavsdk_names(mode: str) -> None:
    assert flight_mode_name(MAV_AUTOPILOT_PX4, px4_custom_mode(mode)) == PX4_AS_MAVSDK.get(
        mode, mode
    )


@pytest.mark.parametrize("mode", sorted(AP_MODES))
def test_arducopter_modes_decode_to_mavsdk_names(mode: str) -> None:
    name = flight_mode_name(MAV_AUTOPILOT_ARDUPILOTMEGA, AP_MODES[mode])
    assert name == ARDUCOPTER_AS_MAVSDK[mode]


def test_heartbeat_without_custom_mode_states_no_mode_and_armed_is_bit_7() -> None:
    assert heartbeat_mode(MAV_AUTOPILOT_PX4, 128, px4_custom_mode("OFFBOARD")) is None
    assert heartbeat_mode(MAV_AUTOPILOT_PX4, 129, px4_custom_mode("OFFBOARD")) == "OFFBOARD"
    assert heartbeat_armed(129) and not heartbeat_armed(1)
    assert flight_mode_name(MAV_AUTOPILOT_PX4, 0xFFFFFFFF) == "UNKNOWN"
    assert flight_mode_name(MAV_AUTOPILOT_ARDUPILOTMEGA, 999) == "UNKNOWN"
    assert [landed_state_name(n) for n in range(6)] == [
        "UNKNOWN",
        "ON_GROUND",
        "IN_AIR",
        "TAKING_OFF",
        "LANDING",
        "UNKNOWN",
    ]


def test_only_the_autopilots_system_and_component_are_accepted_the_rest_counted() -> None:
    source = AutopilotSource(system_id=1)
    assert source.accept(1, 1, "ATTITUDE")
    assert not source.accept(1, 154, "ATTITUDE")  # a gimbal of the same vehicle
    assert not source.accept(1, 191, "HEARTBEAT")  # a companion computer
    assert not source.accept(1, 191, "HEARTBEAT")
    assert not source.accept(42, 1, "ATTITUDE")  # another vehicle's autopilot
    assert source.accepted == 1 and source.dropped_total == 4
    assert source.dropped() == {
        "1/154 ATTITUDE": 1,
        "1/191 HEARTBEAT": 2,
        "42/1 ATTITUDE": 1,
    }
