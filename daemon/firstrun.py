"""Messages that say what to do when a first flight does not start.

A new user's first failures are a stick that is not plugged in (or not the configured one),
a stick that is never centred, a link on which no autopilot answers, and a vehicle that will
not arm. Each helper here turns what the daemon saw into one message naming the thing and
what to check; ``arm_or_explain`` passes the autopilot's own STATUSTEXT reason through.
"""

from __future__ import annotations

import asyncio
import os
from collections.abc import Mapping, Sequence
from typing import Any

ARM_REASON_WAIT_S = 0.6  # the autopilot's STATUSTEXT follows its refusal within a few 100 ms


def no_joystick_message(device: int | str, seen: Sequence[Mapping[str, Any]]) -> str:
    """The configured stick is not there: say what SDL does see."""
    if not seen:
        found = "SDL sees no joystick at all: plug one in (is it in /dev/input? is the user in "
        found += "the input group, see systemd/99-teleopd-joystick.rules?)"
    else:
        found = "SDL sees: " + "; ".join(
            f"#{j['index']} {j['name']!r} (GUID {j['guid']}, {j['axes']} axes, "
            f"{j['buttons']} buttons)"
            for j in seen
        )
        found += " (set joystick.device to an index, the exact name or the GUID)"
    return f"no joystick matches joystick.device={device!r}. {found}"


def never_centred_message(stick: Sequence[float], tolerance: float) -> str:
    """The stick was seen but never centred, so the daemon will not use it."""
    names = ("speed", "yaw", "climb")
    off = [f"{n} {v:+.2f}" for n, v in zip(names, stick, strict=False) if abs(v) > tolerance]
    return (
        "the stick was never centred (control.centre_tolerance="
        f"{tolerance:g}; now {', '.join(off) or 'centred'}): let go of the sticks; if it still "
        "reads off-centre, calibrate it (`teleopd joysticks --calibrate`) or check the axis "
        "mapping (joystick.speed/yaw/climb.axis)"
    )


def link_failure_message(url: str, reason: str, timeout_s: float) -> str:
    """No autopilot on ``url``: name the port and what to check."""
    if url.startswith("serial://"):
        device, _, baud = url.removeprefix("serial://").rpartition(":")
        if not device:
            device, baud = baud, "?"
        if not os.path.exists(device):
            return (
                f"serial port {device} does not exist: is the autopilot's telemetry cable "
                "plugged in, and is this its name? (`ls /dev/serial/by-id/`; link.url)"
            )
        if not os.access(device, os.R_OK | os.W_OK):
            return (
                f"no permission to open serial port {device}: the service user must be in the "
                "dialout group (`usermod -aG dialout teleopd`)"
            )
        return (
            f"no autopilot answered on serial port {device} at {baud} baud within "
            f"{timeout_s:g} s{_unless_same(reason)}: check that the baud rate matches the "
            "autopilot's "
            "(PX4 SER_TELn_BAUD, ArduPilot SERIALn_BAUD) and that MAVLink runs on that port "
            "(PX4 MAV_n_CONFIG, ArduPilot SERIALn_PROTOCOL=2)"
        )
    if url.startswith(("udpin://", "udp://")):
        where = url.split("://", 1)[1]
        return (
            f"no autopilot heard on UDP {where} within {timeout_s:g} s{_unless_same(reason)}: "
            "check that "
            "the autopilot (or mavlink-router) sends MAVLink to this host and port (PX4 SITL "
            "sends to 14540; a networked PX4: MAV_n_REMOTE_PRT) and that no firewall drops it"
        )
    if url.startswith(("tcpout://", "tcp://", "udpout://")):
        where = url.split("://", 1)[1]
        return (
            f"no autopilot answered at {where} within {timeout_s:g} s{_unless_same(reason)}: "
            "check that "
            "the autopilot (ArduPilot SITL: port 5760) or its MAVLink router listens there"
        )
    return f"no autopilot on {url} within {timeout_s:g} s{_unless_same(reason)}"


def _unless_same(reason: str) -> str:
    """The link's own reason, unless it only says again that no autopilot came."""
    return "" if reason.startswith("no autopilot") else f" ({reason})"


async def arm_or_explain(link: Any, wait_s: float = ARM_REASON_WAIT_S) -> None:
    """Arm; on a refusal raise VehicleError with the autopilot's own reason (its STATUSTEXTs
    since the attempt), e.g. "Arming denied: Resolve system health failures first"."""
    from vehicle.link import VehicleError

    before = list(link.telemetry.status_texts)
    try:
        await link.arm()
    except VehicleError as exc:
        await asyncio.sleep(wait_s)
        said = [t for t in new_texts(before, list(link.telemetry.status_texts)) if t]
        because = f": the autopilot says {' / '.join(repr(t) for t in said)}" if said else ""
        raise VehicleError(f"the vehicle will not arm ({exc.reason}){because}") from exc


def new_texts(before: Sequence[str], after: Sequence[str]) -> list[str]:
    """The texts in ``after`` that came after ``before`` (the link keeps a bounded list, so
    the oldest may have dropped out of ``after``)."""
    for shift in range(len(before) + 1):
        overlap = len(before) - shift
        if list(before[shift:]) == list(after[:overlap]):
            return list(after[overlap:])
    return list(after)
