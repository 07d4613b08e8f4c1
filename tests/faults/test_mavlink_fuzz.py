"""Fuzzing the MAVLink input: junk, truncated, corrupt, foreign and replayed frames to the link.

The PX4 mock flies in Offboard through the real ``VehicleLink`` (MAVSDK) while a second
socket sprays the link's UDP port: random bytes, truncated and bad-CRC frames whose payload
would be NaN, oversized datagrams, valid frames from foreign system ids (another vehicle,
a GCS), duplicated and out-of-order replays of the autopilot's own frames. What must be
ignored does not reach the telemetry; what cannot be told apart (the autopilot's own id)
may reach it, but the setpoints built from it stay finite and inside the envelope, the
setpoint stream keeps flowing, and the link stays up. Foreign heartbeats do not mask a
frozen autopilot.

Other components of the autopilot's own system (a gimbal, a camera, a companion
computer, compid 0) are told apart by their component id: on both mock flavours (through
the mock's radio, ``mock.inject``) a random mix of their plausible and non-finite ATTITUDE,
LOCAL_POSITION_NED, GLOBAL_POSITION_INT, EXTENDED_SYS_STATE and HEARTBEATs of every mode and
arming state never reaches the telemetry, is counted, and does not hide a frozen autopilot.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import random
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from daemon.control import control_step
from daemon.statemachine import Mode, State
from intent.config import EngineConfig
from intent.selector import Selector
from tests.support.mock_autopilot import connected_link, fly_to_hover, running_mock
from vehicle.setpoints import SetpointConfig, hover_setpoint
from vehicle.state import RateSetpoint

# on the real-time worker: its sprays (2000 datagrams a second into MAVSDK's threads) are more
# load than a real-time test beside them should get (a clean-clone run with them beside the
# real-time tests saw one loop stall of 1 s)
# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.faults, pytest.mark.integration, pytest.mark.load_tolerant]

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


async def _stream_setpoints(
    link, stop: asyncio.Event, safe: list[RateSetpoint], setpoints: SetpointConfig = SETPOINTS
) -> None:
    """The daemon's tick in miniature: telemetry -> control_step (raw, centred) -> link.send."""
    mode = Mode(State.OFFBOARD_RAW, offboard=True)
    while not stop.is_set():
        out = control_step(mode, (0.0, 0.0, 0.0), None, link.telemetry.state, SELECTOR, setpoints)
        safe.append(out.setpoint)
        await link.send(out.setpoint)
        await asyncio.sleep(TICK_S)


@contextlib.asynccontextmanager
async def offboard_flight(mock, setpoints: SetpointConfig = SETPOINTS):
    """Link connected, vehicle hovering in Offboard with a tick-rate setpoint stream running."""
    async with connected_link(mock) as link:
        await fly_to_hover(link, mock, altitude_m=2.0)
        await link.start_offboard(hover_setpoint(setpoints))
        stop = asyncio.Event()
        sent: list[RateSetpoint] = []
        task = asyncio.create_task(_stream_setpoints(link, stop, sent, setpoints))
        await link.wait_for(lambda t: t.flight_mode == "OFFBOARD", 5.0, "Offboard")
        try:
            yield link, sent
        finally:
            stop.set()
            await task


def assert_safe(sp: RateSetpoint, setpoints: SetpointConfig = SETPOINTS) -> None:
    """Finite and inside the envelope."""
    assert sp.is_finite()
    assert abs(sp.roll_rate_rad_s) <= setpoints.max_roll_rate_rad_s
    assert abs(sp.pitch_rate_rad_s) <= setpoints.max_pitch_rate_rad_s
    assert abs(sp.yaw_rate_rad_s) <= setpoints.max_yaw_rate_rad_s
    assert setpoints.thrust_min <= sp.thrust <= setpoints.thrust_max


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


SIBLING_COMPONENTS = (0, 100, 154, 191, 195, 250)  # broadcast, camera, gimbal, companions, ...


