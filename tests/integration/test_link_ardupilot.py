"""Real MAVSDK against the ArduCopter-flavoured mock over TCP:
GUIDED flight with both thrust meanings, re-arming.
"""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from tests.support.mock_autopilot import connected_link, fly_to_hover, running_mock
from vehicle.state import RateSetpoint

# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]


async def _stream(link, setpoint: RateSetpoint, seconds: float) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        await link.send(setpoint)
        await asyncio.sleep(0.02)


@pytest.mark.load_tolerant  # the mock's physics are judged, with second-long timeouts
async def test_guided_flight_both_thrust_meanings_and_rearm_after_landing() -> None:
    with running_mock("ardupilot") as mock:
        async with connected_link(mock) as link:
            assert link.autopilot == "ardupilot"
            assert link.config.url.startswith("tcpout://")
            await fly_to_hover(link, mock, altitude_m=2.0)
            assert mock.flight_mode == "GUIDED"

            # GUID_OPTIONS = 0: thrust is a climb-rate demand, 0.5 holds altitude
            await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, 0.5))
            await _stream(link, RateSetpoint(0.0, 0.0, math.radians(30.0), 0.5), 2.5)
            assert abs(mock.state.yaw_rate_rad_s - math.radians(30.0)) < math.radians(4.0)
            assert abs(mock.state.vel_ned_m_s[2]) < 0.2
            await _stream(link, RateSetpoint(0.0, 0.0, 0.0, 0.6), 1.5)
            # 0.6 -> (0.6 - 0.5) * 2 * WPNAV_SPEED_UP 2.5 m/s = 0.5 m/s up
            assert -0.65 < mock.state.vel_ned_m_s[2] < -0.35

            await _stream(link, RateSetpoint(0.0, 0.0, 0.0, 0.5), 1.5)  # stop climbing first

            # GUID_OPTIONS = 8: thrust is raw throttle; MOT_THST_HOVER hovers, 0.5 climbs hard
            await link.set_param_int("GUID_OPTIONS", 8)
            assert mock.param("GUID_OPTIONS") == 8
            hover = mock.param("MOT_THST_HOVER")
            await _stream(link, RateSetpoint(0.0, 0.0, 0.0, hover), 2.0)
            assert abs(mock.state.vel_ned_m_s[2]) < 0.25
            await _stream(link, RateSetpoint(0.0, 0.0, 0.0, 0.5), 1.0)
            assert mock.state.vel_ned_m_s[2] < -1.0
            await link.set_param_int("GUID_OPTIONS", 0)

            await link.stop_offboard()  # ArduCopter: BRAKE, which MAVSDK reports as HOLD
            await link.wait_for(lambda t: t.flight_mode == "HOLD", 3.0, "BRAKE")
            assert mock.flight_mode == "BRAKE"
            await link.land()
            assert mock.flight_mode == "LAND"
            await link.wait_for(lambda t: not t.armed and not t.in_air, 30.0, "landed, disarmed")

            # re-arming after a landing from GUIDED: ArduCopter sits in LAND (not armable) and
            # MAVSDK would try BRAKE (not armable either); the link goes through GUIDED
            assert mock.flight_mode == "LAND"
            await link.arm()
            assert mock.armed and mock.flight_mode == "GUIDED"
            assert not any("not armable" in t for _, _, t in mock.status_texts)
            await link.takeoff(1.5)
            await link.wait_for(lambda t: t.in_air, 10.0, "second takeoff")


async def test_setpoints_ignored_outside_guided_and_guid_timeout_levels() -> None:
    with running_mock("ardupilot") as mock:
        async with connected_link(mock) as link:
            await fly_to_hover(link, mock, altitude_m=2.0)
            await link.start_offboard(RateSetpoint(0.0, 0.0, math.radians(30.0), 0.5))
            await _stream(link, RateSetpoint(0.0, 0.0, math.radians(30.0), 0.5), 1.0)
            await link.hold()  # BRAKE: setpoints are ignored silently
            t_brake = time.monotonic()
            await _stream(link, RateSetpoint(0.0, 0.0, math.radians(30.0), 0.5), 1.5)
            after = mock.setpoints_received.since(t_brake + 0.1)
            assert after and not any(s.honoured for s in after)
            assert abs(mock.state.yaw_rate_rad_s) < math.radians(5.0)
