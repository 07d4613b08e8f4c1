"""Fuzzing the MAVLink input: junk, truncated, corrupt, foreign and replayed frames to the link.

The PX4 mock flies in Offboard through the real ``VehicleLink`` (MAVSDK) while a second
socket sprays the link's UDP port: random bytes, truncated and bad-CRC frames whose payload
would be NaN, oversized datagrams, valid frames from foreign system ids (another vehicle,
a GCS), duplicated and out-of-order replays of the autopilot's own frames. What must be
ignored does not reach the telemetry; what cannot be told apart (the autopilot's own id)
may reach it, but the setpoints built from it stay finite and inside the envelope, the
setpoint stream keeps flowing, and the link stays up. Foreign heartbeats do not mask a
frozen autopilot.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import random
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from daemon.control import control_step
from daemon.statemachine import Mode, State
from intent.config import EngineConfig
from intent.selector import Selector
from tests.support.mock_autopilot import connected_link, fly_to_hover, running_mock
from vehicle.setpoints import SetpointConfig, hover_setpoint
from vehicle.state import RateSetpoint

pytestmark = [pytest.mark.faults, pytest.mark.integration]

SETPOINTS = SetpointConfig()
SELECTOR = Selector(EngineConfig())
TICK_S = 0.02


def _port(mock) -> int:
    return int(mock.client_url.rsplit(":", 1)[1])


def _frame(sysid: int, compid: int, msg) -> bytes:
    return msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid))


def _nan_attitude(sysid: int = 1, angle: float = math.nan) -> bytes:
    msg = mavlink.MAVLink_attitude_message(0, angle, angle, angle, math.nan, math.nan, math.nan)
    return _frame(sysid, 1, msg)


def junk_datagrams(rng: random.Random) -> list[bytes]:
    """Random bytes, magic + junk, truncated and bad-CRC frames, v1 junk, huge and empty ones."""
    out = [bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300))) for _ in range(20)]
    out += [
        b"\xfd" + bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 280))) for _ in range(20)
    ]
    out += [
        b"\xfe" + bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 263))) for _ in range(10)
    ]
    good = _nan_attitude(angle=math.inf)  # would break the telemetry if a corrupt copy got through
    out += [good[: rng.randint(1, len(good) - 1)] for _ in range(20)]  # truncated
    for _ in range(20):  # one byte flipped: the CRC no longer matches
        b = bytearray(good)
        i = rng.randint(10, len(b) - 1)
        b[i] ^= 1 << rng.randint(0, 7)
        out.append(bytes(b))
    out.append(b"\xfd" * 65000)
    out.append(b"")
    return out


def foreign_frames(senders=((42, 1), (255, 190))) -> list[bytes]:
    """Valid frames from other senders (default: a second vehicle, 42, and a GCS, 255)."""
    out = []
    for sysid, compid in senders:
        out += [
            _frame(sysid, compid, mavlink.MAVLink_heartbeat_message(2, 12, 1 | 128, 1 << 16, 4, 3)),
            _frame(sysid, compid, mavlink.MAVLink_attitude_message(0, 1.0, -0.8, 3.0, 5, 5, 5)),
            _frame(
                sysid,
                compid,
                mavlink.MAVLink_local_position_ned_message(0, 1e6, -1e6, 1e3, 50, 50, 50),
            ),
            _frame(sysid, compid, mavlink.MAVLink_statustext_message(2, b"spoofed status")),
            _nan_attitude(sysid) if sysid != 1 else b"",
        ]
    return [f for f in out if f]


async def _stream_setpoints(link, stop: asyncio.Event, safe: list[RateSetpoint]) -> None:
    """The daemon's tick in miniature: telemetry -> control_step (raw, centred) -> link.send."""
    mode = Mode(State.OFFBOARD_RAW, offboard=True)
    while not stop.is_set():
        out = control_step(mode, (0.0, 0.0, 0.0), None, link.telemetry.state, SELECTOR, SETPOINTS)
        safe.append(out.setpoint)
        await link.send(out.setpoint)
        await asyncio.sleep(TICK_S)


@contextlib.asynccontextmanager
async def offboard_flight(mock):
    """Link connected, vehicle hovering in Offboard with a tick-rate setpoint stream running."""
    async with connected_link(mock) as link:
        await fly_to_hover(link, mock, altitude_m=2.0)
        await link.start_offboard(hover_setpoint(SETPOINTS))
        stop = asyncio.Event()
        sent: list[RateSetpoint] = []
        task = asyncio.create_task(_stream_setpoints(link, stop, sent))
        await link.wait_for(lambda t: t.flight_mode == "OFFBOARD", 5.0, "Offboard")
        try:
            yield link, sent
        finally:
            stop.set()
            await task