def sibling_frames(rng: random.Random, autopilot: str, n: int = 400) -> list[bytes]:
    """Valid frames from other components of the autopilot's system (id 1): random plausible
    and non-finite telemetry, heartbeats stating any mode (either autopilot's numbering) and
    arming state."""
    kind = mavlink.MAV_AUTOPILOT_PX4 if autopilot == "px4" else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    out = []
    for _ in range(n):
        compid = rng.choice(SIBLING_COMPONENTS)
        angle = rng.choice([rng.uniform(-0.8, 0.8), math.nan, math.inf])
        pick = rng.randrange(5)
        if pick == 0:
            custom = rng.choice(
                [rng.randrange(0, 28), (rng.randrange(1, 9) << 16) | (rng.randrange(0, 10) << 24)]
            )
            base = rng.choice([1, 129, 81, 209, 0])
            msg = mavlink.MAVLink_heartbeat_message(2, kind, base, custom, rng.randrange(0, 8), 3)
        elif pick == 1:
            msg = mavlink.MAVLink_attitude_message(0, angle, -angle, 2 * angle, angle, angle, angle)
        elif pick == 2:
            msg = mavlink.MAVLink_local_position_ned_message(
                0, 50 * angle, -30 * angle, -10.0, 5 * angle, 2.0, angle
            )
        elif pick == 3:
            msg = mavlink.MAVLink_global_position_int_message(
                0, 0, 0, 0, rng.randrange(-5000, 90000), 0, 0, 0, 0
            )
        else:
            msg = mavlink.MAVLink_extended_sys_state_message(0, rng.randrange(0, 5))
        out.append(_frame(1, compid, msg))
    return out


#: ArduCopter is flown as `teleopd sim --autopilot ardupilot` flies it (climb-rate thrust)
FLAVOUR_SETPOINTS = {
    "px4": SETPOINTS,
    "ardupilot": SetpointConfig(thrust_mode="climb_rate", hover_thrust=0.5),
}


async def _inject(mock, frames: list[bytes], seconds: float, link, checks: list) -> None:
    """Put the frames on the mock's radio round-robin for ``seconds``, sampling the link."""
    t_end = time.monotonic() + seconds
    i = 0
    while time.monotonic() < t_end:
        for _ in range(20):
            mock.inject(frames[i % len(frames)])
            i += 1
        checks.append((link.connected, link.telemetry, mock.state))
        await asyncio.sleep(0.01)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
async def test_sibling_components_of_the_autopilot_never_reach_the_telemetry(autopilot) -> None:
    """Any other component id of the autopilot's system: dropped and counted, whatever it says."""
    setpoints = FLAVOUR_SETPOINTS[autopilot]
    with running_mock(autopilot) as mock:
        async with offboard_flight(mock, setpoints) as (link, sent):
            frames = sibling_frames(random.Random(16), autopilot)
            checks: list = []
            await _inject(mock, frames, 2.0, link, checks)
            assert checks and all(connected for connected, _, _ in checks)
            for _, t, truth in checks:
                assert t.state.is_finite()
                assert abs(t.state.roll_rad - truth.roll_rad) < 0.1
                assert abs(t.state.pitch_rad - truth.pitch_rad) < 0.1
                assert float(np.linalg.norm(t.state.pos_ned_m - truth.pos_ned_m)) < 1.0
                assert t.flight_mode == "OFFBOARD" and t.armed and t.in_air
                assert abs(t.relative_altitude_m - 2.0) < 0.5
            senders = {int(k.split("/")[1].split()[0]) for k in link.source.dropped()}
            assert senders == set(SIBLING_COMPONENTS)
            assert link.source.dropped_total >= 0.5 * len(checks) * 20
            assert link.telemetry.foreign_messages_dropped == link.source.dropped_total
            assert len(sent) > 0.5 * 2.0 / TICK_S  # the stream kept flowing
            for sp in sent:
                assert_safe(sp, setpoints)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
async def test_sibling_heartbeats_and_telemetry_do_not_mask_a_frozen_autopilot(autopilot) -> None:
    """The autopilot frozen; a companion computer of its system keeps beating and streaming."""
    from vehicle.mock.foreign import ForeignComponent

    with running_mock(autopilot) as mock:
        async with connected_link(mock, healthy=False) as link:
            await link.wait_for(lambda t: t.message_age_s < 0.1, 5.0, "telemetry flowing")
            with ForeignComponent(mock, component_id=191, heartbeat_hz=10.0):
                await asyncio.sleep(0.5)
                start = time.monotonic()
                mock.freeze(3.0)
                lost_at = await link.wait_link_state(False, timeout_s=3.0)
                assert lost_at - start <= 1.5
                assert link.telemetry.message_age_s > link.config.message_timeout_s
                await link.wait_link_state(True, timeout_s=6.0)
