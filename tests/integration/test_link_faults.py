"""Link and offboard loss against the PX4 mock:
the autopilot's failsafe and the link's own loss detection.
"""

from __future__ import annotations

import asyncio
import time

import pytest

from tests.support.mock_autopilot import connected_link, running_mock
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
