"""How well a flight held what the pilot selected: speed, height and yaw-rate tracking.

Computed from the daemon's offboard pilot ticks (one sample per control tick), the same
way for the mock and for a real autopilot, so ``teleopd sim`` prints comparable figures
(the definitions of Table 1 in ``shared/data/px4-sitl/README.md``):

- ``speed_ratio``: mean horizontal speed ``hypot(vn, ve)`` over the mean selected speed;
- ``height_std_m``: population standard deviation of the NED down position;
- ``yaw_rate_delay_ms``: the measured heading rate is the central difference of the
  unwrapped yaw over +-2 ticks; the delay is the lag in whole ticks (0 to 1.2 s) that
  maximises its correlation with the selected yaw rate (an equivalent delay of the whole
  response, dead time plus lag);
- ``yaw_rate_gain``: least-squares slope of the measured rate on the selected rate at that lag.

``turning_figures`` adds what a turn does to the horizontal velocity, in the heading frame
(the body frame levelled by the measured yaw): the forward speed ``vn cos(psi) + ve sin(psi)``
(mean and population standard deviation) and the side-slip ``-vn sin(psi) + ve cos(psi)``
(RMS), the figures of the PX4 fidelity work's PX4-against-mock comparison.

Pure: arrays in, a dict out. ``tracking_figures`` returns NaN for a figure whose inputs are
too short or constant (a flight without turns has no yaw-rate gain).
"""

from __future__ import annotations

import math

import numpy as np

#: largest lag searched for the yaw-rate delay (s)
MAX_YAW_DELAY_S = 1.2
#: central-difference half width (ticks) of the measured heading rate
_RATE_HALF_WIDTH = 2


def heading_rate_rad_s(yaw_rad: np.ndarray, period_s: float) -> np.ndarray:
    """Central difference of the unwrapped yaw over +-2 ticks (NaN at the ends)."""
    yaw = np.unwrap(np.asarray(yaw_rad, dtype=float))
    k = _RATE_HALF_WIDTH
    rate = np.full(yaw.shape, math.nan)
    if yaw.size > 2 * k:
        rate[k:-k] = (yaw[2 * k :] - yaw[: -2 * k]) / (2 * k * period_s)
    return rate


def yaw_rate_response(
    yaw_rad: np.ndarray, cmd_yaw_rate_rad_s: np.ndarray, period_s: float
) -> tuple[float, float]:
    """(gain, delay_s) of the measured heading rate against the commanded yaw rate."""
    measured = heading_rate_rad_s(yaw_rad, period_s)
    cmd = np.asarray(cmd_yaw_rate_rad_s, dtype=float)
    best_lag, best_corr = -1, -math.inf
    max_lag = min(int(round(MAX_YAW_DELAY_S / period_s)), cmd.size - 10, measured.size - 10)
    for lag in range(max_lag + 1):
        m = measured[lag:]
        c = cmd[: cmd.size - lag]
        ok = np.isfinite(m) & np.isfinite(c)
        if ok.sum() < 10 or np.std(c[ok]) < 1e-9 or np.std(m[ok]) < 1e-9:
            continue
        corr = float(np.corrcoef(m[ok], c[ok])[0, 1])
        if corr > best_corr:
            best_lag, best_corr = lag, corr
    if best_lag < 0:
        return math.nan, math.nan
    m = measured[best_lag:]
    c = cmd[: cmd.size - best_lag]
    ok = np.isfinite(m) & np.isfinite(c)
    gain = float(np.dot(m[ok], c[ok]) / np.dot(c[ok], c[ok]))
    return gain, best_lag * period_s


