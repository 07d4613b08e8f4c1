"""How well a vehicle flies the arc it is given: a circle fitted to the true track of a held stick.

A constant stick (speed and yaw rate) selects one forward arc, of radius ``v / omega``; flying it
is the daemon's job (setpoint conversion and the autopilot below it). From the true positions of
the ticks that held one arc (after its start-up transient), and the arc the daemon flew on each
tick (its selected speed and yaw rate):

- ``radius_m``: the radius of the least-squares circle through the positions (the algebraic fit
  of Kasa 1976, IEEE Trans. Instrum. Meas. IM-25:8, on coordinates centred on their mean), and
  ``fit_rms_m`` the RMS distance of the positions from that circle;
- ``radius_commanded_m``: ``mean(selected speed) / mean(selected yaw rate)``, and
  ``radius_error_fraction`` = ``radius_m / radius_commanded_m - 1``;
- ``centre_drift_m_per_lap``: the laps are cut where the heading has turned a full 2 pi; a circle
  is fitted to each whole lap, and the drift is the mean distance between consecutive laps'
  centres (NaN with fewer than two whole laps): a vehicle that slips sideways, or whose speed
  and turn rate disagree with the estimate's, walks its circle across the field;
- ``side_slip_rms_m_s`` and ``side_slip_mean_m_s``: the true velocity across the true heading
  (positive to the right), as ``sim.flight_metrics.turning_figures`` defines it;
- ``laps``: whole laps flown.

Pure numpy: arrays in, a dict out (``arc_figures``); ``fit_circle`` on its own.
"""

from __future__ import annotations

import math

import numpy as np

_MIN_POINTS = 10


def fit_circle(points_ne_m: np.ndarray) -> tuple[float, float, float, float]:
    """(centre north, centre east, radius, RMS residual) of the least-squares circle (Kasa) through
    ``points_ne_m`` (N, 2); NaNs for fewer than three points or a straight line."""
    p = np.asarray(points_ne_m, dtype=float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) < 3:
        return (math.nan,) * 4
    mean = p.mean(axis=0)
    x, y = (p - mean).T
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = sol[0] / 2.0, sol[1] / 2.0
    r2 = sol[2] + cx * cx + cy * cy
    if not (math.isfinite(r2) and r2 > 0):
        return (math.nan,) * 4
    radius = math.sqrt(r2)
    residual = np.hypot(x - cx, y - cy) - radius
    return float(cx + mean[0]), float(cy + mean[1]), radius, float(np.sqrt(np.mean(residual**2)))


def lap_bounds(yaw_rad: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of the whole laps: each ends where the unwrapped heading has
    turned 2 pi (either way) from its start."""
    yaw = np.unwrap(np.asarray(yaw_rad, dtype=float))
    if yaw.size < 2:
        return []
    turned = np.abs(yaw - yaw[0])
    laps, start = [], 0
    for k in range(1, int(turned[-1] // (2 * math.pi)) + 1):
        end = int(np.searchsorted(turned, 2 * math.pi * k))
        if end >= yaw.size:
            break
        laps.append((start, end))
        start = end
    return laps


def arc_figures(
    pos_ne_m: np.ndarray,
    vel_ne_m_s: np.ndarray,
    yaw_rad: np.ndarray,
    selected_speed_m_s: np.ndarray,
    selected_yaw_rate_rad_s: np.ndarray,
) -> dict[str, float]:
    """The figures of one held arc (module docstring); every input has one row per tick, on the
    truth (positions and velocity north/east, heading) except the selected speed and yaw rate."""
    pos = np.asarray(pos_ne_m, dtype=float).reshape(-1, 2)
    vel = np.asarray(vel_ne_m_s, dtype=float).reshape(-1, 2)
    yaw = np.asarray(yaw_rad, dtype=float)
    keys = (
        "radius_m",
        "radius_commanded_m",
        "radius_error_fraction",
        "fit_rms_m",
        "centre_drift_m_per_lap",
        "side_slip_rms_m_s",
        "side_slip_mean_m_s",
        "laps",
    )
    if len(pos) < _MIN_POINTS:
        return dict.fromkeys(keys, math.nan)
    _, _, radius, fit_rms = fit_circle(pos)
    speed = float(np.mean(selected_speed_m_s))
    rate = float(np.mean(selected_yaw_rate_rad_s))
    commanded = abs(speed / rate) if rate != 0.0 else math.inf
    laps = lap_bounds(yaw)
    centres = [fit_circle(pos[a:b])[:2] for a, b in laps]
    steps = [math.dist(c0, c1) for c0, c1 in zip(centres, centres[1:], strict=False)]
    lateral = -np.sin(yaw) * vel[:, 0] + np.cos(yaw) * vel[:, 1]
    return {
        "radius_m": radius,
        "radius_commanded_m": commanded,
        "radius_error_fraction": radius / commanded - 1.0 if math.isfinite(commanded) else math.nan,
        "fit_rms_m": fit_rms,
        "centre_drift_m_per_lap": float(np.mean(steps)) if steps else math.nan,
        "side_slip_rms_m_s": float(np.sqrt(np.mean(lateral**2))),
        "side_slip_mean_m_s": float(np.mean(lateral)),
        "laps": float(len(laps)),
    }
