"""Quadrotor flight dynamics behind a body-rate autopilot: enough physics to make the loop honest.

Model (NED world, FRD body, SI):

- The autopilot's rate controller is a first-order lag per axis after a transport delay:
  ``d omega/dt = (omega_cmd(t - delay) - omega) / tau_axis``; commands are clamped to the
  rate envelope. The collective thrust follows its command with the motor lag
  ``thrust_time_constant_s``; the force is ``thrust * max_thrust_n`` along body -z.
- Translation: gravity, the thrust force, linear drag ``-drag_n_per_m_s * v`` on every axis
  (as PX4's SIH applies ``SIH_KDV``).
- Attitude is a unit quaternion (body -> NED), advanced by the exact rotation of the body
  rate over each step and renormalised.
- Ground contact: the vehicle cannot sink below z = 0 (NED). Resting on the ground it is
  ``landed``: level (yaw kept), at rest; it lifts off when the thrust beats its weight.
- Disarmed, the motors stop (zero thrust, zero rate command).
- Fixed step: at most ``1 / physics_hz`` (>= 200 Hz); ``step(setpoint, dt_s)`` sub-steps a
  larger ``dt_s`` evenly. The setpoint is held over ``dt_s``. A non-finite setpoint is
  ignored (the last valid command stays, as PX4 drops it) and counted.

Calibration (PX4 v1.16 SIH quad, ``shared/data/px4-sitl/px4-1.16-sih-offboard-rates-
telemetry.json``, 20 Hz MAVSDK samples): least squares of the delayed first-order lag with
unit gain, one shared delay, on the roll steps (+20/-20 deg/s, t = 3.0-4.0 s) and the yaw
step (30 deg/s for 2 s, t = 5.0-7.0 s), residuals weighted by the pre-step noise
(roll 4.7 deg/s, yaw 1.0 deg/s). Delay 0.08 s (range 0.06-0.09 s fits about as well; the
20 Hz sampling limits it), yaw tau 0.37 s, roll tau 0.023 s (below the sampling
resolution: only "fast" is identified; pitch takes the roll value by symmetry). A free gain
fits 0.98-1.07, so unit gain is kept. The model then reaches 19 deg/s of a 20 deg/s roll
step 0.15 s after the command and 90 % of a 30 deg/s yaw step (27 deg/s) after 0.93 s
(the capture: 25 deg/s at 0.6 s, 27 deg/s first at 0.92 s). Hover thrust: the capture's
offboard thrust averages 0.488; a regression of the vertical acceleration on
``thrust * cos(roll) cos(pitch)`` gives max thrust / mass = 20.0 m/s^2, i.e. hover thrust
0.489; SIH's own figures (1 kg, 4 x 5 N) give 0.490. Not fitted but SIH's defaults:
drag 0.2 N/(m/s) (``SIH_KDV``), motor lag 0.05 s (``SIH_T_TAU``); rate envelope PX4's
``MC_ROLLRATE_MAX``/``MC_PITCHRATE_MAX`` 220 deg/s and ``MC_YAWRATE_MAX`` 200 deg/s.

ArduCopter preset (``QuadrotorParams.arducopter_sitl()``; ArduCopter 4.7-dev SITL capture,
``shared/data/ardupilot-sitl/``, ATTITUDE at 19 Hz against the SET_ATTITUDE_TARGET stream,
GLOBAL_POSITION_INT at 10 Hz): per-axis free fits give delays of 0.02-0.04 s (roll, pitch)
and 0.16 s (yaw, which ArduCopter shapes); with the one shared delay fixed at 0.03 s the
lags are roll 0.010 s, pitch 0.003 s (both below the sampling resolution; 0.01 s is used)
and yaw 0.19 s (the 20 and 30 deg/s yaw steps), free gains 0.98-1.04 (unit gain kept).
The raw-throttle segment (GUID_OPTIONS 8: 0.372, 0.452, 0.322) fits hover thrust 0.358
(the vehicle climbed slowly at its MOT_THST_HOVER 0.372) and linear drag 0.49 (m/s^2)/(m/s);
the SITL mass is not in the capture, so the preset is per 1 kg.

Public API
----------
- ``QuadrotorParams`` (frozen, validated; ``from_mapping``; presets ``px4_sih()`` = the
  defaults and ``arducopter_sitl()``) and its ``hover_thrust``.
- ``Quadrotor(params)``: ``step(setpoint, dt_s)``, ``state -> VehicleState``,
  ``reset(pos_ned_m=(0, 0, 0), yaw_rad=0, vel_ned_m_s=(0, 0, 0), armed=None)`` (armed and
  hovering when started in the air, disarmed when on the ground unless told), ``arm()``,
  ``disarm()``, ``armed`` (settable), ``landed``, ``time_s``, ``quaternion_wxyz``,
  ``specific_force_body_m_s2`` (what an accelerometer reads), ``thrust_actual``,
  ``rejected_setpoints``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vehicle.state import (
    GRAVITY_M_S2,
    Range,
    RateSetpoint,
    VehicleState,
    check_mapping_keys,
    validate_fields,
)

_PARAM_RANGES: dict[str, Range] = {
    "mass_kg": Range(0.05, 100.0),
    "max_thrust_n": Range(0.1, 5000.0),
    "drag_n_per_m_s": Range(0.0, 100.0),
    "roll_rate_tau_s": Range(0.001, 5.0),
    "pitch_rate_tau_s": Range(0.001, 5.0),
    "yaw_rate_tau_s": Range(0.001, 5.0),
    "rate_delay_s": Range(0.0, 1.0),
    "thrust_time_constant_s": Range(0.0, 2.0),
    "max_roll_rate_rad_s": Range(0.1, 50.0),
    "max_pitch_rate_rad_s": Range(0.1, 50.0),
    "max_yaw_rate_rad_s": Range(0.1, 50.0),
    "physics_hz": Range(200.0, 10000.0),
}


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical and rate-loop parameters; defaults calibrated to the PX4 SIH capture."""

    mass_kg: float = 1.0
    max_thrust_n: float = 20.0
    drag_n_per_m_s: float = 0.2
    roll_rate_tau_s: float = 0.023
    pitch_rate_tau_s: float = 0.023
    yaw_rate_tau_s: float = 0.37
    rate_delay_s: float = 0.08
    thrust_time_constant_s: float = 0.05
    max_roll_rate_rad_s: float = math.radians(220.0)
    max_pitch_rate_rad_s: float = math.radians(220.0)
    max_yaw_rate_rad_s: float = math.radians(200.0)
    physics_hz: float = 250.0

    def __post_init__(self) -> None:
        validate_fields(self, _PARAM_RANGES, "dynamics.")
        if self.max_thrust_n <= self.mass_kg * GRAVITY_M_S2:
            raise ValueError(
                f"dynamics.max_thrust_n={self.max_thrust_n!r} is not allowed: expected more "
                f"than the weight mass_kg * g = {self.mass_kg * GRAVITY_M_S2:g} N"
            )

    @classmethod
    def px4_sih(cls) -> QuadrotorParams:
        """The PX4 v1.16 SIH quad of the capture (the defaults)."""
        return cls()

    @classmethod
    def arducopter_sitl(cls) -> QuadrotorParams:
        """ArduCopter SITL ``--model quad`` as its capture shows it (see the module docstring)."""
        hover_thrust = 0.358
        return cls(
            mass_kg=1.0,
            max_thrust_n=1.0 * GRAVITY_M_S2 / hover_thrust,
            drag_n_per_m_s=0.49,
            roll_rate_tau_s=0.01,
            pitch_rate_tau_s=0.01,
            yaw_rate_tau_s=0.19,
            rate_delay_s=0.03,
        )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> QuadrotorParams:
        """Build from a config mapping; unknown keys and bad values raise ValueError."""
        check_mapping_keys(values, _PARAM_RANGES, "dynamics.")
        return cls(**dict(values))

    @property
    def hover_thrust(self) -> float:
        """Collective thrust in [0, 1] that balances gravity when level."""
        return self.mass_kg * GRAVITY_M_S2 / self.max_thrust_n

    def as_dict(self) -> dict[str, float]:
        """Plain mapping of every parameter (round-trips through ``from_mapping``)."""
        return asdict(self)


