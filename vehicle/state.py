"""Plain value types shared by every vehicle part: the vehicle's state and a body-rate setpoint.

Frames and units: NED world frame, FRD body frame, SI units and radians. Euler angles are
the aerospace ZYX sequence (yaw, then pitch, then roll), as MAVLink's ATTITUDE reports them.

Public API
----------
- ``VehicleState`` (frozen): ``roll_rad, pitch_rad, yaw_rad``, body rates
  ``roll_rate_rad_s, pitch_rate_rad_s, yaw_rate_rad_s`` (FRD), ``vel_body_m_s`` (3, FRD),
  ``vel_ned_m_s`` (3), ``pos_ned_m`` (3), ``timestamp_s``. Vectors are read-only float
  arrays. ``VehicleState.level_hover()`` is the default (level, at rest, at the origin);
  ``VehicleState.from_ned(...)`` fills ``vel_body_m_s`` from the NED velocity and attitude
  (what a telemetry reader has). ``is_finite()`` tells whether every field is finite.
- ``RateSetpoint`` (frozen): ``roll_rate_rad_s, pitch_rate_rad_s, yaw_rate_rad_s`` (FRD)
  and ``thrust`` in the autopilot's meaning (collective in [0, 1] for PX4, or ArduCopter's
  climb-rate demand where 0.5 holds altitude).
- ``rotation_body_to_ned(roll_rad, pitch_rad, yaw_rad)``: the 3x3 matrix taking FRD body
  vectors to NED; ``euler_to_quaternion`` / ``quaternion_to_euler`` between the ZYX angles and a
  (w, x, y, z) quaternion (MAVLink's order).

The vehicle's config tables (``QuadrotorParams``, ``SetpointConfig``, ``LinkConfig``, the mock's
config) are ``spec.Spec`` tables, checked once at construction like every table of the house.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

GRAVITY_M_S2 = 9.80665
"""Standard gravity, the value PX4 and ArduPilot use (CONSTANTS_ONE_G)."""


def rotation_body_to_ned(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rotation matrix of the ZYX Euler angles: ``v_ned = R @ v_body``."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """ZYX Euler angles to a (w, x, y, z) quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quaternion_to_euler(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """(w, x, y, z) quaternion to ZYX Euler angles."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def ned_to_body(
    roll_rad: float, pitch_rad: float, yaw_rad: float, north: float, east: float, down: float
) -> tuple[float, float, float]:
    """``R.T @ v`` for the NED vector ``v`` (``R = rotation_body_to_ned``) in scalar arithmetic.

    Each component is the in-order sum of three products of ``R``'s entries as
    ``rotation_body_to_ned`` forms them, which is what numpy's ``R.T @ v`` computes (no fused
    multiply-add; tested equal on random angles).
    """
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return (
        cy * cp * north + sy * cp * east + -sp * down,
        (cy * sp * sr - sy * cr) * north + (sy * sp * sr + cy * cr) * east + cp * sr * down,
        (cy * sp * cr + sy * sr) * north + (sy * sp * cr - cy * sr) * east + cp * cr * down,
    )


def _vector3(name: str, value: object) -> np.ndarray:
    """A read-only float copy of a 3-vector, or ValueError naming the field."""
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 elements, got shape {np.shape(value)}")
    arr.flags.writeable = False
    return arr


_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, eq=False)
class VehicleState:
    """The vehicle's attitude, body rates, velocity and position at one instant (NED/FRD, SI)."""

    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    roll_rate_rad_s: float = 0.0
    pitch_rate_rad_s: float = 0.0
    yaw_rate_rad_s: float = 0.0
    vel_body_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel_ned_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pos_ned_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    timestamp_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vel_body_m_s", "vel_ned_m_s", "pos_ned_m"):
            object.__setattr__(self, name, _vector3(name, getattr(self, name)))
        for name in (
            "roll_rad",
            "pitch_rad",
            "yaw_rad",
            "roll_rate_rad_s",
            "pitch_rate_rad_s",
            "yaw_rate_rad_s",
            "timestamp_s",
        ):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def level_hover(cls, pos_ned_m: object = _ZERO3, yaw_rad: float = 0.0) -> VehicleState:
        """Level, at rest, at ``pos_ned_m`` (the origin by default) facing ``yaw_rad``."""
        return cls(yaw_rad=yaw_rad, pos_ned_m=pos_ned_m)

    @classmethod
    def from_ned(
        cls,
        *,
        roll_rad: float,
        pitch_rad: float,
        yaw_rad: float,
        roll_rate_rad_s: float,
        pitch_rate_rad_s: float,
        yaw_rate_rad_s: float,
        vel_ned_m_s: object,
        pos_ned_m: object,
        timestamp_s: float,
    ) -> VehicleState:
        """Build a state from telemetry-style inputs; the body velocity is rotated from NED.

        The same state as ``cls(...)`` with ``vel_body_m_s = R.T @ vel_ned``, assembled
        directly: each vector is checked and copied once (not again by ``__post_init__``) and
        the rotation is scalar arithmetic (``ned_to_body``), since the link builds one per
        telemetry update on the control loop, where every small numpy call costs tens of µs
        on a cold cache.
        """
        vel_ned = _vector3("vel_ned_m_s", vel_ned_m_s)
        pos_ned = _vector3("pos_ned_m", pos_ned_m)
        vel_body = np.array(ned_to_body(roll_rad, pitch_rad, yaw_rad, *vel_ned.tolist()))
        vel_body.flags.writeable = False
        obj = object.__new__(cls)
        put = object.__setattr__
        put(obj, "roll_rad", float(roll_rad))
        put(obj, "pitch_rad", float(pitch_rad))
        put(obj, "yaw_rad", float(yaw_rad))
        put(obj, "roll_rate_rad_s", float(roll_rate_rad_s))
        put(obj, "pitch_rate_rad_s", float(pitch_rate_rad_s))
        put(obj, "yaw_rate_rad_s", float(yaw_rate_rad_s))
        put(obj, "vel_body_m_s", vel_body)
        put(obj, "vel_ned_m_s", vel_ned)
        put(obj, "pos_ned_m", pos_ned)
        put(obj, "timestamp_s", float(timestamp_s))
        return obj

    @classmethod
    def _trusted(
        cls,
        angles: tuple[float, float, float],
        rates: tuple[float, float, float],
        vel_body: tuple[float, float, float],
        vel_ned: tuple[float, float, float],
        pos_ned: tuple[float, float, float],
        timestamp_s: float,
    ) -> VehicleState:
        """Fast path for producers that already hold Python floats (the dynamics' hot loop)."""
        obj = object.__new__(cls)
        put = object.__setattr__
        put(obj, "roll_rad", angles[0])
        put(obj, "pitch_rad", angles[1])
        put(obj, "yaw_rad", angles[2])
        put(obj, "roll_rate_rad_s", rates[0])
        put(obj, "pitch_rate_rad_s", rates[1])
        put(obj, "yaw_rate_rad_s", rates[2])
        for name, values in (
            ("vel_body_m_s", vel_body),
            ("vel_ned_m_s", vel_ned),
            ("pos_ned_m", pos_ned),
        ):
            arr = np.array(values, dtype=float)
            arr.flags.writeable = False
            put(obj, name, arr)
        put(obj, "timestamp_s", timestamp_s)
        return obj

    def is_finite(self) -> bool:
        """True when every scalar and vector field is finite (no NaN or inf)."""
        return all(bool(np.all(np.isfinite(getattr(self, f.name)))) for f in fields(self))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, VehicleState):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    __hash__ = None  # type: ignore[assignment]  # holds arrays: compared by value, not hashed


@dataclass(frozen=True)
class RateSetpoint:
    """Body-rate and thrust setpoint (FRD, rad/s); ``thrust`` in the autopilot's own meaning."""

    roll_rate_rad_s: float = 0.0
    pitch_rate_rad_s: float = 0.0
    yaw_rate_rad_s: float = 0.0
    thrust: float = 0.0

    def is_finite(self) -> bool:
        """True when all four fields are finite."""
        return all(
            math.isfinite(v)
            for v in (self.roll_rate_rad_s, self.pitch_rate_rad_s, self.yaw_rate_rad_s, self.thrust)
        )

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(roll_rate_rad_s, pitch_rate_rad_s, yaw_rate_rad_s, thrust)``."""
        return (self.roll_rate_rad_s, self.pitch_rate_rad_s, self.yaw_rate_rad_s, self.thrust)
