"""Forward arc (v, w, climb) plus the latest vehicle state -> a clamped body-rate + thrust setpoint.

The conversion is a pure function of its inputs (no clock, no hidden state), called once per
control tick; what its loops carry from one tick to the next (integrals, the held height, the
hover-thrust estimate) is a frozen ``LoopMemory`` that goes in with the call and comes back in
the result. Steps, in SI units and radians (NED world, FRD body):

1. Clamp the action to the envelope: ``|v| <= max_speed_m_s``, ``|w| <= max_yaw_rate_rad_s``,
   ``|climb| <= 1``.
2. Attitude references. Horizontal velocity is measured in the heading frame (the body frame
   levelled by the measured yaw). Forward: a speed loop with drag feed-forward and integral,
   ``a_fwd = speed_p_gain_1_s (v - v_fwd) + drag_ff_1_s v + I_fwd`` with
   ``I_fwd += speed_i_gain_1_s2 (v - v_fwd) dt``, held by the pitch
   ``theta_ref = -atan(a_fwd / g)`` (nose down to speed up). Sideways: the coordinated-turn
   centripetal demand plus side-slip damping and integral,
   ``a_lat = v w - lateral_speed_p_gain_1_s v_lat + I_lat``, held by the bank
   ``phi_ref = atan(a_lat / g)`` (so ``atan(v w / g)`` in a clean turn). Both references are
   limited to ``max_tilt_rad``; the integrals are clamped to ``speed_integral_max_m_s2`` and
   do not grow into a tilt limit that bites (anti-windup).
3. Body rates: an attitude P loop gives the Euler-rate demands
   ``phi_dot = attitude_p_gain_1_s (phi_ref - phi)``, ``theta_dot`` likewise, and the
   heading rate is ``w``; they are mapped to FRD body rates through the measured attitude
   (the yaw-rate feed-forward that keeps a banked vehicle turning level:
   ``p = phi_dot - sin(theta) w``, ``q = cos(phi) theta_dot + sin(phi) cos(theta) w``,
   ``r = -sin(phi) theta_dot + cos(phi) cos(theta) w``).
4. Thrust. The climb command is a climb rate ``climb * max_climb_rate_m_s``.
   ``thrust_mode = "collective"`` (PX4; ArduCopter with GUID_OPTIONS bit 3): a height hold on
   the held height (which follows the climb command, at most ``height_error_max_m`` from the
   vehicle) gives ``v_up_target = climb_rate + height_p_gain_1_s (height error)``; a
   vertical-speed loop with drag feed-forward and integral gives the upward acceleration
   ``a_up = climb_p_gain_1_s (v_up_target - v_up) + drag_ff_1_s climb_rate + I_z`` and
   ``thrust = hover (1 + a_up / g) / (cos(phi) cos(theta))`` (tilt compensation on the
   measured attitude, its divisor floored at ``cos(max_tilt_rad)^2``), with ``hover`` the
   online hover-thrust estimate (``hover_thrust`` until its first sample; see
   ``LoopMemory``). ``thrust_mode = "climb_rate"`` (ArduCopter's default reading of the
   field): the demand is sent as ``0.5 + climb_rate / (2 * climb_rate_up_max_m_s)`` going up
   (``..._down_...`` going down), as ArduCopter decodes ``(t - 0.5) * 2 * WPNAV_SPEED_UP/DN``;
   0.5 holds.
5. Clamp every output to the envelope (``clamp_setpoint``): rates to ``max_*_rate_rad_s``,
   thrust to ``[thrust_min, thrust_max]`` in collective mode and ``[0, 1]`` in climb-rate
   mode. Each limit that bites adds an event.

Non-finite input never reaches the output: a non-finite action is replaced by the zero action
(level and stop; event ``nonfinite_action``); a non-finite state value that the conversion
uses (roll, pitch, yaw, NED velocity) gives the hover setpoint (zero rates, hover thrust;
event ``nonfinite_state``). A non-finite position only drops the height hold.

Public API
----------
- ``SetpointConfig`` (frozen, validated at construction; ``from_mapping`` rejects unknown keys).
- ``arc_to_setpoint(action, state, cfg, memory=None, dt_s=0.0) -> SetpointResult(setpoint,
  events, memory)``; ``LoopMemory`` (frozen; a fresh one when offboard starts).
- ``hover_setpoint(cfg, memory=None)``, ``clamp_setpoint(setpoint, cfg) -> SetpointResult``.
- ``HoverThrustEstimator(cfg)``: optional online refinement of the hover thrust from telemetry.
- ``RateSetpoint`` is re-exported from ``vehicle.state``. Event names: the ``EVENT_*`` constants.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any, NamedTuple

from spec import Spec, bad_value, check_keys, validate_fields
from vehicle.state import (
    GRAVITY_M_S2,
    RateSetpoint,
    VehicleState,
)

__all__ = [
    "EVENT_NONFINITE_ACTION",
    "EVENT_NONFINITE_SETPOINT",
    "EVENT_NONFINITE_STATE",
    "EVENT_RATE_LIMIT",
    "EVENT_THRUST_LIMIT",
    "EVENT_TILT_LIMIT",
    "HoverThrustEstimator",
    "LoopMemory",
    "RateSetpoint",
    "SetpointConfig",
    "SetpointResult",
    "arc_to_setpoint",
    "clamp_setpoint",
    "fly_action",
    "hover_setpoint",
    "safe_setpoint",
]

EVENT_NONFINITE_ACTION = "nonfinite_action"
EVENT_NONFINITE_STATE = "nonfinite_state"
#: the output boundary found a non-finite setpoint and sent hover instead (``safe_setpoint``)
EVENT_NONFINITE_SETPOINT = "nonfinite_setpoint"
EVENT_TILT_LIMIT = "tilt_limit"
EVENT_RATE_LIMIT = "rate_limit"
EVENT_THRUST_LIMIT = "thrust_limit"

THRUST_MODES = ("collective", "climb_rate")

_CONFIG_RANGES: dict[str, Spec] = {
    "thrust_mode": Spec("choice", choices=THRUST_MODES),
    "hover_thrust": Spec(float, 0.05, 0.95),
    "thrust_min": Spec(float, 0.0, 1.0),
    "thrust_max": Spec(float, 0.0, 1.0),
    "max_roll_rate_rad_s": Spec(float, 0.05, 20.0),
    "max_pitch_rate_rad_s": Spec(float, 0.05, 20.0),
    "max_yaw_rate_rad_s": Spec(float, 0.05, 20.0),
    "max_tilt_rad": Spec(float, 0.01, 1.2),
    "max_speed_m_s": Spec(float, 0.0, 30.0),
    "max_climb_rate_m_s": Spec(float, 0.0, 10.0),
    "climb_rate_up_max_m_s": Spec(float, 0.1, 10.0),
    "climb_rate_down_max_m_s": Spec(float, 0.1, 10.0),
    "attitude_p_gain_1_s": Spec(float, 0.0, 50.0),
    "speed_p_gain_1_s": Spec(float, 0.0, 20.0),
    "lateral_speed_p_gain_1_s": Spec(float, 0.0, 20.0),
    "climb_p_gain_1_s": Spec(float, 0.0, 20.0),
    "drag_ff_1_s": Spec(float, 0.0, 10.0),
    "speed_i_gain_1_s2": Spec(float, 0.0, 20.0),
    "lateral_speed_i_gain_1_s2": Spec(float, 0.0, 20.0),
    "speed_integral_max_m_s2": Spec(float, 0.0, 10.0),
    "height_p_gain_1_s": Spec(float, 0.0, 10.0),
    "climb_i_gain_1_s2": Spec(float, 0.0, 20.0),
    "climb_integral_max_m_s2": Spec(float, 0.0, 10.0),
    "height_error_max_m": Spec(float, 0.0, 20.0),
    "hover_estimate_tau_s": Spec(float, 0.0, 60.0),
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
    #: 2/s each: on PX4 the estimate's velocity corrections, chased by a 1/s loop,
    #: doubled the side-slip; 2/s holds it as ArduCopter holds it, with margin for 0.08 s delay
    speed_p_gain_1_s: float = 2.0
    lateral_speed_p_gain_1_s: float = 2.0
    climb_p_gain_1_s: float = 2.0
    #: the default physics' (PX4 SIH) linear drag per kg; the integral makes up a mismatch
    drag_ff_1_s: float = 1.0
    speed_i_gain_1_s2: float = 1.0
    lateral_speed_i_gain_1_s2: float = 1.0
    speed_integral_max_m_s2: float = 3.0
    height_p_gain_1_s: float = 1.0
    climb_i_gain_1_s2: float = 1.0
    climb_integral_max_m_s2: float = 2.0
    height_error_max_m: float = 1.0
    hover_estimate_tau_s: float = 2.0

    def __post_init__(self) -> None:
        validate_fields(self, _CONFIG_RANGES, "setpoints.")
        if not self.thrust_min < self.hover_thrust < self.thrust_max:
            raise bad_value(
                "setpoints.hover_thrust",
                self.hover_thrust,
                f"a value strictly between setpoints.thrust_min ({self.thrust_min!r}) and "
                f"setpoints.thrust_max ({self.thrust_max!r})",
            )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> SetpointConfig:
        """Build from a config mapping; unknown keys and bad values raise ValueError."""
        check_keys(values, _CONFIG_RANGES, "setpoints.")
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
    #: what the next call needs (``arc_to_setpoint``); a fresh one elsewhere
    memory: LoopMemory = field(default_factory=lambda: LoopMemory())


def _clip(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


def hover_setpoint(cfg: SetpointConfig, memory: LoopMemory | None = None) -> RateSetpoint:
    """Zero body rates and the thrust that holds altitude: the hover thrust (the online estimate
    in ``memory`` when it has one, inside the thrust envelope) or the 0.5 climb demand."""
    if cfg.thrust_mode != "collective":
        return RateSetpoint(0.0, 0.0, 0.0, 0.5)
    thrust = memory.hover_thrust_or(cfg) if memory is not None else cfg.hover_thrust
    return RateSetpoint(0.0, 0.0, 0.0, _clip(thrust, cfg.thrust_min, cfg.thrust_max))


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


class LoopMemory(NamedTuple):
    """What the outer loops carry from one tick to the next: in with the call, out with the result.

    Immutable (a named tuple: built once per tick, so cheaper than a frozen dataclass).

    The conversion stays a pure function: the caller keeps the ``memory`` of the last result and
    hands it to the next call (a fresh ``LoopMemory()`` when offboard starts). NaN fields mean
    "not yet known" and are taken from the state or the config on first use.
    """

    #: forward and lateral speed-loop integrals (m/s^2 of demanded acceleration)
    speed_integral_m_s2: float = 0.0
    lateral_integral_m_s2: float = 0.0
    #: vertical-speed-loop integral (m/s^2; collective mode)
    climb_integral_m_s2: float = 0.0
    #: held height as NED down (m); follows the climb command, NaN until the first position
    height_ref_down_m: float = math.nan
    #: online hover-thrust estimate (NaN: ``cfg.hover_thrust``)
    hover_thrust: float = math.nan
    #: the collective thrust sent and the NED down velocity seen at the last tick (estimator)
    last_thrust: float = math.nan
    last_vel_down_m_s: float = math.nan
    #: samples folded into the hover estimate
    hover_samples: int = 0

    def hover_thrust_or(self, cfg: SetpointConfig) -> float:
        """The estimate, or the configured hover thrust before the first sample."""
        return self.hover_thrust if math.isfinite(self.hover_thrust) else cfg.hover_thrust


def _hover_sample(
    cfg: SetpointConfig,
    estimate: float,
    thrust: float,
    accel_down_m_s2: float,
    roll_rad: float,
    pitch_rad: float,
    dt_s: float,
    tau_s: float,
    max_accel_m_s2: float,
) -> float | None:
    """One step of the hover-thrust low-pass, or None when the sample is not usable.

    The implied hover thrust is ``thrust cos(phi) cos(theta) / (1 - a_down / g)`` (the thrust's
    vertical share against gravity and the measured vertical acceleration, as PX4's hover-thrust
    estimator models it); samples at large tilt or acceleration are skipped.
    """
    if not _finite(thrust, accel_down_m_s2, roll_rad, pitch_rad, dt_s) or dt_s <= 0.0:
        return None
    tilt = math.cos(roll_rad) * math.cos(pitch_rad)
    if abs(accel_down_m_s2) > max_accel_m_s2 or tilt < math.cos(cfg.max_tilt_rad):
        return None
    implied = thrust * tilt / (1.0 - accel_down_m_s2 / GRAVITY_M_S2)
    alpha = 1.0 - math.exp(-dt_s / tau_s)
    value = estimate + alpha * (implied - estimate)
    margin = min(0.01, 0.25 * (cfg.thrust_max - cfg.thrust_min))
    return _clip(value, cfg.thrust_min + margin, cfg.thrust_max - margin)


#: vertical acceleration (m/s^2) and vertical speed (m/s) above which a sample is not used
_HOVER_MAX_ACCEL_M_S2 = 2.0
_HOVER_MAX_VEL_DOWN_M_S = 0.5


def _integrate(
    integral: float, gain: float, error: float, dt_s: float, limit: float, blocked: int
) -> float:
    """Integral step with clamping and conditional integration (anti-windup).

    ``blocked`` is +1 (or -1) when the output already saturates upwards (downwards): the
    integral then only moves back from that side.
    """
    step = gain * error * dt_s
    if (blocked > 0 and step > 0.0) or (blocked < 0 and step < 0.0):
        step = 0.0
    return _clip(integral + step, -limit, limit)


def safe_setpoint(
    setpoint: RateSetpoint, cfg: SetpointConfig
) -> tuple[RateSetpoint, tuple[str, ...]]:
    """Belt and braces at the output boundary: finite and inside the envelope, or hover."""
    if not setpoint.is_finite():
        return hover_setpoint(cfg), (EVENT_NONFINITE_SETPOINT,)
    result = clamp_setpoint(setpoint, cfg)
    return result.setpoint, tuple(result.events)


def fly_action(
    action: Sequence[float],
    state: VehicleState,
    cfg: SetpointConfig,
    memory: LoopMemory | None = None,
    dt_s: float = 0.0,
) -> SetpointResult:
    """The pure step from a selected action to the setpoint flown: the arc's setpoint
    (``arc_to_setpoint``), then the output boundary's check (``safe_setpoint``). The service's
    tick (``daemon.control.control_step``) and the experiment runner both fly through it."""
    result = arc_to_setpoint(action, state, cfg, memory, dt_s)
    setpoint, events = safe_setpoint(result.setpoint, cfg)
    return SetpointResult(setpoint, tuple(result.events) + events, result.memory)


def arc_to_setpoint(
    action: Sequence[float],
    state: VehicleState,
    cfg: SetpointConfig,
    memory: LoopMemory | None = None,
    dt_s: float = 0.0,
) -> SetpointResult:
    """Convert a forward arc ``(v m/s, w rad/s, climb in [-1, 1])`` into a rate setpoint.

    ``memory`` is the previous result's ``memory`` (None: a fresh one) and ``dt_s`` the time
    since that call; with ``dt_s`` 0 nothing integrates (a one-off conversion). The result is
    always finite and inside ``cfg``'s envelope; see the module docstring for the control law
    and the events. The steps: read the action, the attitude references, the body rates, the
    thrust, the clamp, the next memory.
    """
    mem = memory if memory is not None else LoopMemory()
    dt_s = dt_s if (math.isfinite(dt_s) and dt_s > 0.0) else 0.0
    events: list[str] = []
    v, w, climb = _read_action(action, cfg, events)
    roll, pitch, yaw = state.roll_rad, state.pitch_rad, state.yaw_rad
    vn, ve, vd = state.vel_ned_m_s.tolist()  # one call, not three numpy scalars
    if not _finite(roll, pitch, yaw, vn, ve, vd):
        events.append(EVENT_NONFINITE_STATE)
        hold = mem._replace(last_thrust=math.nan, last_vel_down_m_s=math.nan)
        return SetpointResult(hover_setpoint(cfg, mem), tuple(events), hold)

    # horizontal velocity in the heading frame
    cy, sy = math.cos(yaw), math.sin(yaw)
    v_fwd = cy * vn + sy * ve
    v_lat = -sy * vn + cy * ve
    refs = _attitude_references(v, w, v_fwd, v_lat, mem, cfg, events)
    p, q, r = _body_rates(refs, w, roll, pitch, cfg)
    climb_rate = climb * cfg.max_climb_rate_m_s
    if cfg.thrust_mode == "collective":
        vertical = _collective_thrust(climb_rate, state, roll, pitch, vd, mem, cfg, dt_s)
    else:
        vertical = _climb_rate_thrust(climb_rate, mem, cfg)
    clamped = clamp_setpoint(RateSetpoint(p, q, r, vertical.thrust), cfg)
    new_memory = _next_memory(
        v - v_fwd, -v_lat, refs, vertical, clamped.setpoint, vd, mem, cfg, dt_s
    )
    return SetpointResult(clamped.setpoint, tuple(events) + clamped.events, new_memory)


def _read_action(
    action: Sequence[float], cfg: SetpointConfig, events: list[str]
) -> tuple[float, float, float]:
    """Step 1: ``(v, w, climb)`` as finite floats inside the envelope (zero for a bad action)."""
    try:
        v, w, climb = (float(action[0]), float(action[1]), float(action[2]))
    except (TypeError, ValueError, IndexError):
        v = w = climb = math.nan
    if not _finite(v, w, climb):
        events.append(EVENT_NONFINITE_ACTION)
        v = w = climb = 0.0
    return (
        _clip(v, -cfg.max_speed_m_s, cfg.max_speed_m_s),
        _clip(w, -cfg.max_yaw_rate_rad_s, cfg.max_yaw_rate_rad_s),
        _clip(climb, -1.0, 1.0),
    )


class _AttitudeRefs(NamedTuple):
    """Step 2's output: the tilt references and which integral a biting tilt limit blocks."""

    roll_ref_rad: float
    pitch_ref_rad: float
    fwd_blocked: int
    lat_blocked: int


