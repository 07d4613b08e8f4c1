"""LinkConfig validation and the link's refusals that need no flight (no autopilot,
non-finite setpoints).
"""

from __future__ import annotations

import math

import pytest

from tests.support.mock_autopilot import free_udp_port
from vehicle.link import LinkConfig, VehicleError, VehicleLink


def test_defaults_are_the_field_setup() -> None:
    cfg = LinkConfig()
    assert cfg.url == "udpin://127.0.0.1:14540"  # loopback unless a config widens it
    assert cfg.heartbeat_timeout_s > 1.0  # PX4 and ArduCopter beat at 1 Hz


@pytest.mark.parametrize(
    ("values", "key"),
    [
        ({"url": "http://127.0.0.1:14540"}, "link.url"),
        ({"connect_timeout_s": 0.0}, "link.connect_timeout_s"),
        ({"telemetry_rate_hz": math.inf}, "link.telemetry_rate_hz"),
        ({"heartbeat_timeout_s": "fast"}, "link.heartbeat_timeout_s"),
        ({"no_such_key": 1}, "link.no_such_key"),
    ],
)
def test_bad_values_name_the_key(values, key) -> None:
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        LinkConfig.from_mapping(values)


def test_from_mapping_round_trip() -> None:
    cfg = LinkConfig.from_mapping({"url": "tcpout://127.0.0.1:5760", "telemetry_rate_hz": 30})
    assert cfg.url == "tcpout://127.0.0.1:5760" and cfg.telemetry_rate_hz == 30.0


@pytest.mark.integration
async def test_no_autopilot_is_a_vehicle_error() -> None:
    link = VehicleLink(
        LinkConfig(url=f"udpin://127.0.0.1:{free_udp_port()}", connect_timeout_s=0.3)
    )
    with pytest.raises(VehicleError, match="no autopilot"):
        await link.connect()
    with pytest.raises(VehicleError, match="not connected"):
        await link.arm()


def test_non_finite_telemetry_keeps_the_last_good_values() -> None:
    link = VehicleLink(LinkConfig())
    rates = {"rollspeed": 0.0, "pitchspeed": 0.0, "yawspeed": 0.0}
    link._on_autopilot_attitude(
        {"roll": math.radians(10.0), "pitch": 0.0, "yaw": 1.5, "time_boot_ms": 1000, **rates}
    )
    # MAVSDK's JSON renders a NaN or infinite float as null
    link._on_autopilot_attitude({"roll": None, "pitch": 0.0, "yaw": None, **rates})
    link._on_autopilot_local_position(
        {"x": 1.0, "y": 2.0, "z": -3.0, "vx": 0.5, "vy": 0.0, "vz": 0.0}
    )
    link._on_autopilot_local_position(
        {"x": 1.0, "y": 2.0, "z": -3.0, "vx": None, "vy": 0.0, "vz": 0.0}
    )
    state = link.telemetry.state
    assert state.is_finite()
    assert state.roll_rad == pytest.approx(math.radians(10.0)) and state.vel_ned_m_s[0] == 0.5
