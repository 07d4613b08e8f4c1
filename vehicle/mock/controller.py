"""The mock autopilot's own flying:
position, velocity and climb-rate loops that end in a body-rate setpoint.

This stands in for the autopilot's navigator (Takeoff, Hold/Loiter, Land, BRAKE,
GUIDED hold) on top of `vehicle.dynamics.Quadrotor`, whose rate loop and airframe
do the rest. Pure math on a `VehicleState`; SI units, NED world, FRD body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle.state import RateSetpoint

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class HoldGains:
    """Gains and limits of the mock's navigator (tuned for a 1 kg SIH-class quad)."""

    pos_p: float = 0.95  # (m/s) per m
    vel_xy_p: float = 1.8  # (m/s^2) per (m/s)
    vel_z_p: float = 4.0  # (m/s^2) per (m/s)
    att_p: float = 6.5  # (rad/s) per rad
    yaw_p: float = 2.8  # (rad/s) per rad
    max_speed_xy_m_s: float = 5.0
    max_climb_m_s: float = 3.0
    max_sink_m_s: float = 1.5
    max_tilt_rad: float = math.radians(35.0)
    max_rate_rad_s: float = math.radians(220.0)
    max_yaw_rate_rad_s: float = math.radians(120.0)
    thrust_min: float = 0.06
    thrust_max: float = 0.95


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def thrust_for_vertical_accel(
    state, accel_down_m_s2: float, hover_thrust: float, gains: HoldGains
) -> float:
    """Collective thrust that gives a NED-down acceleration at the current tilt (hover scaled,
    tilt-compensated).
    """
    tilt_cos = max(math.cos(state.roll_rad) * math.cos(state.pitch_rad), 0.5)
    thrust = hover_thrust * (GRAVITY_M_S2 - accel_down_m_s2) / GRAVITY_M_S2 / tilt_cos
    return _clip(thrust, gains.thrust_min, gains.thrust_max)


def attitude_to_rates(
    state, roll_target_rad: float, pitch_target_rad: float, yaw_rate_rad_s: float, gains: HoldGains
) -> tuple[float, float, float]:
    """Body rates that steer roll/pitch towards targets (P loop) while turning at yaw_rate."""
    roll_rate = gains.att_p * wrap_pi(roll_target_rad - state.roll_rad)
    pitch_rate = gains.att_p * wrap_pi(pitch_target_rad - state.pitch_rad)
    # Euler yaw rate -> body rates (small-angle exact enough for a navigator).
    cr, sr = math.cos(state.roll_rad), math.sin(state.roll_rad)
    cp = math.cos(state.pitch_rad)
    q = pitch_rate + sr * cp * yaw_rate_rad_s
    r = cr * cp * yaw_rate_rad_s
    m = gains.max_rate_rad_s
    return _clip(roll_rate, -m, m), _clip(q, -m, m), _clip(r, -m, m)


def velocity_control(
    state,
    vel_ned_target_m_s: np.ndarray,
    yaw_rate_rad_s: float,
    hover_thrust: float,
    gains: HoldGains,
) -> RateSetpoint:
    """Track a NED velocity (horizontal through tilt, vertical through thrust) and a yaw rate."""
    v = state.vel_ned_m_s
    ax = gains.vel_xy_p * (vel_ned_target_m_s[0] - v[0])
    ay = gains.vel_xy_p * (vel_ned_target_m_s[1] - v[1])
    az = gains.vel_z_p * (vel_ned_target_m_s[2] - v[2])
    cy, sy = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    a_fwd = cy * ax + sy * ay
    a_right = -sy * ax + cy * ay
    pitch_target = _clip(math.atan2(-a_fwd, GRAVITY_M_S2), -gains.max_tilt_rad, gains.max_tilt_rad)
    roll_target = _clip(math.atan2(a_right, GRAVITY_M_S2), -gains.max_tilt_rad, gains.max_tilt_rad)
    yaw_rate = _clip(yaw_rate_rad_s, -gains.max_yaw_rate_rad_s, gains.max_yaw_rate_rad_s)
    p, q, r = attitude_to_rates(state, roll_target, pitch_target, yaw_rate, gains)
    thrust = thrust_for_vertical_accel(state, az, hover_thrust, gains)
    return RateSetpoint(roll_rate_rad_s=p, pitch_rate_rad_s=q, yaw_rate_rad_s=r, thrust=thrust)


def position_control(
    state,
    pos_ned_target_m: np.ndarray,
    yaw_target_rad: float,
    hover_thrust: float,
    gains: HoldGains,
    climb_limit_m_s: float | None = None,
    sink_limit_m_s: float | None = None,
) -> RateSetpoint:
    """Fly to and hold a NED position and heading."""
    err = np.asarray(pos_ned_target_m, dtype=float) - state.pos_ned_m
    vel = gains.pos_p * err
    speed_xy = math.hypot(vel[0], vel[1])
    if speed_xy > gains.max_speed_xy_m_s:
        vel[:2] *= gains.max_speed_xy_m_s / speed_xy
    climb = gains.max_climb_m_s if climb_limit_m_s is None else climb_limit_m_s
    sink = gains.max_sink_m_s if sink_limit_m_s is None else sink_limit_m_s
    vel[2] = _clip(vel[2], -climb, sink)
    yaw_rate = gains.yaw_p * wrap_pi(yaw_target_rad - state.yaw_rad)
    return velocity_control(state, vel, yaw_rate, hover_thrust, gains)


def climb_rate_thrust(state, climb_m_s: float, hover_thrust: float, gains: HoldGains) -> float:
    """Collective thrust that holds a climb rate (positive up),
    for ArduCopter's climb-rate thrust meaning.
    """
    vz_target = -climb_m_s
    az = gains.vel_z_p * (vz_target - state.vel_ned_m_s[2])
    return thrust_for_vertical_accel(state, az, hover_thrust, gains)
