"""Whether the vehicle is steady enough to hand it to the pilot's setpoints (pure, no I/O).

Offboard starts from a centred stick, which the setpoint loops read as "hold still here". A
vehicle still drifting when that happens (PX4 SITL was seen sliding sideways at 0.2-0.4 m/s
for seconds after its take-off reported done) turns the drift into the loops' first error and
the pilot's first seconds into a correction they did not ask for. So the daemon engages only on
a settled vehicle: ground speed and body rates below limits (``control.engage_max_speed_m_s``,
``control.engage_max_rate_rad_s``) for ``control.engage_settle_s`` (``daemon.engage`` keeps the
time, this module judges the motion).

The motion is low-passed first (``MOTION_FILTER_S``): PX4 SIH's gyro noise alone reads
0.1-0.2 rad/s in single samples of a hovering vehicle, which is noise, not rotation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle.state import VehicleState

#: time constant of the motion's low-pass, s (well under engage_settle_s, well over the noise)
MOTION_FILTER_S = 0.2


@dataclass(frozen=True)
class SettleLimits:
    """The most motion a vehicle may show and still count as settled."""

    max_speed_m_s: float
    max_rate_rad_s: float


def motion(state: VehicleState) -> np.ndarray:
    """(vn, ve, vd in m/s; roll, pitch, yaw rate in rad/s) of one state."""
    return np.array(
        [
            *state.vel_ned_m_s.tolist(),
            state.roll_rate_rad_s,
            state.pitch_rate_rad_s,
            state.yaw_rate_rad_s,
        ],
        dtype=float,
    )


def low_pass(previous: np.ndarray | None, sample: np.ndarray, dt_s: float) -> np.ndarray:
    """One first-order low-pass step (time constant ``MOTION_FILTER_S``); the first sample, or a
    non-finite previous value, starts the filter at the sample."""
    if previous is None or not np.all(np.isfinite(previous)):
        return sample.copy()
    alpha = 1.0 - math.exp(-max(dt_s, 0.0) / MOTION_FILTER_S)
    return previous + alpha * (sample - previous)


def unsettled_reason(filtered_motion: np.ndarray, limits: SettleLimits) -> str | None:
    """None if the (filtered) motion is within ``limits``; otherwise what moves, in words (for
    logs and the ground station). A non-finite reading is never settled."""
    if not np.all(np.isfinite(filtered_motion)):
        return "no finite velocity or rates"
    speed_m_s = float(np.linalg.norm(filtered_motion[:3]))
    rate_rad_s = float(np.max(np.abs(filtered_motion[3:])))
    if speed_m_s > limits.max_speed_m_s:
        return f"moving {speed_m_s:.2f} m/s"
    if rate_rad_s > limits.max_rate_rad_s:
        return f"rotating {rate_rad_s:.2f} rad/s"
    return None
