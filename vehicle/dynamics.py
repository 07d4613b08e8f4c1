"""Quadrotor flight dynamics behind a body-rate autopilot: enough physics to make the loop honest.

Model (NED world, FRD body, SI):

- Roll and pitch rates: a first-order lag per axis after the transport delay
  ``rate_delay_s``: ``d omega/dt = (omega_cmd(t - delay) - omega) / tau_axis``. Yaw rate: its
  own delay ``yaw_rate_delay_s``, an optional acceleration limit on the command
  (``yaw_accel_max_rad_s2``, ArduCopter's ``ATC_ACCEL_Y_MAX``; 0 = none), then a second-order
  response ``tau^2 r'' + 2 zeta tau r' + r = yaw_rate_gain * r_cmd`` (``yaw_rate_tau_s``,
  ``yaw_rate_damping``): damping below 1 overshoots (ArduCopter), above 1 approaches a
  first-order lag (PX4). Commands are clamped to the rate envelope. The collective thrust
  follows its command with the motor lag ``thrust_time_constant_s``; the force is
  ``thrust * max_thrust_n`` along body -z, so a tilted vehicle loses ``1 - cos(tilt)`` of
  its lift and gains ``g tan(tilt)`` of horizontal acceleration at hover thrust.
- Translation: gravity, the thrust force and drag ``-(k + k2 |v|) v`` with ``k`` =
  ``drag_n_per_m_s`` horizontally and ``vertical_drag_n_per_m_s`` vertically (PX4's SIH
  applies a linear ``SIH_KDV``) and ``k2`` = ``drag_quadratic_n_per_m2_s2`` (ArduCopter
  SITL's drag grows with speed).
- Attitude is a unit quaternion (body -> NED), advanced by the exact rotation of the body
  rate over each step and renormalised.
- Ground contact: the vehicle cannot sink below z = 0 (NED). Resting on the ground it is
  ``landed``: level (yaw kept), at rest; it lifts off when the thrust beats its weight.
- Disarmed, the motors stop (zero thrust, zero rate command).
- Fixed step: at most ``1 / physics_hz`` (>= 200 Hz); ``step(setpoint, dt_s)`` sub-steps a
  larger ``dt_s`` evenly. The setpoint is held over ``dt_s``. A non-finite setpoint is
  ignored (the last valid command stays, as PX4 drops it) and counted.

Calibration: each preset is fitted to the open-loop step captures of ``shared/data/px4-sitl/``
and ``shared/data/ardupilot-sitl/`` (offboard attitude-rate steps at 50 Hz: pitch to -5 and
-10 deg and hold, roll pulses, yaw-rate steps, thrust steps) by replaying the captured
commands through this model (``sim.step_replay``) and minimising the RMS of model minus
capture per segment (Nelder-Mead). ``QuadrotorParams.px4_sih()`` (the defaults): PX4 v1.16
SIH; ``QuadrotorParams.arducopter_sitl()``: ArduCopter 4.7-dev SITL ``--model quad``, its
climb-rate thrust flown through the mock's climb loop. The values, the fit and what the
replay reproduces are in docs/vehicle-math.md; ``tests/vehicle/test_step_replay.py`` holds
the replay to its bounds.

Public API
----------
- ``QuadrotorParams`` (frozen, validated; ``from_mapping``; presets ``px4_sih()`` = the
  defaults and ``arducopter_sitl()``) and its ``hover_thrust``.
- ``Quadrotor(params)``: ``step(setpoint, dt_s)``, ``state -> VehicleState``,
  ``reset(pos_ned_m=(0, 0, 0), yaw_rad=0, vel_ned_m_s=(0, 0, 0), armed=None, roll_rad=0,
  pitch_rad=0)`` (armed and hovering when started in the air, disarmed when on the ground
  unless told), ``arm()``,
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

from spec import Spec, bad_value, check_keys, validate_fields
from vehicle.state import (
    GRAVITY_M_S2,
    RateSetpoint,
    VehicleState,
)

_PARAM_RANGES: dict[str, Spec] = {
    "mass_kg": Spec(float, 0.05, 100.0),
    "max_thrust_n": Spec(float, 0.1, 5000.0),
    "drag_n_per_m_s": Spec(float, 0.0, 100.0),
    "vertical_drag_n_per_m_s": Spec(float, 0.0, 100.0),
    "roll_rate_tau_s": Spec(float, 0.001, 5.0),
    "pitch_rate_tau_s": Spec(float, 0.001, 5.0),
    "yaw_rate_tau_s": Spec(float, 0.001, 5.0),
    "yaw_rate_damping": Spec(float, 0.1, 5.0),
    "yaw_rate_gain": Spec(float, 0.5, 1.5),
    "yaw_accel_max_rad_s2": Spec(float, 0.0, 1000.0),
    "rate_delay_s": Spec(float, 0.0, 1.0),
    "yaw_rate_delay_s": Spec(float, 0.0, 1.0),
    "drag_quadratic_n_per_m2_s2": Spec(float, 0.0, 100.0),
    "thrust_time_constant_s": Spec(float, 0.0, 2.0),
    "max_roll_rate_rad_s": Spec(float, 0.1, 50.0),
    "max_pitch_rate_rad_s": Spec(float, 0.1, 50.0),
    "max_yaw_rate_rad_s": Spec(float, 0.1, 50.0),
    "physics_hz": Spec(float, 200.0, 10000.0),
}


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical and rate-loop parameters; defaults calibrated to the PX4 SIH capture."""

    mass_kg: float = 1.0
    max_thrust_n: float = 19.7
    drag_n_per_m_s: float = 1.0
    vertical_drag_n_per_m_s: float = 0.81
    drag_quadratic_n_per_m2_s2: float = 0.0
    roll_rate_tau_s: float = 0.021
    pitch_rate_tau_s: float = 0.021
    yaw_rate_tau_s: float = 0.127
    yaw_rate_damping: float = 1.32
    yaw_rate_gain: float = 0.954
    yaw_accel_max_rad_s2: float = 0.0
    rate_delay_s: float = 0.078
    yaw_rate_delay_s: float = 0.074
    thrust_time_constant_s: float = 0.056
    max_roll_rate_rad_s: float = math.radians(220.0)
    max_pitch_rate_rad_s: float = math.radians(220.0)
    max_yaw_rate_rad_s: float = math.radians(200.0)
    physics_hz: float = 250.0

    def __post_init__(self) -> None:
        validate_fields(self, _PARAM_RANGES, "dynamics.")
        if self.max_thrust_n <= self.mass_kg * GRAVITY_M_S2:
            raise bad_value(
                "dynamics.max_thrust_n",
                self.max_thrust_n,
                f"more than the weight dynamics.mass_kg * g = {self.mass_kg * GRAVITY_M_S2:g} N",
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
            drag_n_per_m_s=0.175,
            vertical_drag_n_per_m_s=0.175,
            drag_quadratic_n_per_m2_s2=0.051,
            roll_rate_tau_s=0.01,
            pitch_rate_tau_s=0.01,
            yaw_rate_tau_s=0.164,
            yaw_rate_damping=0.448,
            yaw_rate_gain=1.019,
            yaw_accel_max_rad_s2=math.radians(270.0),
            rate_delay_s=0.03,
            yaw_rate_delay_s=0.004,
            thrust_time_constant_s=0.05,
        )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> QuadrotorParams:
        """Build from a config mapping; unknown keys and bad values raise ValueError."""
        check_keys(values, _PARAM_RANGES, "dynamics.")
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


