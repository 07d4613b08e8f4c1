"""Real MAVSDK against the PX4-flavoured mock over UDP loopback:
a whole offboard flight and the offboard rules.
"""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from tests.support.mock_autopilot import connected_link, fly_to_hover, running_mock
from vehicle.link import VehicleError
from vehicle.state import RateSetpoint

# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]

YAW_RATE_RAD_S = math.radians(30.0)


async def test_offboard_flight_yaw_rate_follows_then_hold_land_disarm() -> None:
    with running_mock("px4") as mock:
        async with connected_link(mock) as link:
            assert link.autopilot == "px4"
            await fly_to_hover(link, mock, altitude_m=2.0)
            assert mock.flight_mode == "HOLD"
            hover = mock.core.hover_thrust
            await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, hover))
            assert mock.flight_mode == "OFFBOARD"
            t_start = time.monotonic()
            samples = []
            while time.monotonic() - t_start < 5.0:
                await link.send(RateSetpoint(0.0, 0.0, YAW_RATE_RAD_S, hover))
                if time.monotonic() - t_start > 1.5:
                    samples.append((mock.state.yaw_rate_rad_s, link.telemetry.state.yaw_rate_rad_s))
                await asyncio.sleep(0.02)
            truth = [s[0] for s in samples]
            seen = [s[1] for s in samples]
            assert min(truth) > math.radians(27.0) and max(truth) < math.radians(33.0)
            assert abs(sum(seen) / len(seen) - YAW_RATE_RAD_S) < math.radians(2.0)
            assert link.telemetry.flight_mode == "OFFBOARD"
            received = mock.setpoints_received.since(t_start)
            assert received and all(s.honoured for s in received[5:])
            assert all(abs(s.yaw_rate_rad_s - YAW_RATE_RAD_S) < 1e-5 for s in received[5:])
            assert all(s.type_mask & 128 for s in received)  # attitude ignored, rates only

            await link.stop_offboard()
            await link.wait_for(lambda t: t.flight_mode == "HOLD", 3.0, "Hold after offboard stop")
            assert mock.flight_mode == "HOLD"
            await link.land()
            await link.wait_for(lambda t: not t.in_air, 15.0, "landed")
            await link.wait_for(lambda t: not t.armed, 5.0, "auto-disarm after landing")
            assert not mock.armed
            assert any("Disarmed by landing" in s for s in link.telemetry.status_texts)


async def test_offboard_refused_without_setpoints_and_by_fault() -> None:
    with running_mock("px4") as mock:
        async with connected_link(mock) as link:
            await fly_to_hover(link, mock, altitude_m=2.0)
            # MAVSDK itself refuses to start without a setpoint
            with pytest.raises(VehicleError, match="start offboard"):
                await link._do("start offboard", link._offboard._plugin.start)
            # the autopilot refuses: no recent setpoint stream (refuse_offboard fault)
            mock.set_refuse_offboard(True)
            with pytest.raises(VehicleError, match="start offboard failed"):
                await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, mock.core.hover_thrust))
            assert mock.flight_mode == "HOLD"
            # a non-finite setpoint never leaves the link
            before = mock.setpoints_received.total
            with pytest.raises(VehicleError, match="non-finite"):
                await link.send(RateSetpoint(0.0, float("nan"), 0.0, 0.5))
            with pytest.raises(VehicleError, match="non-finite"):
                await link.send(RateSetpoint(0.0, 0.0, math.inf, 0.5))
            await asyncio.sleep(0.2)
            assert all(
                math.isfinite(s.pitch_rate_rad_s) and math.isfinite(s.yaw_rate_rad_s)
                for s in mock.setpoints_received.snapshot()[before:]
            )
            mock.set_refuse_offboard(False)
            await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, mock.core.hover_thrust))
            assert mock.flight_mode == "OFFBOARD"


async def test_emergency_stop_from_another_thread_hovers_then_hands_over_to_hold() -> None:
    """The stall watchdog's action: from a thread, outside the event loop, the hover setpoint
    reaches the autopilot and offboard ends in Hold."""
    with running_mock("px4") as mock:
        async with connected_link(mock) as link:
            await fly_to_hover(link, mock, altitude_m=2.0)
            turning = RateSetpoint(0.0, 0.0, YAW_RATE_RAD_S, mock.core.hover_thrust)
            await link.start_offboard(turning)
            await link.wait_for(lambda t: t.flight_mode == "OFFBOARD", 3.0, "offboard")
            hover = RateSetpoint(0.0, 0.0, 0.0, mock.core.hover_thrust)
            before = time.monotonic()
            sent_s = await asyncio.to_thread(link.emergency_stop, hover)
            assert sent_s >= before
            await link.wait_for(lambda t: t.flight_mode == "HOLD", 3.0, "Hold after the stop")
            received = [abs(r.yaw_rate_rad_s) < 1e-6 for r in mock.setpoints_received.since(before)]
            # MAVSDK's own 20 Hz resend may put one last turn on the wire between ``before`` and
            # the hover (its thread races the test's clock read); once the hover is there, it is
            # the only setpoint the autopilot gets until Hold
            assert True in received, "the hover never reached the autopilot"
            assert all(received[received.index(True) :]), "a turn came again after the hover"
            assert link._offboard_calls == 0
            link.release_offboard()  # nothing in flight: the resend can be ended now
            with pytest.raises(VehicleError, match="non-finite"):
                link.emergency_stop(RateSetpoint(0.0, math.nan, 0.0, 0.5))
