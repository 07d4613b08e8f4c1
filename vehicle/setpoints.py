"""Forward arc (v, w, climb) plus the latest vehicle state -> a clamped body-rate + thrust setpoint.

The conversion is a pure function of its inputs (no state, no clock), called once per control
tick. Steps, in SI units and radians (NED world, FRD body):

1. Clamp the action to the envelope: ``|v| <= max_speed_m_s``, ``|w| <= max_yaw_rate_rad_s``,
   ``|climb| <= 1``.
2. Attitude references. Horizontal velocity is measured in the heading frame (the body frame
   levelled by the measured yaw). Forward: a speed loop with drag feed-forward,
   ``a_fwd = speed_p_gain_1_s (v - v_fwd) + drag_ff_1_s v``, held by the pitch
   ``theta_ref = -atan(a_fwd / g)`` (nose down to speed up). Sideways: the coordinated-turn
   centripetal demand plus side-slip damping, ``a_lat = v w - lateral_speed_p_gain_1_s v_lat``,
   held by the bank ``phi_ref = atan(a_lat / g)`` (so ``atan(v w / g)`` in a clean turn).
   Both references are limited to ``max_tilt_rad``.
3. Body rates: an attitude P loop gives the Euler-rate demands
   ``phi_dot = attitude_p_gain_1_s (phi_ref - phi)``, ``theta_dot`` likewise, and the
   heading rate is ``w``; they are mapped to FRD body rates through the measured attitude
   (the yaw-rate feed-forward that keeps a banked vehicle turning level:
   ``p = phi_dot - sin(theta) w``, ``q = cos(phi) theta_dot + sin(phi) cos(theta) w``,
   ``r = -sin(phi) theta_dot + cos(phi) cos(theta) w``).
4. Thrust. The climb command is a climb rate ``climb * max_climb_rate_m_s``.
   ``thrust_mode = "collective"`` (PX4; ArduCopter with GUID_OPTIONS bit 3): a vertical-speed
   loop with drag feed-forward gives the upward acceleration
   ``a_up = climb_p_gain_1_s (climb_rate - (-v_down)) + drag_ff_1_s climb_rate`` and
   ``thrust = hover_thrust (1 + a_up / g) / (cos(phi) cos(theta))`` (tilt compensation on the
   measured attitude, its divisor floored at ``cos(max_tilt_rad)^2``).
   ``thrust_mode = "climb_rate"`` (ArduCopter's default reading of the field): the demand is
   sent as ``0.5 + climb_rate / (2 * climb_rate_up_max_m_s)`` going up (``..._down_...``
   going down), as ArduCopter decodes ``(t - 0.5) * 2 * WPNAV_SPEED_UP/DN``; 0.5 holds.
5. Clamp every output to the envelope (``clamp_setpoint``): rates to ``max_*_rate_rad_s``,
   thrust to ``[thrust_min, thrust_max]`` in collective mode and ``[0, 1]`` in climb-rate
   mode. Each limit that bites adds an event.

Non-finite input never reaches the output: a non-finite action is replaced by the zero action
(level and stop; event ``nonfinite_action``); a non-finite state value that the conversion
uses (roll, pitch, yaw, NED velocity) gives ``hover_setpoint(cfg)`` (zero rates, hover
thrust; event ``nonfinite_state``). Unused fields (position, rates) may be non-finite.

Public API
----------
- ``SetpointConfig`` (frozen, validated at construction; ``from_mapping`` rejects unknown keys).
- ``arc_to_setpoint(action, state, cfg) -> SetpointResult(setpoint, events)``.
- ``hover_setpoint(cfg)``, ``clamp_setpoint(setpoint, cfg) -> SetpointResult``.
- ``HoverThrustEstimator(cfg)``: optional online refinement of the hover thrust from telemetry.
- ``RateSetpoint`` is re-exported from ``vehicle.state``. Event names: the ``EVENT_*`` constants.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from vehicle.state import (
    GRAVITY_M_S2,
    Range,
    RateSetpoint,
    VehicleState,
    check_mapping_keys,
    validate_fields,
)

__all__ = [
    "EVENT_NONFINITE_ACTION",
    "EVENT_NONFINITE_STATE",
    "EVENT_RATE_LIMIT",
    "EVENT_THRUST_LIMIT",
    "EVENT_TILT_LIMIT",
    "HoverThrustEstimator",
    "RateSetpoint",
    "SetpointConfig",
    "SetpointResult",
    "arc_to_setpoint",
    "clamp_setpoint",
    "hover_setpoint",
]

EVENT_NONFINITE_ACTION = "nonfinite_action"
EVENT_NONFINITE_STATE = "nonfinite_state"
EVENT_TILT_LIMIT = "tilt_limit"
EVENT_RATE_LIMIT = "rate_limit"
EVENT_THRUST_LIMIT = "thrust_limit"

THRUST_MODES = ("collective", "climb_rate")

_CONFIG_RANGES: dict[str, Range] = {
    "thrust_mode": Range(choices=THRUST_MODES),
    "hover_thrust": Range(0.05, 0.95),
    "thrust_min": Range(0.0, 1.0),
    "thrust_max": Range(0.0, 1.0),
    "max_roll_rate_rad_s": Range(0.05, 20.0),
    "max_pitch_rate_rad_s": Range(0.05, 20.0),
    "max_yaw_rate_rad_s": Range(0.05, 20.0),
    "max_tilt_rad": Range(0.01, 1.2),
    "max_speed_m_s": Range(0.0, 30.0),
    "max_climb_rate_m_s": Range(0.0, 10.0),
    "climb_rate_up_max_m_s": Range(0.1, 10.0),
    "climb_rate_down_max_m_s": Range(0.1, 10.0),
    "attitude_p_gain_1_s": Range(0.0, 50.0),
    "speed_p_gain_1_s": Range(0.0, 20.0),
    "lateral_speed_p_gain_1_s": Range(0.0, 20.0),
    "climb_p_gain_1_s": Range(0.0, 20.0),
    "drag_ff_1_s": Range(0.0, 10.0),
}


@dataclass(frozen=True)
class SetpointConfig:
    """Gains and envelope of the arc -> setpoint conversion (SI, radians); validated once."""

    thrust_mode: str = "collective"
    hover_thrust: float = 0.49
    thrust_min: float = 0.1
    thrust_max: float = 0.9
    max_roll_rate_rad_s: float = 3.0
    max_pitch_rate_rad_s: float = 3.0
    max_yaw_rate_rad_s: float = 2.5
    max_tilt_rad: float = math.radians(35.0)
    max_speed_m_s: float = 5.0
    max_climb_rate_m_s: float = 1.0
    climb_rate_up_max_m_s: float = 2.5
    climb_rate_down_max_m_s: float = 1.5
    attitude_p_gain_1_s: float = 5.0
    speed_p_gain_1_s: float = 1.0
    lateral_speed_p_gain_1_s: float = 1.0
    climb_p_gain_1_s: float = 2.0
    drag_ff_1_s: float = 0.2

    def __post_init__(self) -> None:
        validate_fields(self, _CONFIG_RANGES, "setpoints.")
        if not self.thrust_min < self.hover_thrust < self.thrust_max:
            raise ValueError(
                f"setpoints.hover_thrust={self.hover_thrust!r} is not allowed: expected a value "
                f"strictly between thrust_min={self.thrust_min!r} and thrust_max="
                f"{self.thrust_max!r}"
            )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SetpointConfig:
        """Build from a config mapping; unknown keys and bad values raise ValueError."""
        check_mapping_keys(values, _CONFIG_RANGES, "setpoints.")
        return cls(**dict(values))

    def as_dict(self) -> dict[str, Any]:
        """Plain mapping of every field (round-trips through ``from_mapping``)."""
        return asdict(self)

    @property
    def thrust_bounds(self) -> tuple[float, float]:
        """The thrust field's envelope in this mode: [thrust_min, thrust_max] or [0, 1]."""
        if self.thrust_mode == "collective":
            return (self.thrust_min, self.thrust_max)
        return (0.0, 1.0)


