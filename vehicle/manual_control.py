"""MANUAL_CONTROL from a ground station: parse, check the sender, map to the daemon's stick axes.

Pure: no I/O, no clock. ``vehicle.ground_station`` brings the messages in from MAVSDK, and
``daemon.ground_stick`` turns them into the per-tick ``StickSample``.

The message (MAVLink common, id 69): ``target`` (system to be controlled, 0 = broadcast),
``x`` (forward +1000 / back -1000, the pitch stick), ``y`` (right +1000, the roll stick),
``z`` (the throttle), ``r`` (the yaw stick), ``buttons`` (bits 0-15, bit i = button i, 1 =
pressed) and the MAVLink 2 extensions ``buttons2`` (buttons 16-31), ``enabled_extensions``
(which of ``s``, ``t``, ``aux1..6`` carry data; not used here). ``INT16_MAX`` (32767) in an
axis says "this axis is invalid"; any other value outside [-1000, 1000] is malformed.

QGroundControl's conventions (``Joystick`` and ``Vehicle::sendJoystickDataThreadSafe``): every
axis is its calibrated stick in [-1, 1] times 1000; the pitch stick is sent forward-positive;
the yaw stick right-positive (PX4 and ArduPilot both read ``r`` > 0 as yaw right, whatever the
MAVLink comment says); and the throttle, in QGC's "full range" throttle mode, as
``(t + 1) / 2 * 1000``: 0..1000 with a centred spring stick at 500. PX4 reads ``z`` that way
(0..1000 to its throttle -1..1) and ArduCopter too (0..1000 to the throttle channel's range;
a message with negative ``z`` is ignored by ArduCopter altogether). So both autopilots' ``z``
is ``zero_to_1000`` (centre 500). ``symmetric`` (-1000..1000, centre 0: the MAVLink
definition's own range, sent by a ground station with negative thrust enabled, e.g. QGC's
"centre is zero" throttle mode on a vehicle that supports negative thrust) can be configured.
In QGC's "centre is zero" mode on a copter the lower half of the stick is sent as 0: no
descent at all, hence the README's "full range" setting.

Daemon stick order: (speed, yaw, climb) = (x, r, z), each in [-1, 1], speed forward-positive,
yaw right-positive, climb up-positive, as the USB path reads them after its inversion.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

AXIS_INVALID = 32767  # INT16_MAX: "this axis is invalid"
AXIS_FULL_SCALE = 1000
Z_RANGES = ("zero_to_1000", "symmetric")
MAV_COMP_ID_ANY = 0  # as the configured ground-station component: any component of its system


@dataclass(frozen=True)
class ManualControl:
    """One MANUAL_CONTROL as received: sender, target, the four axes (raw int16) and 32 buttons."""

    system_id: int
    component_id: int
    target_system: int
    x: int
    y: int
    z: int
    r: int
    buttons: int  # buttons | buttons2 << 16: bit i is button i

    def pressed(self, button: int) -> bool:
        """Whether button ``button`` (0-31; -1 = none) is pressed."""
        return 0 <= button < 32 and bool((self.buttons >> button) & 1)


class MalformedManualControl(ValueError):
    """A MANUAL_CONTROL whose fields are missing, not integers, or out of their ranges."""


def _int_field(fields: Mapping[str, Any], name: str, lo: int, hi: int, default: int | None) -> int:
    value = fields.get(name, default)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MalformedManualControl(f"MANUAL_CONTROL.{name}: {value!r} is not an integer")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise MalformedManualControl(f"MANUAL_CONTROL.{name}: {value!r} is not an integer")
    value = int(value)
    if not lo <= value <= hi:
        raise MalformedManualControl(f"MANUAL_CONTROL.{name}: {value} is outside [{lo}, {hi}]")
    return value


def _axis_field(fields: Mapping[str, Any], name: str) -> int:
    value = _int_field(fields, name, -32768, 32767, None)
    if value != AXIS_INVALID and abs(value) > AXIS_FULL_SCALE:
        raise MalformedManualControl(
            f"MANUAL_CONTROL.{name}: {value} is outside [-1000, 1000] and not {AXIS_INVALID} "
            f"(invalid axis)"
        )
    return value


def parse_manual_control(
    system_id: int, component_id: int, fields: Mapping[str, Any]
) -> ManualControl:
    """A MANUAL_CONTROL from its sender and decoded fields (MAVLink-direct's JSON object).

    ``buttons2`` is a MAVLink 2 extension: absent (a MAVLink 1 sender) it reads 0. Raises
    ``MalformedManualControl`` naming the field for a missing, non-integer or out-of-range value
    (an axis beyond +-1000 other than the invalid marker), so that nothing of it is flown.
    """
    return ManualControl(
        system_id=int(system_id),
        component_id=int(component_id),
        target_system=_int_field(fields, "target", 0, 255, None),
        x=_axis_field(fields, "x"),
        y=_axis_field(fields, "y"),
        z=_axis_field(fields, "z"),
        r=_axis_field(fields, "r"),
        buttons=_int_field(fields, "buttons", 0, 0xFFFF, None)
        | _int_field(fields, "buttons2", 0, 0xFFFF, 0) << 16,
    )


def _unit(value: int) -> float:
    return 0.0 if value == AXIS_INVALID else value / AXIS_FULL_SCALE


def throttle_to_climb(z: int, z_range: str) -> float:
    """The throttle axis as a climb stick in [-1, 1] (0 for an invalid axis)."""
    if z == AXIS_INVALID:
        return 0.0
    if z_range == "zero_to_1000":
        return min(1.0, max(-1.0, (z - 500) / 500.0))
    if z_range == "symmetric":
        return z / AXIS_FULL_SCALE
    raise ValueError(f"z_range {z_range!r} is not allowed; expected one of {', '.join(Z_RANGES)}")


def stick_axes(msg: ManualControl, z_range: str) -> tuple[float, float, float]:
    """(speed, yaw, climb) in [-1, 1] before shaping: x, r and the throttle; invalid axes read 0."""
    return (_unit(msg.x), _unit(msg.r), throttle_to_climb(msg.z, z_range))


def invalid_axes(msg: ManualControl) -> tuple[str, ...]:
    """The names of the axes the sender marked invalid (INT16_MAX)."""
    return tuple(n for n in ("x", "y", "z", "r") if getattr(msg, n) == AXIS_INVALID)


def z_range_for(autopilot: str, setting: str) -> str:
    """The throttle range to read: ``setting``, or for ``auto`` the autopilot's (both
    ``zero_to_1000``: PX4 and ArduCopter read QGroundControl's throttle as 0..1000)."""
    if setting in Z_RANGES:
        return setting
    if setting != "auto":
        raise ValueError(
            f"z_range {setting!r} is not allowed; expected auto or one of {', '.join(Z_RANGES)}"
        )
    return "zero_to_1000" if autopilot in ("px4", "ardupilot") else "symmetric"


@dataclass(frozen=True)
class GroundStation:
    """Which sender's MANUAL_CONTROL counts, and for which vehicle."""

    system_id: int = 255
    component_id: int = 190  # MAV_COMP_ID_MISSIONPLANNER: QGroundControl's; 0 = any component

    def verdict(self, msg: ManualControl, vehicle_system_id: int) -> str | None:
        """None when ``msg`` counts; else why not: ``foreign_sender`` or ``other_target``."""
        if msg.system_id != self.system_id or (
            self.component_id != MAV_COMP_ID_ANY and msg.component_id != self.component_id
        ):
            return "foreign_sender"
        if msg.target_system not in (0, vehicle_system_id):
            return "other_target"
        return None


def encode_fields(
    x: int, y: int, z: int, r: int, buttons: int, target_system: int
) -> dict[str, int]:
    """The MANUAL_CONTROL fields a QGroundControl-like sender puts on the wire (for the simulated
    ground station and tests): 32 buttons split into buttons and buttons2."""
    return {
        "target": int(target_system),
        "x": int(x),
        "y": int(y),
        "z": int(z),
        "r": int(r),
        "buttons": int(buttons) & 0xFFFF,
        "buttons2": (int(buttons) >> 16) & 0xFFFF,
    }


def qgc_axes(
    speed: float, yaw: float, climb: float, z_range: str = "zero_to_1000"
) -> tuple[int, int, int, int]:
    """(x, y, z, r) as QGroundControl sends a stick at (speed, yaw, climb) in [-1, 1], roll
    centred: each times 1000, truncated toward zero as its int16 cast does; the throttle in
    ``z_range``. Non-finite inputs are sent centred."""

    def scale(v: float) -> int:
        v = v if math.isfinite(v) else 0.0
        return int(min(1.0, max(-1.0, v)) * AXIS_FULL_SCALE)

    climb = climb if math.isfinite(climb) else 0.0
    climb = min(1.0, max(-1.0, climb))
    z = int((climb + 1.0) / 2.0 * AXIS_FULL_SCALE) if z_range == "zero_to_1000" else scale(climb)
    return scale(speed), 0, z, scale(yaw)
