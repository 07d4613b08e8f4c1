"""Link and offboard loss against the PX4 mock:
the autopilot's failsafe and the link's own loss detection.
"""

from __future__ import annotations

import asyncio
import time

import pytest

from tests.support.mock_autopilot import connected_link, link_config, running_mock
from vehicle.link import VehicleError, VehicleLink
from vehicle.state import RateSetpoint

pytestmark = pytest.mark.integration


async def test_offboard_loss_failsafe_to_hold_after_one_second_of_silence() -> None:
    with running_mock("px4") as mock:
        async with connected_link(mock) as link:
            await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, 0.0))
            assert mock.flight_mode == "OFFBOARD"
            await asyncio.sleep(0.5)
            assert mock.flight_mode == "OFFBOARD"  # MAVSDK's 20 Hz re-send keeps it alive
            silence_start = time.monotonic()
            mock.set_drop(to_vehicle=1.0)  # every setpoint is lost on the way
            while mock.flight_mode == "OFFBOARD" and time.monotonic() - silence_start < 5.0:
                await asyncio.sleep(0.01)
            assert mock.flight_mode == "HOLD"
            last_setpoint_s = mock.setpoints_received.snapshot()[-1].recv_time_s
            failsafe_s = next(
                t for t, _, text in mock.status_texts if "offboard control lost" in text
            )
            assert failsafe_s - last_setpoint_s >= mock.param(
                "COM_OF_LOSS_T"
            )  # not before COM_OF_LOSS_T
            mock.set_drop(to_vehicle=0.0)
            await link.wait_for(lambda t: t.flight_mode == "HOLD", 3.0, "Hold reported")
            assert any("offboard control lost" in s for s in link.telemetry.status_texts)


async def test_link_loss_reported_within_1_5_s_and_restored() -> None:
    with running_mock("px4") as mock:
        async with connected_link(mock, healthy=False) as link:
            await link.wait_for(lambda t: t.message_age_s < 0.1, 5.0, "telemetry flowing")
            assert link.connected
            freeze_start = time.monotonic()
            mock.freeze(3.0)
            lost_at = await link.wait_link_state(False, timeout_s=3.0)
            assert lost_at - freeze_start <= 1.5
            assert not link.telemetry.connected
            restored_at = await link.wait_link_state(True, timeout_s=6.0)
            assert restored_at - freeze_start >= 3.0  # not before the mock came back
            events = [e for _, e in link.link_events]
            assert events[-2:] == ["lost", "restored"]
            await link.wait_for(
                lambda t: t.message_age_s < 0.1 and t.heartbeat_age_s < 1.5, 3.0, "telemetry again"
            )


async def test_ardupilot_reboot_link_recovers_and_asks_for_telemetry_again() -> None:
    with running_mock("ardupilot") as mock:
        async with connected_link(mock) as link:
            await link.arm()
            assert link.telemetry.message_age_s < 0.5
            mock.reboot()
            await link.wait_link_state(False, timeout_s=3.0)
            await link.wait_link_state(True, timeout_s=6.0)
            assert mock.boot_count == 2 and not mock.armed
            # ArduCopter streams nothing after a reboot unless asked: the link asked again
            await link.wait_for(
                lambda t: t.message_age_s < 0.2 and not t.armed, 5.0, "telemetry after reboot"
            )
            assert mock.core.intervals_s.get(30) == pytest.approx(
                1.0 / link.config.telemetry_rate_hz
            )


async def test_close_during_an_unanswered_command_leaves_mavsdk_alive_until_it_returns() -> None:
    """A command that timed out on our side is still inside MAVSDK's blocking C call. close()
    must not wait for it, must not hold up the event loop's executor, and must not destroy
    MAVSDK under it (the call would then never return): MAVSDK goes once the call is back."""
    with running_mock("px4") as mock:
        link = VehicleLink(link_config(mock, command_timeout_s=0.5))
        await link.connect()
        await link.wait_healthy(timeout_s=15.0)
        mavsdk = link._mavsdk._mavsdk  # the native instance; its _handle is None once destroyed
        mock.freeze(5.0)  # nothing answers the command
        with pytest.raises(VehicleError, match="no answer"):
            await link.hold()
        assert link._calls_in_flight == 1  # still inside MAVSDK, waiting for its own timeout
        await link.close()
        assert link._calls_in_flight == 1  # close() returned without waiting for the call
        assert mavsdk._handle is not None  # and did not destroy MAVSDK under it
        await asyncio.wait_for(asyncio.get_running_loop().shutdown_default_executor(), 5.0)
        deadline = time.monotonic() + 20.0
        while mavsdk._handle is not None and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        assert link._calls_in_flight == 0  # MAVSDK's timeout ended the call...
        assert mavsdk._handle is None  # ...and then the reaper destroyed MAVSDK