def _second_order_step(dt_s: float, tau_s: float, damping: float) -> tuple[float, ...]:
    """Exact zero-order-hold step of ``tau^2 x'' + 2 zeta tau x' + x = u`` over ``dt_s``.

    Returns ``(a11, a12, a21, a22, b1, b2)``: ``x+ = a11 x + a12 x' + b1 u`` and
    ``x'+ = a21 x + a22 x' + b2 u`` (the augmented matrix exponential, by scaling and
    squaring of its Taylor series; computed once per step length).
    """
    wn = 1.0 / tau_s
    m = np.zeros((3, 3))
    m[0, 1] = 1.0
    m[1, 0] = -wn * wn
    m[1, 1] = -2.0 * damping * wn
    m[1, 2] = wn * wn
    m *= dt_s
    squarings = max(0, math.ceil(math.log2(max(np.abs(m).sum(axis=1).max(), 1e-12))) + 4)
    m /= 2.0**squarings
    term = np.eye(3)
    out = np.eye(3)
    for k in range(1, 16):
        term = term @ m / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    # plain floats: numpy scalars would slow every sub-step's arithmetic several times
    return tuple(float(out[i, j]) for i, j in ((0, 0), (0, 1), (1, 0), (1, 1), (0, 2), (1, 2)))


class Quadrotor:
    """A multicopter under a body-rate autopilot, integrated with a fixed step (pure Python)."""

    def __init__(self, params: QuadrotorParams | None = None) -> None:
        self.params = params if params is not None else QuadrotorParams()
        self._max_step_s = 1.0 / self.params.physics_hz
        prm = self.params
        inv_m = 1.0 / prm.mass_kg
        # per-kg forces and yaw shaping, looked up once (the sub-step is the hot loop)
        self._thrust_per_kg = prm.max_thrust_n * inv_m
        self._drag_per_kg = prm.drag_n_per_m_s * inv_m
        self._drag_z_per_kg = prm.vertical_drag_n_per_m_s * inv_m
        self._drag_quadratic_per_kg = prm.drag_quadratic_n_per_m2_s2 * inv_m
        self._lag_cache: dict[float, tuple[tuple[float, ...], tuple[float, ...]]] = {}
        self.rejected_setpoints = 0
        self.reset()

    # ------------------------------------------------------------------ lifecycle
    def reset(
        self,
        pos_ned_m: object = (0.0, 0.0, 0.0),
        yaw_rad: float = 0.0,
        vel_ned_m_s: object = (0.0, 0.0, 0.0),
        armed: bool | None = None,
        roll_rad: float = 0.0,
        pitch_rad: float = 0.0,
    ) -> None:
        """Place the vehicle at ``pos_ned_m``; in the air it starts armed and hovering.

        Level unless ``roll_rad``/``pitch_rad`` say otherwise (ZYX Euler angles, as a replay of
        a capture starts from its first attitude sample). On the ground (z >= 0) it starts
        landed, level, disarmed unless ``armed=True``. Time restarts at 0. ``pos_ned_m`` z
        above 0 (below ground) is clamped to the ground.
        """
        pos = np.array(pos_ned_m, dtype=float).reshape(-1)
        vel = np.array(vel_ned_m_s, dtype=float).reshape(-1)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"pos_ned_m must be 3 finite numbers, got {pos_ned_m!r}")
        if vel.shape != (3,) or not np.all(np.isfinite(vel)):
            raise ValueError(f"vel_ned_m_s must be 3 finite numbers, got {vel_ned_m_s!r}")
        for name, angle in (("yaw_rad", yaw_rad), ("roll_rad", roll_rad), ("pitch_rad", pitch_rad)):
            if not math.isfinite(angle):
                raise ValueError(f"{name} must be finite, got {angle!r}")
        self._px, self._py, self._pz = float(pos[0]), float(pos[1]), min(float(pos[2]), 0.0)
        self._vx, self._vy, self._vz = float(vel[0]), float(vel[1]), float(vel[2])
        airborne = self._pz < 0.0
        if not airborne:
            roll_rad = pitch_rad = 0.0
        cy, sy = math.cos(0.5 * yaw_rad), math.sin(0.5 * yaw_rad)
        cp, sp = math.cos(0.5 * pitch_rad), math.sin(0.5 * pitch_rad)
        cr, sr = math.cos(0.5 * roll_rad), math.sin(0.5 * roll_rad)
        self._qw = cr * cp * cy + sr * sp * sy
        self._qx = sr * cp * cy - cr * sp * sy
        self._qy = cr * sp * cy + sr * cp * sy
        self._qz = cr * cp * sy - sr * sp * cy
        self._p = self._q = self._r = self._r_dot = 0.0
        self._armed = airborne if armed is None else bool(armed)
        self._landed = not airborne
        if self._landed:
            self._vx = self._vy = self._vz = 0.0
        hover = self.params.hover_thrust if (airborne and self._armed) else 0.0
        self._thrust = hover
        self._cmd = (0.0, 0.0, 0.0, hover)
        self._pending: deque[tuple[float, tuple[float, float, float, float]]] = deque()
        self._yaw_cmd = self._yaw_shaped = 0.0
        self._pending_yaw: deque[tuple[float, float]] = deque()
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
        self._yaw_cmd = self._yaw_shaped = 0.0
        self._pending_yaw.clear()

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
                (
                    _lag_factor(h, prm.roll_rate_tau_s),
                    _lag_factor(h, prm.pitch_rate_tau_s),
                    _lag_factor(h, prm.thrust_time_constant_s),
                ),
                _second_order_step(h, prm.yaw_rate_tau_s, prm.yaw_rate_damping),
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
            self._cmd = (cmd[0], cmd[1], self._cmd[2], cmd[3])
        else:
            self._pending.append((self._t + prm.rate_delay_s, cmd))
        if prm.yaw_rate_delay_s <= 0.0:
            self._yaw_cmd = cmd[2]
        else:
            self._pending_yaw.append((self._t + prm.yaw_rate_delay_s, cmd[2]))

    def _commanded(self, h: float) -> tuple[float, float, float, float]:
        """The rates and thrust commanded at this step (p, q, r, thrust): the delayed commands
        that are due, the yaw rate through its gain and acceleration limit; zero disarmed."""
        pending = self._pending
        while pending and pending[0][0] <= self._t + 1e-12:
            self._cmd = pending.popleft()[1]
        pending_yaw = self._pending_yaw
        while pending_yaw and pending_yaw[0][0] <= self._t + 1e-12:
            self._yaw_cmd = pending_yaw.popleft()[1]
        if not self._armed:
            self._yaw_shaped = 0.0
            return 0.0, 0.0, 0.0, 0.0
        prm = self.params
        pc, qc, _, tc = self._cmd
        rc = prm.yaw_rate_gain * self._yaw_cmd
        if prm.yaw_accel_max_rad_s2 > 0.0:
            step = prm.yaw_accel_max_rad_s2 * h
            rc = min(max(rc, self._yaw_shaped - step), self._yaw_shaped + step)
        self._yaw_shaped = rc
        return pc, qc, rc, tc

    def _substep(self, h: float, lags: tuple[tuple[float, ...], tuple[float, ...]]) -> None:
        """One fixed integration step of length ``h`` seconds."""
        pc, qc, rc, tc = self._commanded(h)
        (a_p, a_q, a_t), (y11, y12, y21, y22, yb1, yb2) = lags
        p = self._p + a_p * (pc - self._p)
        q = self._q + a_q * (qc - self._q)
        r = y11 * self._r + y12 * self._r_dot + yb1 * rc
        self._r_dot = y21 * self._r + y22 * self._r_dot + yb2 * rc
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
        f_thrust = thrust * self._thrust_per_kg
        k_drag = self._drag_per_kg
        k_drag_z = self._drag_z_per_kg
        if self._drag_quadratic_per_kg > 0.0:
            v_abs = math.sqrt(self._vx * self._vx + self._vy * self._vy + self._vz * self._vz)
            k_drag += self._drag_quadratic_per_kg * v_abs
            k_drag_z += self._drag_quadratic_per_kg * v_abs
        ax = -f_thrust * zx - k_drag * self._vx
        ay = -f_thrust * zy - k_drag * self._vy
        az = -f_thrust * zz - k_drag_z * self._vz + GRAVITY_M_S2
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
            self._r_dot = 0.0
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