def _attitude_references(
    v: float,
    w: float,
    v_fwd: float,
    v_lat: float,
    mem: LoopMemory,
    cfg: SetpointConfig,
    events: list[str],
) -> _AttitudeRefs:
    """Step 2: the speed loops' accelerations, held by pitch and bank, limited to the tilt."""
    a_fwd = cfg.speed_p_gain_1_s * (v - v_fwd) + cfg.drag_ff_1_s * v + mem.speed_integral_m_s2
    a_lat = v * w - cfg.lateral_speed_p_gain_1_s * v_lat + mem.lateral_integral_m_s2
    pitch_ref = -math.atan2(a_fwd, GRAVITY_M_S2)
    roll_ref = math.atan2(a_lat, GRAVITY_M_S2)
    tilt = cfg.max_tilt_rad
    fwd_blocked = lat_blocked = 0
    if abs(pitch_ref) > tilt or abs(roll_ref) > tilt:
        events.append(EVENT_TILT_LIMIT)
        fwd_blocked = (1 if a_fwd > 0 else -1) if abs(pitch_ref) > tilt else 0
        lat_blocked = (1 if a_lat > 0 else -1) if abs(roll_ref) > tilt else 0
        pitch_ref = _clip(pitch_ref, -tilt, tilt)
        roll_ref = _clip(roll_ref, -tilt, tilt)
    return _AttitudeRefs(roll_ref, pitch_ref, fwd_blocked, lat_blocked)


