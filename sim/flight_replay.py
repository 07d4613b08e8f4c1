"""Replay a closed-loop flight's setpoints through the mock's physics, a second at a time.

A ``teleopd sim --external`` flight against SITL (trimmed by
``tests/vehicle/data/trim_flight.py``) holds, per 50 Hz tick, the setpoint the daemon sent and
the state it was made from, in turning flight: banked, yawing, pitching to hold the speed. The
step captures (``sim.step_replay``) test one axis at a time; this tests them together, as the
daemon flies them.

``replay_windows`` cuts the flight into windows of ``window_s``. Each window's model starts
``warmup_s`` before it from the captured attitude and velocity (the body rates are not logged:
they start at zero, and the warm-up fills the model's command delay line with the captured
setpoints), flies the captured setpoints, each held until the next tick, and is read at every
tick of the window. Compared per window, model against capture: the change over the window of
roll, pitch and heading (rad), and of the forward and lateral speed in the heading frame of the
window's start (m/s). A change, not a level, because the captured state is the autopilot's
estimate (on PX4 0.7 deg and 0.2 m/s off the truth; ``vehicle.estimate``) and the model flies
the truth from the window's start.

Thrust meaning as in ``sim.step_replay``: ``"collective"`` (PX4) passes the thrust field to the
airframe; ``"climb_rate"`` (ArduCopter, GUID_OPTIONS 0) flies the decoded climb rate through
the mock autopilot's climb loop.

API: ``COLUMNS``, ``load_flight(path) -> Flight``, ``replay_windows(flight, params,
thrust_meaning, window_s, warmup_s) -> dict`` (per quantity: ``capture`` and ``model`` arrays
of the per-window changes), ``replay_figures(windows) -> dict`` (RMS of model minus capture
and RMS of the capture's own change, per quantity).
"""

from __future__ import annotations

import csv
import gzip
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.step_replay import THRUST_MEANINGS, _setpoint
from vehicle.dynamics import Quadrotor, QuadrotorParams
from vehicle.mock import controller as nav

COLUMNS = (
    "t_s",
    "sp_roll_rate_rad_s",
    "sp_pitch_rate_rad_s",
    "sp_yaw_rate_rad_s",
    "sp_thrust",
    "veh_roll_rad",
    "veh_pitch_rad",
    "veh_yaw_rad",
    "veh_vn_m_s",
    "veh_ve_m_s",
    "veh_vd_m_s",
    "veh_d_m",
    "act_speed_m_s",
    "act_yaw_rate_rad_s",
)
QUANTITIES = ("roll_rad", "pitch_rad", "yaw_rad", "forward_m_s", "lateral_m_s")


@dataclass(frozen=True)
class Flight:
    """A trimmed flight: one row per offboard pilot tick, the columns of ``COLUMNS``."""

    data: np.ndarray

    def column(self, name: str) -> np.ndarray:
        """One column by its flight-log name."""
        return self.data[:, COLUMNS.index(name)]


def load_flight(path: str | Path) -> Flight:
    """Read a trimmed flight (gzip CSV with the ``COLUMNS`` header)."""
    with gzip.open(path, "rt", newline="") as fh:
        reader = csv.reader(fh)
        header = tuple(next(reader))
        if header != COLUMNS:
            raise ValueError(f"{path}: expected the columns {COLUMNS}, got {header}")
        rows = [[float(x) for x in row] for row in reader]
    return Flight(np.array(rows, dtype=float))


def _heading_speeds(vn: np.ndarray, ve: np.ndarray, yaw_rad: float) -> tuple[np.ndarray, ...]:
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return cy * vn + sy * ve, -sy * vn + cy * ve