def _lag_factor(dt_s: float, tau_s: float) -> float:
    """Exact discrete factor of a first-order lag over one step (1 when tau is 0)."""
    return 1.0 if tau_s <= 0.0 else 1.0 - math.exp(-dt_s / tau_s)


class Quadrotor:
    """A multicopter under a body-rate autopilot, integrated with a fixed step (pure Python)."""

    def __init__(self, params: QuadrotorParams | None = None) -> None:
        self.params = params if params is not None else QuadrotorParams()
        self._max_step_s = 1.0 / self.params.physics_hz
        self._lag_cache: dict[float, tuple[float, float, float, float]] = {}
        self.rejected_setpoints = 0
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(
        self,
        pos_ned_m: object = (0.0, 0.0, 0.0),
        yaw_rad: float = 0.0,
        vel_ned_m_s: object = (0.0, 0.0, 0.0),
        armed: bool | None = None,
    ) -> None:
        """Place the vehicle level at ``pos_ned_m``; in the air it starts armed and hovering.

        On the ground (z >= 0) it starts landed, disarmed unless ``armed=True``. Time restarts
        at 0. ``pos_ned_m`` z above 0 (below ground) is clamped to the ground.
        """
        pos = np.array(pos_ned_m, dtype=float).reshape(-1)
        vel = np.array(vel_ned_m_s, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"pos_ned_m must be 3 finite numbers, got {pos_ned_m!r}")
        if vel.shape != (3,) or not np.all(np.isfinite(vel)):
            raise ValueError(f"vel_ned_m_s must be 3 finite numbers, got {vel_ned_m_s!r}")
        if not math.isfinite(yaw_rad):
            raise ValueError(f"yaw_rad must be finite, got {yaw_rad!r}")
        self._px, self._py, self._pz = float(pos[0]), float(pos[1]), min(float(pos[2]), 0.0)
        self._vx, self._vy, self._vz = float(vel[0]), float(vel[1]), float(vel[2])
        half = 0.5 * yaw_rad
        self._qw, self._qx, self._qy, self._qz = math.cos(half), 0.0, 0.0, math.sin(half)
        self._p = self._q = self._r = 0.0
        airborne = self._pz < 0.0
        self._armed = airborne if armed is None else bool(armed)
        self._landed = not airborne
        if self._landed:
            self._vx = self._vy = self._vz = 0.0
        hover = self.params.hover_thrust if (airborne and self._armed) else 0.0
        self._thrust = hover
        self._cmd = (0.0, 0.0, 0.0, hover)
        self._pending: deque[tuple[float, tuple[float, float, float, float]]] = deque()
        self._t = 0.0
        self._acc_ned = (0.0, 0.0, 0.0)

    def arm(self) -> None:
        """Start the motors (the autopilot's arming checks are the mock's business)."""
        self._armed = True

    def disarm(self) -> None:
        """Stop the motors at once: zero thrust; in the air the vehicle falls."""
        self._armed = False
        self._thrust = 0.0
        self._cmd = (0.0, 0.0, 0.0, 0.0)
        self._pending.clear()

    # ------------------------------------------------------------------ stepping
    def step(self, setpoint: RateSetpoint, dt_s: float) -> VehicleState:
        """Hold ``setpoint`` (collective thrust in [0, 1]) for ``dt_s`` seconds and integrate.

        Returns the new state. ``dt_s`` must be finite and >= 0; it is split into equal
        sub-steps no longer than ``1 / physics_hz``.
        """
        self.advance(setpoint, dt_s)
        return self.state

    def advance(self, setpoint: RateSetpoint, dt_s: float) -> None:
        """``step`` without building the returned state (the cheaper call for fast loops)."""
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"dt_s={dt_s!r} is not allowed: expected a finite number >= 0")
        self._accept(setpoint)
        if dt_s == 0.0:
            return
        n_sub = max(1, math.ceil(dt_s / self._max_step_s - 1e-9))
        h = dt_s / n_sub
        lags = self._lag_cache.get(h)
        if lags is None:
            prm = self.params
            lags = (
                _lag_factor(h, prm.roll_rate_tau_s),
                _lag_factor(h, prm.pitch_rate_tau_s),
                _lag_factor(h, prm.yaw_rate_tau_s),
                _lag_factor(h, prm.thrust_time_constant_s),
            )
            if len(self._lag_cache) > 64:
                self._lag_cache.clear()
            self._lag_cache[h] = lags
        for _ in range(n_sub):
            self._substep(h, lags)

    def _accept(self, setpoint: RateSetpoint) -> None:
        """Clamp a setpoint to the envelope and queue it behind the transport delay."""
        prm = self.params
        values = (
            setpoint.roll_rate_rad_s,
            setpoint.pitch_rate_rad_s,
            setpoint.yaw_rate_rad_s,
            setpoint.thrust,
        )
        if not all(math.isfinite(v) for v in values):
            self.rejected_setpoints += 1
            return
        if not self._armed:
            return
        cmd = (
            min(max(values[0], -prm.max_roll_rate_rad_s), prm.max_roll_rate_rad_s),
            min(max(values[1], -prm.max_pitch_rate_rad_s), prm.max_pitch_rate_rad_s),
            min(max(values[2], -prm.max_yaw_rate_rad_s), prm.max_yaw_rate_rad_s),
            min(max(values[3], 0.0), 1.0),
        )
        if prm.rate_delay_s <= 0.0:
            self._cmd = cmd
        else:
            self._pending.append((self._t + prm.rate_delay_s, cmd))

    def _substep(self, h: float, lags: tuple[float, float, float, float]) -> None:
        """One fixed integration step of length ``h`` seconds."""
        pending = self._pending
        while pending and pending[0][0] <= self._t + 1e-12:
            self._cmd = pending.popleft()[1]
        prm = self.params
        if self._armed:
            pc, qc, rc, tc = self._cmd
        else:
            pc = qc = rc = tc = 0.0
        a_p, a_q, a_r, a_t = lags
        p = self._p + a_p * (pc - self._p)
        q = self._q + a_q * (qc - self._q)
        r = self._r + a_r * (rc - self._r)
        thrust = self._thrust + a_t * (tc - self._thrust)

        # attitude: q <- q * exp(omega h / 2)
        qw, qx, qy, qz = self._qw, self._qx, self._qy, self._qz
        rate = math.sqrt(p * p + q * q + r * r)
        if rate > 1e-12:
            half = 0.5 * rate * h
            s = math.sin(half) / rate
            dw, dx, dy, dz = math.cos(half), p * s, q * s, r * s
            qw, qx, qy, qz = (
                qw * dw - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * dw + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * dw + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * dw,
            )
            norm = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
            qw, qx, qy, qz = qw * norm, qx * norm, qy * norm, qz * norm

        # translation: body z axis in NED is the third column of R(q)
        zx = 2.0 * (qx * qz + qw * qy)
        zy = 2.0 * (qy * qz - qw * qx)
        zz = 1.0 - 2.0 * (qx * qx + qy * qy)
        inv_m = 1.0 / prm.mass_kg
        f_thrust = thrust * prm.max_thrust_n * inv_m
        k_drag = prm.drag_n_per_m_s * inv_m
        ax = -f_thrust * zx - k_drag * self._vx
        ay = -f_thrust * zy - k_drag * self._vy
        az = -f_thrust * zz - k_drag * self._vz + GRAVITY_M_S2
        vx = self._vx + ax * h
        vy = self._vy + ay * h
        vz = self._vz + az * h
        px = self._px + vx * h
        py = self._py + vy * h
        pz = self._pz + vz * h

        if pz >= 0.0 and vz >= 0.0:
            # on the ground: resting, level, yaw kept
            pz = 0.0
            vx = vy = vz = 0.0
            ax = ay = az = 0.0
            p = q = r = 0.0
            yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
            qw, qx, qy, qz = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
            self._landed = True
        else:
            self._landed = False

        self._p, self._q, self._r, self._thrust = p, q, r, thrust
        self._qw, self._qx, self._qy, self._qz = qw, qx, qy, qz
        self._vx, self._vy, self._vz = vx, vy, vz
        self._px, self._py, self._pz = px, py, pz
        self._acc_ned = (ax, ay, az)
        self._t += h

    # ------------------------------------------------------------------ read-outs
    @property
    def armed(self) -> bool:
        """Whether the motors run; assigning it arms or disarms (same as ``arm``/``disarm``)."""
        return self._armed

    @armed.setter
    def armed(self, value: bool) -> None:
        if value:
            self.arm()
        else:
            self.disarm()

    @property
    def landed(self) -> bool:
        """Whether the vehicle rests on the ground (z = 0 NED, not climbing)."""
        return self._landed

    @property
    def time_s(self) -> float:
        """Simulated time since the last reset."""
        return self._t

    @property
    def thrust_actual(self) -> float:
        """The motors' current collective thrust in [0, 1] (after the motor lag)."""
        return self._thrust

    @property
    def quaternion_wxyz(self) -> tuple[float, float, float, float]:
        """Attitude quaternion body -> NED as (w, x, y, z), as ATTITUDE_QUATERNION carries it."""
        return (self._qw, self._qx, self._qy, self._qz)

    def _rotation(self) -> np.ndarray:
        qw, qx, qy, qz = self._qw, self._qx, self._qy, self._qz
        return np.array(
            [
                [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
            ]
        )

    @property
    def specific_force_body_m_s2(self) -> np.ndarray:
        """Accelerometer reading in FRD (acceleration minus gravity): (0, 0, -g) at rest."""
        ax, ay, az = self._acc_ned
        return self._rotation().T @ np.array([ax, ay, az - GRAVITY_M_S2])

    @property
    def state(self) -> VehicleState:
        """The current state as a frozen ``VehicleState``."""
        qw, qx, qy, qz = self._qw, self._qx, self._qy, self._qz
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        vx, vy, vz = self._vx, self._vy, self._vz
        # body velocity = R^T v (columns of R are the body axes in NED)
        vel_body = (
            (1 - 2 * (qy * qy + qz * qz)) * vx
            + 2 * (qx * qy + qw * qz) * vy
            + 2 * (qx * qz - qw * qy) * vz,
            2 * (qx * qy - qw * qz) * vx
            + (1 - 2 * (qx * qx + qz * qz)) * vy
            + 2 * (qy * qz + qw * qx) * vz,
            2 * (qx * qz + qw * qy) * vx
            + 2 * (qy * qz - qw * qx) * vy
            + (1 - 2 * (qx * qx + qy * qy)) * vz,
        )
        return VehicleState._trusted(
            (roll, pitch, yaw),
            (self._p, self._q, self._r),
            vel_body,
            (vx, vy, vz),
            (self._px, self._py, self._pz),
            self._t,
        )
