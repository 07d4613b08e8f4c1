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


def test_link_inbox_hands_the_loop_the_latest_autopilot_message_once_per_wakeup():
    """The link's MAVSDK-thread callback drops foreign senders, keeps the autopilot's latest
    message per name and wakes the loop once per batch; the loop applies each exactly once."""
    import asyncio
    import json
    import threading
    from types import SimpleNamespace

    from vehicle.link import VehicleLink

    def message(sysid, compid, **fields):
        return SimpleNamespace(system_id=sysid, component_id=compid, fields_json=json.dumps(fields))

    async def scenario():
        link = VehicleLink()
        link.source = AutopilotSource(1)
        applied = []
        link._autopilot_handlers = {
            "ATTITUDE": lambda f: applied.append(("ATTITUDE", f["roll"])),
            "HEARTBEAT": lambda f: applied.append(("HEARTBEAT", f["custom_mode"])),
        }
        link._inbox, link._drain_scheduled = {}, False
        loop = asyncio.get_running_loop()
        on_attitude = link._autopilot_only(loop, "ATTITUDE")
        on_heartbeat = link._autopilot_only(loop, "HEARTBEAT")
        wakeups = []
        real_drain = link._drain_inbox
        link._drain_inbox = lambda: (wakeups.append(1), real_drain())

        def mavsdk_thread():  # a batch: two attitudes, a foreign one, a heartbeat
            on_attitude(message(1, 1, roll=0.1))
            on_attitude(message(1, 154, roll=9.0))  # a gimbal of the same system: dropped
            on_attitude(message(1, 1, roll=0.2))
            on_heartbeat(message(1, 1, custom_mode=7))

        thread = threading.Thread(target=mavsdk_thread)
        thread.start()
        thread.join()
        await asyncio.sleep(0.05)
        assert applied == [("ATTITUDE", 0.2), ("HEARTBEAT", 7)]
        assert len(wakeups) == 1
        assert link.source.dropped() == {"1/154 ATTITUDE": 1}
        on_attitude(message(1, 1, roll=0.3))  # the next batch wakes the loop again
        await asyncio.sleep(0.05)
        assert applied[-1] == ("ATTITUDE", 0.3) and len(wakeups) == 2

    asyncio.run(scenario())