def replay_windows(
    flight: Flight,
    params: QuadrotorParams,
    thrust_meaning: str = "collective",
    window_s: float = 1.0,
    warmup_s: float = 0.3,
    climb_up_max_m_s: float = 2.5,
    climb_down_max_m_s: float = 1.5,
) -> dict[str, dict[str, np.ndarray]]:
    """Per window, the change of each quantity (``QUANTITIES``), captured and modelled."""
    if thrust_meaning not in THRUST_MEANINGS:
        raise ValueError(
            f"thrust_meaning={thrust_meaning!r} is not allowed: expected one of {THRUST_MEANINGS}"
        )
    t = flight.column("t_s")
    cmd = np.column_stack(
        [t]
        + [
            flight.column(c)
            for c in ("sp_roll_rate_rad_s", "sp_pitch_rate_rad_s", "sp_yaw_rate_rad_s", "sp_thrust")
        ]
    )
    roll, pitch, yaw = (flight.column(c) for c in ("veh_roll_rad", "veh_pitch_rad", "veh_yaw_rad"))
    yaw = np.unwrap(yaw)
    vn, ve, vd = (flight.column(c) for c in ("veh_vn_m_s", "veh_ve_m_s", "veh_vd_m_s"))
    down = flight.column("veh_d_m")
    gains = nav.HoldGains()
    out: dict[str, dict[str, list[float]]] = {q: {"capture": [], "model": []} for q in QUANTITIES}
    start = int(np.searchsorted(t, t[0] + warmup_s))
    while True:
        end = int(np.searchsorted(t, t[start] + window_s))
        if end >= len(t):
            break
        first = int(np.searchsorted(t, t[start] - warmup_s))
        if t[end] - t[first] > 1.5 * (window_s + warmup_s):  # a gap in the log (a failsafe)
            start = end
            continue
        quad = Quadrotor(params)
        quad.reset(
            pos_ned_m=(0.0, 0.0, min(float(down[first]), -1.0)),
            yaw_rad=float(yaw[first]),
            vel_ned_m_s=(float(vn[first]), float(ve[first]), float(vd[first])),
            roll_rad=float(roll[first]),
            pitch_rad=float(pitch[first]),
        )
        model_at_start = None
        for k in range(first, end):
            if k == start:
                model_at_start = quad.state
            sp = _setpoint(
                cmd[k],
                quad,
                thrust_meaning,
                params.hover_thrust,
                gains,
                climb_up_max_m_s,
                climb_down_max_m_s,
            )
            quad.advance(sp, float(t[k + 1] - t[k]))
        s0, s1 = model_at_start, quad.state
        heading = float(yaw[start])
        f_cap, l_cap = _heading_speeds(vn[[start, end]], ve[[start, end]], heading)
        v0, v1 = s0.vel_ned_m_s, s1.vel_ned_m_s
        f_mod, l_mod = _heading_speeds(np.array([v0[0], v1[0]]), np.array([v0[1], v1[1]]), heading)
        model_yaw = np.unwrap([s0.yaw_rad, s1.yaw_rad])
        changes = {
            "roll_rad": (roll[end] - roll[start], s1.roll_rad - s0.roll_rad),
            "pitch_rad": (pitch[end] - pitch[start], s1.pitch_rad - s0.pitch_rad),
            "yaw_rad": (yaw[end] - yaw[start], model_yaw[1] - model_yaw[0]),
            "forward_m_s": (f_cap[1] - f_cap[0], f_mod[1] - f_mod[0]),
            "lateral_m_s": (l_cap[1] - l_cap[0], l_mod[1] - l_mod[0]),
        }
        for q, (cap, mod) in changes.items():
            out[q]["capture"].append(float(cap))
            out[q]["model"].append(float(mod))
        start = end
    return {q: {k: np.array(v) for k, v in d.items()} for q, d in out.items()}


def replay_figures(windows: dict[str, dict[str, np.ndarray]]) -> dict[str, float]:
    """``rms_<q>``: RMS of model minus capture; ``signal_<q>``: RMS of the captured change."""
    figures: dict[str, float] = {"windows": float(len(windows[QUANTITIES[0]]["capture"]))}
    for q in QUANTITIES:
        cap, mod = windows[q]["capture"], windows[q]["model"]
        figures[f"rms_{q}"] = float(np.sqrt(np.mean((mod - cap) ** 2))) if cap.size else math.nan
        figures[f"signal_{q}"] = float(np.sqrt(np.mean(cap**2))) if cap.size else math.nan
    return figures