def _body_rates(
    refs: _AttitudeRefs, w: float, roll: float, pitch: float, cfg: SetpointConfig
) -> tuple[float, float, float]:
    """Step 3: attitude P loop, Euler rates mapped to FRD body rates (yaw-rate feed-forward)."""
    roll_dot = cfg.attitude_p_gain_1_s * _wrap_pi(refs.roll_ref_rad - roll)
    pitch_dot = cfg.attitude_p_gain_1_s * _wrap_pi(refs.pitch_ref_rad - pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return (roll_dot - sp * w, cr * pitch_dot + sr * cp * w, -sr * pitch_dot + cr * cp * w)


class _Vertical(NamedTuple):
    """Step 4's output: the thrust field and what the vertical loops carry to the next tick."""

    thrust: float
    hover_thrust: float
    hover_samples: int
    height_ref_down_m: float
    climb_integral_m_s2: float


def _climb_rate_thrust(climb_rate: float, mem: LoopMemory, cfg: SetpointConfig) -> _Vertical:
    """Step 4, climb-rate mode: ArduCopter's ``0.5 + climb_rate / (2 WPNAV_SPEED_UP|DN)``."""
    scale = cfg.climb_rate_up_max_m_s if climb_rate >= 0.0 else cfg.climb_rate_down_max_m_s
    return _Vertical(
        0.5 + climb_rate / (2.0 * scale),
        mem.hover_thrust_or(cfg),
        mem.hover_samples,
        mem.height_ref_down_m,
        mem.climb_integral_m_s2,
    )


def _collective_thrust(
    climb_rate: float,
    state: VehicleState,
    roll: float,
    pitch: float,
    vd: float,
    mem: LoopMemory,
    cfg: SetpointConfig,
    dt_s: float,
) -> _Vertical:
    """Step 4, collective mode: hover estimate, height hold, vertical-speed loop, tilt factor."""
    hover, hover_samples = mem.hover_thrust_or(cfg), mem.hover_samples
    if cfg.hover_estimate_tau_s > 0.0 and dt_s > 0.0 and abs(vd) < _HOVER_MAX_VEL_DOWN_M_S:
        sample = _hover_sample(
            cfg,
            hover,
            mem.last_thrust,
            (vd - mem.last_vel_down_m_s) / dt_s,
            roll,
            pitch,
            dt_s,
            cfg.hover_estimate_tau_s,
            _HOVER_MAX_ACCEL_M_S2,
        )
        if sample is not None:
            hover, hover_samples = sample, hover_samples + 1
    height_ref, up_speed_target = _height_hold(climb_rate, state, mem, cfg, dt_s)
    speed_error_up = up_speed_target + vd
    a_up = (
        cfg.climb_p_gain_1_s * speed_error_up
        + cfg.drag_ff_1_s * climb_rate
        + mem.climb_integral_m_s2
    )
    tilt_factor = max(math.cos(roll) * math.cos(pitch), math.cos(cfg.max_tilt_rad) ** 2)
    thrust = hover * (1.0 + a_up / GRAVITY_M_S2) / tilt_factor
    blocked = 1 if thrust > cfg.thrust_max else -1 if thrust < cfg.thrust_min else 0
    climb_integral = _integrate(
        mem.climb_integral_m_s2,
        cfg.climb_i_gain_1_s2,
        speed_error_up,
        dt_s,
        cfg.climb_integral_max_m_s2,
        blocked,
    )
    return _Vertical(thrust, hover, hover_samples, height_ref, climb_integral)


def _height_hold(
    climb_rate: float, state: VehicleState, mem: LoopMemory, cfg: SetpointConfig, dt_s: float
) -> tuple[float, float]:
    """The held height (NED down, following the climb command, near the vehicle) and the upward
    speed target; without a finite position only the climb command (and NaN for the height)."""
    down = float(state.pos_ned_m[2])
    if not math.isfinite(down):
        return math.nan, climb_rate
    height_ref = mem.height_ref_down_m if math.isfinite(mem.height_ref_down_m) else down
    height_ref -= climb_rate * dt_s
    height_ref = _clip(height_ref, down - cfg.height_error_max_m, down + cfg.height_error_max_m)
    return height_ref, climb_rate + cfg.height_p_gain_1_s * (down - height_ref)


def _next_memory(
    fwd_error_m_s: float,
    lat_error_m_s: float,
    refs: _AttitudeRefs,
    vertical: _Vertical,
    sent: RateSetpoint,
    vd: float,
    mem: LoopMemory,
    cfg: SetpointConfig,
    dt_s: float,
) -> LoopMemory:
    """Step 6: the speed integrals stepped (anti-windup) and what the vertical loops carry."""
    limit = cfg.speed_integral_max_m_s2
    return LoopMemory(
        speed_integral_m_s2=_integrate(
            mem.speed_integral_m_s2,
            cfg.speed_i_gain_1_s2,
            fwd_error_m_s,
            dt_s,
            limit,
            refs.fwd_blocked,
        ),
        lateral_integral_m_s2=_integrate(
            mem.lateral_integral_m_s2,
            cfg.lateral_speed_i_gain_1_s2,
            lat_error_m_s,
            dt_s,
            limit,
            refs.lat_blocked,
        ),
        climb_integral_m_s2=vertical.climb_integral_m_s2,
        height_ref_down_m=vertical.height_ref_down_m,
        hover_thrust=vertical.hover_thrust if cfg.thrust_mode == "collective" else math.nan,
        last_thrust=sent.thrust,
        last_vel_down_m_s=vd,
        hover_samples=vertical.hover_samples,
    )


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
        value = _hover_sample(
            self._cfg,
            self.hover_thrust,
            thrust,
            accel_down_m_s2,
            roll_rad,
            pitch_rad,
            dt_s,
            self._tau,
            self._max_accel,
        )
        if value is not None:
            self.hover_thrust = value
            self.samples_used += 1
        return self.hover_thrust

    def config(self) -> SetpointConfig:
        """``cfg`` with ``hover_thrust`` replaced by the current estimate."""
        return replace(self._cfg, hover_thrust=self.hover_thrust)