@dataclass(frozen=True)
class SetpointResult:
    """A setpoint that is finite and inside the envelope, and what had to be done to get it."""

    setpoint: RateSetpoint
    events: tuple[str, ...] = ()


def _clip(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


def hover_setpoint(cfg: SetpointConfig) -> RateSetpoint:
    """Zero body rates and the thrust that holds altitude (hover thrust, or 0.5 climb demand)."""
    thrust = cfg.hover_thrust if cfg.thrust_mode == "collective" else 0.5
    return RateSetpoint(0.0, 0.0, 0.0, thrust)


def clamp_setpoint(setpoint: RateSetpoint, cfg: SetpointConfig) -> SetpointResult:
    """Clamp each field to the envelope; a non-finite field makes the whole result hover."""
    if not setpoint.is_finite():
        return SetpointResult(hover_setpoint(cfg), (EVENT_NONFINITE_ACTION,))
    events: list[str] = []
    p = _clip(setpoint.roll_rate_rad_s, -cfg.max_roll_rate_rad_s, cfg.max_roll_rate_rad_s)
    q = _clip(setpoint.pitch_rate_rad_s, -cfg.max_pitch_rate_rad_s, cfg.max_pitch_rate_rad_s)
    r = _clip(setpoint.yaw_rate_rad_s, -cfg.max_yaw_rate_rad_s, cfg.max_yaw_rate_rad_s)
    if (p, q, r) != (setpoint.roll_rate_rad_s, setpoint.pitch_rate_rad_s, setpoint.yaw_rate_rad_s):
        events.append(EVENT_RATE_LIMIT)
    lo, hi = cfg.thrust_bounds
    thrust = _clip(setpoint.thrust, lo, hi)
    if thrust != setpoint.thrust:
        events.append(EVENT_THRUST_LIMIT)
    return SetpointResult(RateSetpoint(p, q, r, thrust), tuple(events))


def _wrap_pi(angle_rad: float) -> float:
    """Wrap to [-pi, pi), so an attitude error always takes the short way round."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def arc_to_setpoint(
    action: Sequence[float], state: VehicleState, cfg: SetpointConfig
) -> SetpointResult:
    """Convert a forward arc ``(v m/s, w rad/s, climb in [-1, 1])`` into a rate setpoint.

    The result is always finite and inside ``cfg``'s envelope; see the module docstring for
    the control law and the events.
    """
    events: list[str] = []
    try:
        v, w, climb = (float(action[0]), float(action[1]), float(action[2]))
    except (TypeError, ValueError, IndexError):
        v = w = climb = math.nan
    if not _finite(v, w, climb):
        events.append(EVENT_NONFINITE_ACTION)
        v = w = climb = 0.0
    roll, pitch, yaw = state.roll_rad, state.pitch_rad, state.yaw_rad
    vn, ve, vd = (float(x) for x in state.vel_ned_m_s)
    if not _finite(roll, pitch, yaw, vn, ve, vd):
        events.append(EVENT_NONFINITE_STATE)
        return SetpointResult(hover_setpoint(cfg), tuple(events))

    v = _clip(v, -cfg.max_speed_m_s, cfg.max_speed_m_s)
    w = _clip(w, -cfg.max_yaw_rate_rad_s, cfg.max_yaw_rate_rad_s)
    climb = _clip(climb, -1.0, 1.0)

    # horizontal velocity in the heading frame
    cy, sy = math.cos(yaw), math.sin(yaw)
    v_fwd = cy * vn + sy * ve
    v_lat = -sy * vn + cy * ve

    a_fwd = cfg.speed_p_gain_1_s * (v - v_fwd) + cfg.drag_ff_1_s * v
    a_lat = v * w - cfg.lateral_speed_p_gain_1_s * v_lat
    pitch_ref = -math.atan2(a_fwd, GRAVITY_M_S2)
    roll_ref = math.atan2(a_lat, GRAVITY_M_S2)
    tilt = cfg.max_tilt_rad
    if abs(pitch_ref) > tilt or abs(roll_ref) > tilt:
        events.append(EVENT_TILT_LIMIT)
        pitch_ref = _clip(pitch_ref, -tilt, tilt)
        roll_ref = _clip(roll_ref, -tilt, tilt)

    roll_dot = cfg.attitude_p_gain_1_s * _wrap_pi(roll_ref - roll)
    pitch_dot = cfg.attitude_p_gain_1_s * _wrap_pi(pitch_ref - pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    p = roll_dot - sp * w
    q = cr * pitch_dot + sr * cp * w
    r = -sr * pitch_dot + cr * cp * w

    climb_rate = climb * cfg.max_climb_rate_m_s
    if cfg.thrust_mode == "collective":
        a_up = cfg.climb_p_gain_1_s * (climb_rate + vd) + cfg.drag_ff_1_s * climb_rate
        tilt_factor = max(cr * cp, math.cos(tilt) ** 2)
        thrust = cfg.hover_thrust * (1.0 + a_up / GRAVITY_M_S2) / tilt_factor
    else:
        scale = cfg.climb_rate_up_max_m_s if climb_rate >= 0.0 else cfg.climb_rate_down_max_m_s
        thrust = 0.5 + climb_rate / (2.0 * scale)

    clamped = clamp_setpoint(RateSetpoint(p, q, r, thrust), cfg)
    return SetpointResult(clamped.setpoint, tuple(events) + clamped.events)


class HoverThrustEstimator:
    """Refines the hover thrust online from telemetry (collective mode), as PX4's estimator does.

    Each ``update`` takes the thrust that was applied, the vertical acceleration that followed
    (from successive NED velocities: ``(vd_now - vd_before) / dt_s``) and the attitude, and
    low-pass filters the implied hover thrust ``thrust cos(phi) cos(theta) / (1 - a_down / g)``
    with time constant ``time_constant_s``. Samples at large tilt or acceleration are skipped.
    ``config()`` returns ``cfg`` with the refined ``hover_thrust``.
    """

    def __init__(
        self,
        cfg: SetpointConfig,
        time_constant_s: float = 2.0,
        max_accel_m_s2: float = 2.0,
    ) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0.0):
            raise ValueError(f"time_constant_s={time_constant_s!r}: expected a finite number > 0")
        if not (math.isfinite(max_accel_m_s2) and max_accel_m_s2 > 0.0):
            raise ValueError(f"max_accel_m_s2={max_accel_m_s2!r}: expected a finite number > 0")
        self._cfg = cfg
        self._tau = time_constant_s
        self._max_accel = max_accel_m_s2
        self.hover_thrust = cfg.hover_thrust
        self.samples_used = 0

    def update(
        self, thrust: float, accel_down_m_s2: float, roll_rad: float, pitch_rad: float, dt_s: float
    ) -> float:
        """Fold in one telemetry sample; returns the current estimate (unchanged if skipped)."""
        if not _finite(thrust, accel_down_m_s2, roll_rad, pitch_rad, dt_s) or dt_s <= 0.0:
            return self.hover_thrust
        tilt = math.cos(roll_rad) * math.cos(pitch_rad)
        if abs(accel_down_m_s2) > self._max_accel or tilt < math.cos(self._cfg.max_tilt_rad):
            return self.hover_thrust
        implied = thrust * tilt / (1.0 - accel_down_m_s2 / GRAVITY_M_S2)
        alpha = 1.0 - math.exp(-dt_s / self._tau)
        estimate = self.hover_thrust + alpha * (implied - self.hover_thrust)
        margin = min(0.01, 0.25 * (self._cfg.thrust_max - self._cfg.thrust_min))
        self.hover_thrust = _clip(
            estimate, self._cfg.thrust_min + margin, self._cfg.thrust_max - margin
        )
        self.samples_used += 1
        return self.hover_thrust

    def config(self) -> SetpointConfig:
        """``cfg`` with ``hover_thrust`` replaced by the current estimate."""
        return replace(self._cfg, hover_thrust=self.hover_thrust)
