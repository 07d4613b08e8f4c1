"""VehicleContext: the vehicle's state at a tick, handed to the engine as an argument.

``IntentEngine.observe_and_prepare(raw, selection, context)`` may read what no stick filter
sees: where the vehicle is, how fast it moves, where it points and how it turns. ``intent/``
stays pure: the state is never read from anywhere, the caller (the daemon's control path,
the sim runner, a replay) passes it in. ``None`` means "unknown" and the engine then behaves
exactly as without context.

The fields are plain floats (picklable, cheap to send to a worker process, no numpy on the
wire). ``from_state`` builds one from any object with the attributes of
``vehicle.state.VehicleState`` (duck-typed: ``intent`` does not import ``vehicle``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

Vector3 = tuple[float, float, float]


def _vector(name: str, value: Any) -> Vector3:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(
            f"context.{name}={value!r} is not allowed: expected 3 finite floats"
        ) from None
    if len(out) != 3 or not all(math.isfinite(v) for v in out):
        raise ValueError(f"context.{name}={value!r} is not allowed: expected 3 finite floats")
    return out  # type: ignore[return-value]


def _plain(value: Any) -> Any:
    """A numpy vector as Python floats (one ``tolist``), anything else as it is."""
    return value.tolist() if hasattr(value, "tolist") else value


@dataclass(frozen=True)
class VehicleContext:
    """Position [m, NED], velocity [m/s, NED], heading [rad] and body rates [rad/s, FRD]."""

    pos_ned_m: Vector3 = (0.0, 0.0, 0.0)
    vel_ned_m_s: Vector3 = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    body_rates_rad_s: Vector3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("pos_ned_m", "vel_ned_m_s", "body_rates_rad_s"):
            object.__setattr__(self, name, _vector(name, getattr(self, name)))
        yaw = float(self.yaw_rad)
        if not math.isfinite(yaw):
            raise ValueError(
                f"context.yaw_rad={self.yaw_rad!r} is not allowed: expected a finite float"
            )
        object.__setattr__(self, "yaw_rad", yaw)

    @classmethod
    def from_state(cls, state: Any) -> VehicleContext:
        """The context of a ``vehicle.state.VehicleState`` (or anything with its attributes)."""
        return cls(
            pos_ned_m=_plain(state.pos_ned_m),
            vel_ned_m_s=_plain(state.vel_ned_m_s),
            yaw_rad=state.yaw_rad,
            body_rates_rad_s=(state.roll_rate_rad_s, state.pitch_rate_rad_s, state.yaw_rate_rad_s),
        )

    def to_wire(self) -> tuple:
        """Plain nested tuples of floats (the worker pipe's format)."""
        return (self.pos_ned_m, self.vel_ned_m_s, self.yaw_rad, self.body_rates_rad_s)

    @classmethod
    def from_wire(cls, wire: tuple | None) -> VehicleContext | None:
        """The context ``to_wire`` encoded (None stays None)."""
        if wire is None:
            return None
        pos, vel, yaw, rates = wire
        return cls(pos, vel, yaw, rates)

    @property
    def speed_m_s(self) -> float:
        """Horizontal ground speed."""
        return math.hypot(self.vel_ned_m_s[0], self.vel_ned_m_s[1])