def tracking_figures(
    vel_ned_m_s: np.ndarray,
    down_m: np.ndarray,
    yaw_rad: np.ndarray,
    cmd_speed_m_s: np.ndarray,
    cmd_yaw_rate_rad_s: np.ndarray,
    period_s: float,
) -> dict[str, float]:
    """``speed_ratio``, ``height_std_m``, ``yaw_rate_gain``, ``yaw_rate_delay_ms`` (see above).

    ``vel_ned_m_s`` is (N, 2) or (N, 3) (north, east[, down]); the others are (N,), one per
    offboard pilot tick.
    """
    vel = np.asarray(vel_ned_m_s, dtype=float).reshape(len(down_m), -1)
    speed = np.hypot(vel[:, 0], vel[:, 1])
    cmd_speed = float(np.mean(cmd_speed_m_s)) if len(cmd_speed_m_s) else math.nan
    usable = bool(cmd_speed) and math.isfinite(cmd_speed)
    ratio = float(np.mean(speed)) / cmd_speed if usable else math.nan
    height_std = float(np.std(np.asarray(down_m, dtype=float))) if len(down_m) else math.nan
    gain, delay_s = yaw_rate_response(yaw_rad, cmd_yaw_rate_rad_s, period_s)
    return {
        "speed_ratio": ratio,
        "height_std_m": height_std,
        "yaw_rate_gain": gain,
        "yaw_rate_delay_ms": delay_s * 1e3,
    }


def turning_figures(vel_ned_m_s: np.ndarray, yaw_rad: np.ndarray) -> dict[str, float]:
    """``forward_speed_mean_m_s``, ``forward_speed_sd_m_s``, ``side_slip_rms_m_s`` (see above).

    ``vel_ned_m_s`` is (N, 2) or (N, 3) (north, east[, down]), ``yaw_rad`` (N,); NaN for none.
    """
    yaw = np.asarray(yaw_rad, dtype=float)
    vel = np.asarray(vel_ned_m_s, dtype=float).reshape(len(yaw), -1)
    if yaw.size == 0:
        return dict.fromkeys(
            ("forward_speed_mean_m_s", "forward_speed_sd_m_s", "side_slip_rms_m_s"), math.nan
        )
    cy, sy = np.cos(yaw), np.sin(yaw)
    forward = cy * vel[:, 0] + sy * vel[:, 1]
    lateral = -sy * vel[:, 0] + cy * vel[:, 1]
    return {
        "forward_speed_mean_m_s": float(np.mean(forward)),
        "forward_speed_sd_m_s": float(np.std(forward)),
        "side_slip_rms_m_s": float(np.sqrt(np.mean(lateral**2))),
    }


def estimate_error_figures(
    truth_pos_ned_m: np.ndarray,
    estimate_pos_ned_m: np.ndarray,
    truth_vel_ned_m_s: np.ndarray,
    estimate_vel_ned_m_s: np.ndarray,
    truth_yaw_rad: np.ndarray,
    estimate_yaw_rad: np.ndarray,
) -> dict[str, float]:
    """How far the autopilot's estimate was from the simulator's truth, tick by tick:
    ``estimate_pos_rms_m`` (horizontal ``|truth - estimate|``), ``estimate_height_rms_m``,
    ``estimate_vel_rms_m_s`` (horizontal) and ``estimate_yaw_rms_deg`` (wrapped to +-180 deg).

    Arrays (N, 3) and (N,), one row per tick; ticks without a truth (NaN) are left out, and a
    figure with no tick left is NaN. Beside the course error on the truth, this says which of
    the two made a bad flight: the estimate the daemon flew on, or the flying.
    """
    tp = np.asarray(truth_pos_ned_m, dtype=float).reshape(-1, 3)
    ep = np.asarray(estimate_pos_ned_m, dtype=float).reshape(-1, 3)
    tv = np.asarray(truth_vel_ned_m_s, dtype=float).reshape(-1, 3)
    ev = np.asarray(estimate_vel_ned_m_s, dtype=float).reshape(-1, 3)
    yaw_err = np.angle(np.exp(1j * (np.asarray(estimate_yaw_rad) - np.asarray(truth_yaw_rad))))

    def rms(values: np.ndarray) -> float:
        v = values[np.isfinite(values)]
        return float(np.sqrt(np.mean(v**2))) if v.size else math.nan

    return {
        "estimate_pos_rms_m": rms(np.hypot(*(tp[:, :2] - ep[:, :2]).T)),
        "estimate_height_rms_m": rms(tp[:, 2] - ep[:, 2]),
        "estimate_vel_rms_m_s": rms(np.hypot(*(tv[:, :2] - ev[:, :2]).T)),
        "estimate_yaw_rms_deg": math.degrees(rms(yaw_err)),
    }
