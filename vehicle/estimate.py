"""What the autopilot's estimator reports instead of the truth: PX4 EKF2's errors, as a small model.

A real autopilot flies on its state estimate, and what it streams (ATTITUDE, LOCAL_POSITION_NED)
is that estimate. On PX4 v1.16 SIH (the ULog of a 60 s `teleopd sim --external`
flight, estimate against SIH's own ground truth, 50 Hz, offboard only) the estimate is off by:

| | error sd | correlation |
|---|---|---|
| roll, pitch | 0.76 deg, 0.67 deg | 0.49-0.52 after 1 s (time constant about 1.4 s) |
| yaw | 0.59 deg | |
| north, east velocity | 0.20 m/s | 0.95 / 0.89 / 0.74 after 0.4 / 0.8 / 1.6 s |
| north, east position | 0.15 m | 0.93-0.95 / 0.80-0.84 after 0.8 / 1.6 s |

(the drag SIH applies is exactly linear, k = 1.00 /s, fitted on the ground truth to a residual
of 0.003 m/s^2; the gyro noise, 1-5 deg/s, does not enter the daemon's loops). A daemon that
holds the *estimated* attitude tilts the real vehicle by the attitude error, so the estimated
velocity drifts from the true one until GPS pulls it back; that correction is what the daemon's
speed loops then chase, in every turn.

The model (per horizontal axis, SI, a fixed step ``h``):

- attitude error ``e`` (roll, pitch, yaw): first-order Gauss-Markov, standard deviation
  ``*_error_sd_rad``, time constant ``attitude_error_tau_s``;
- velocity error ``ev``: the acceleration the estimator misattributes through the tilt error,
  ``-g e_pitch`` forward and ``+g e_roll`` sideways (heading frame, rotated to NED), pulled back
  towards the truth with time constant ``velocity_correction_tau_s`` (GPS velocity fusion);
- position error ``ep``: the integral of ``ev``, pulled back with ``position_correction_tau_s``;
- and the estimate's step-to-step jitter: PX4's velocity error moves by 0.0103 m/s (sd) from one
  20 ms sample to the next, with nearly uncorrelated steps (lag-1 correlation 0.10-0.12), a
  white acceleration noise of 0.073 m/s per sqrt(s) (``velocity_noise_m_s1_5``) on ``ev``.

With PX4's 0.72 deg and 1.4 s, the jitter, and corrections of 2.5 s and 0.8 s, the velocity error
is about 0.2 m/s and the position error about 0.15 m, as in the ULog.
The errors run only in the air (``advance(..., airborne=False)`` decays them to zero: on the
ground the estimator has zero-velocity fusion), and are deterministic given the seed.

Public API: ``EstimateErrorParams`` (frozen, validated; ``none()``, ``px4_ekf2()``,
``from_mapping`` with a ``preset``),
``EstimateErrors(params, seed)`` with ``advance(yaw_rad, dt_s, airborne)``, ``apply(state)`` ->
the reported ``VehicleState``, ``reset()``, ``attitude_error_rad``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from spec import Spec, check_keys, validate_fields
from vehicle.state import GRAVITY_M_S2, VehicleState

_RANGES: dict[str, Spec] = {
    "tilt_error_sd_rad": Spec(float, 0.0, 0.2),
    "yaw_error_sd_rad": Spec(float, 0.0, 0.5),
    "attitude_error_tau_s": Spec(float, 0.01, 60.0),
    "velocity_correction_tau_s": Spec(float, 0.01, 60.0),
    "position_correction_tau_s": Spec(float, 0.01, 60.0),
    "velocity_noise_m_s1_5": Spec(float, 0.0, 5.0),
}


#: mixed into the seed so the estimator's stream differs from others seeded alike
_STREAM_TAG = 0xE5


@dataclass(frozen=True)
class EstimateErrorParams:
    """How far the reported state strays from the truth; the defaults report the truth."""

    tilt_error_sd_rad: float = 0.0
    yaw_error_sd_rad: float = 0.0
    attitude_error_tau_s: float = 1.4
    velocity_correction_tau_s: float = 2.8
    position_correction_tau_s: float = 0.8
    #: white acceleration noise on the velocity error (m/s per sqrt(s)): the estimate's step-to-step
    #: jitter (GPS and accelerometer fusion), a random walk held back by the velocity correction
    velocity_noise_m_s1_5: float = 0.0

    def __post_init__(self) -> None:
        validate_fields(self, _RANGES, "estimate.")

    @classmethod
    def none(cls) -> EstimateErrorParams:
        """The truth (ArduCopter SITL's estimate is close enough to it)."""
        return cls()

    @classmethod
    def px4_ekf2(cls) -> EstimateErrorParams:
        """PX4 v1.16 EKF2 on SIH, as the ULog of a teleopd flight shows it (module docstring)."""
        return cls(
            tilt_error_sd_rad=math.radians(0.72),
            yaw_error_sd_rad=math.radians(0.59),
            velocity_correction_tau_s=2.5,
            velocity_noise_m_s1_5=0.073,
        )

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> EstimateErrorParams:
        """From a config mapping: ``preset`` (``none`` or ``px4_ekf2``) and any field over it;
        unknown keys and bad values raise ValueError."""
        values = dict(values)
        preset = values.pop("preset", "none")
        Spec("choice", choices=tuple(PRESETS)).check("estimate.preset", preset)
        check_keys(values, _RANGES, "estimate.")
        return replace(getattr(cls, PRESETS[preset])(), **values)

    @property
    def active(self) -> bool:
        """Whether any error is modelled at all."""
        return (
            self.tilt_error_sd_rad > 0.0
            or self.yaw_error_sd_rad > 0.0
            or self.velocity_noise_m_s1_5 > 0.0
        )


#: ``preset`` names of ``EstimateErrorParams.from_mapping`` -> their constructors
PRESETS = {"none": "none", "px4_ekf2": "px4_ekf2"}


class EstimateErrors:
    """The estimator's error state, advanced beside the physics; ``apply`` adds it to the truth."""

    def __init__(self, params: EstimateErrorParams | None = None, seed: int = 0) -> None:
        self.params = params if params is not None else EstimateErrorParams()
        # a stream of its own: a pilot or engine seeded with the same number draws other numbers
        self._rng = np.random.default_rng([int(seed), _STREAM_TAG])
        self.reset()

    def reset(self) -> None:
        """No error (the estimate equals the truth), as after a boot on the ground."""
        self._att = [0.0, 0.0, 0.0]  # roll, pitch, yaw error (rad)
        self._vel = [0.0, 0.0]  # north, east velocity error (m/s)
        self._pos = [0.0, 0.0]  # north, east position error (m)

    @property
    def attitude_error_rad(self) -> tuple[float, float, float]:
        """The current roll, pitch, yaw error (estimate minus truth)."""
        return (self._att[0], self._att[1], self._att[2])

    def advance(self, yaw_rad: float, dt_s: float, airborne: bool = True) -> None:
        """One step of ``dt_s`` s at the true heading ``yaw_rad``; on the ground errors decay."""
        prm = self.params
        if not prm.active or dt_s <= 0.0:
            return
        if not airborne:
            decay = math.exp(-dt_s / 0.2)
            self._att = [a * decay for a in self._att]
            self._vel = [v * decay for v in self._vel]
            self._pos = [p * decay for p in self._pos]
            return
        phi = math.exp(-dt_s / prm.attitude_error_tau_s)
        kick = math.sqrt(1.0 - phi * phi)
        noise = self._rng.standard_normal(5)
        sds = (prm.tilt_error_sd_rad, prm.tilt_error_sd_rad, prm.yaw_error_sd_rad)
        e_roll, e_pitch, _ = self._att
        self._att = [
            phi * a + kick * sd * float(n)
            for a, sd, n in zip(self._att, sds, noise[:3], strict=True)
        ]
        a_fwd = -GRAVITY_M_S2 * e_pitch
        a_lat = GRAVITY_M_S2 * e_roll
        cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
        accel = (cy * a_fwd - sy * a_lat, sy * a_fwd + cy * a_lat)
        tv, tp = prm.velocity_correction_tau_s, prm.position_correction_tau_s
        jitter = prm.velocity_noise_m_s1_5 * math.sqrt(dt_s)
        for i in range(2):
            v = self._vel[i]
            self._pos[i] += dt_s * (v - self._pos[i] / tp)
            self._vel[i] = v + dt_s * (accel[i] - v / tv) + jitter * float(noise[3 + i])

    def apply(self, state: VehicleState) -> VehicleState:
        """The state the estimator reports: ``state`` plus the current errors (rates untouched)."""
        if not self.params.active:
            return state
        vn, ve, vd = state.vel_ned_m_s.tolist()
        pn, pe, pd = state.pos_ned_m.tolist()
        yaw = state.yaw_rad + self._att[2]
        return VehicleState.from_ned(
            roll_rad=state.roll_rad + self._att[0],
            pitch_rad=state.pitch_rad + self._att[1],
            yaw_rad=math.atan2(math.sin(yaw), math.cos(yaw)),
            roll_rate_rad_s=state.roll_rate_rad_s,
            pitch_rate_rad_s=state.pitch_rate_rad_s,
            yaw_rate_rad_s=state.yaw_rate_rad_s,
            vel_ned_m_s=(vn + self._vel[0], ve + self._vel[1], vd),
            pos_ned_m=(pn + self._pos[0], pe + self._pos[1], pd),
            timestamp_s=state.timestamp_s,
        )