def assert_safe(sp: RateSetpoint) -> None:
    """Finite and inside the envelope."""
    assert sp.is_finite()
    assert abs(sp.roll_rate_rad_s) <= SETPOINTS.max_roll_rate_rad_s
    assert abs(sp.pitch_rate_rad_s) <= SETPOINTS.max_pitch_rate_rad_s
    assert abs(sp.yaw_rate_rad_s) <= SETPOINTS.max_yaw_rate_rad_s
    assert SETPOINTS.thrust_min <= sp.thrust <= SETPOINTS.thrust_max


async def _spray(port: int, datagrams: list[bytes], seconds: float, link, checks: list) -> None:
    """Send the datagrams round-robin for ``seconds``, sampling the link between bursts."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as inj:
        inj.setblocking(False)
        t_end = time.monotonic() + seconds
        i = 0
        while time.monotonic() < t_end:
            for _ in range(20):
                with contextlib.suppress(BlockingIOError, OSError):
                    inj.sendto(datagrams[i % len(datagrams)], ("127.0.0.1", port))
                i += 1
            checks.append((link.connected, link.telemetry))
            await asyncio.sleep(0.01)


async def test_junk_corrupt_and_foreign_frames_never_reach_the_telemetry() -> None:
    """None of it is believed: attitude, mode and status stay the autopilot's own."""
    with running_mock("px4") as mock:
        async with offboard_flight(mock) as (link, sent):
            before = mock.setpoints_received.total
            checks: list = []
            datagrams = junk_datagrams(random.Random(7)) + foreign_frames()
            await _spray(_port(mock), datagrams, 2.0, link, checks)
            received = mock.setpoints_received.total - before
            assert checks and all(connected for connected, _ in checks)
            for _, t in checks:
                assert t.state.is_finite()
                assert abs(t.state.roll_rad) < 0.3 and abs(t.state.pitch_rad) < 0.3
                assert t.flight_mode == "OFFBOARD"
                assert abs(t.state.pos_ned_m[0]) < 50.0
            assert not any("spoofed" in s for s in link.telemetry.status_texts)
            assert mock.flight_mode == "OFFBOARD"
            assert received >= 0.5 * 2.0 / TICK_S  # the stream kept flowing under the spray
            for sp in sent:
                assert_safe(sp)


async def test_replayed_duplicated_and_nan_frames_from_the_autopilot_id_stay_harmless() -> None:
    """Its own id cannot be told apart: the link stays up and every setpoint from it is safe."""
    with running_mock("px4") as mock:
        async with offboard_flight(mock) as (link, sent):
            own = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
            frames = []
            for k in range(
                30
            ):  # an old attitude, each frame three times, sequence numbers reversed
                msg = mavlink.MAVLink_attitude_message(1000 + k, 0.25, -0.25, 1.0, 0.0, 0.0, 0.0)
                frames += [msg.pack(own)] * 3
            frames.reverse()
            # A sibling component of the autopilot's system (a gimbal, 154): MAVSDK's telemetry
            # takes the system's messages from any component, so this cannot be filtered either.
            frames += [f for f in foreign_frames(((1, 154),)) if b"spoofed" not in f]
            frames += [_nan_attitude(1)] * 10 + [_nan_attitude(1, angle=math.inf)] * 10
            frames += [
                _frame(1, 1, mavlink.MAVLink_local_position_ned_message(0, *[math.nan] * 6))
            ] * 5
            checks: list = []
            first = len(sent)
            await _spray(_port(mock), frames, 2.0, link, checks)
            assert all(connected for connected, _ in checks)
            assert mock.flight_mode == "OFFBOARD"
            assert len(sent) > first
            for sp in sent:
                assert_safe(sp)
            # Once the replay stops, the telemetry is the vehicle's again.
            await link.wait_for(
                lambda t: t.state.is_finite() and abs(t.state.roll_rad) < 0.2,
                3.0,
                "fresh telemetry",
            )


async def test_foreign_heartbeats_do_not_mask_a_frozen_autopilot() -> None:
    """Another system's heartbeats while the autopilot is silent: the loss is still seen in time."""
    with running_mock("px4") as mock:
        async with connected_link(mock, healthy=False) as link:
            await link.wait_for(lambda t: t.message_age_s < 0.1, 5.0, "telemetry flowing")
            heartbeat = _frame(42, 1, mavlink.MAVLink_heartbeat_message(2, 12, 129, 0, 4, 3))
            start = time.monotonic()
            mock.freeze(3.0)
            checks: list = []
            spray = asyncio.create_task(_spray(_port(mock), [heartbeat], 2.0, link, checks))
            lost_at = await link.wait_link_state(False, timeout_s=3.0)
            await spray
            assert lost_at - start <= 1.5
            await link.wait_link_state(True, timeout_s=6.0)
