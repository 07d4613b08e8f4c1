"""Replay a captured open-loop step sequence through the mock's physics and compare.

The captures (``shared/data/px4-sitl/`` and ``shared/data/ardupilot-sitl/``, trimmed by
``tests/vehicle/data/trim_steps.py``) hold, per offboard segment, every attitude-rate
command the client sent (``cmd``: body rates in deg/s and thrust) and the telemetry that came
back (``att``, ``pv``, ``rate``). ``replay_segment`` starts a ``vehicle.dynamics.Quadrotor``
from the segment's first attitude and velocity samples, holds each command from its send time
until the next one, and samples the model at the telemetry's receive times, so the fitted
delays are the ones a client sees (link both ways plus the autopilot's own).

Thrust meaning: ``"collective"`` (PX4) passes the field to the airframe; ``"climb_rate"``
(ArduCopter, GUID_OPTIONS 0) decodes it as ``(t - 0.5) * 2 * up|down_max_m_s`` and flies that
climb rate through the mock autopilot's own climb loop (``vehicle.mock.controller``), as the
ArduPilot mock does in GUIDED.

Figures (``segment_figures``), the same definitions for the capture and the model:

- ``forward_speed_end_m_s``: mean forward speed (NED velocity on the heading) over the last
  1 s of the first 4 s of ``hold_tilt`` (PX4 holds 4 s, ArduCopter 8 s; the first 4 s compare);
- ``yaw_t63_s`` per yaw step: first time the body yaw rate, less its mean over the 0.3 s
  before the step and smoothed over 5 samples, reaches 63.2 % of the step;
- RMS of the model minus the capture: forward speed (pitch segments), roll angle (roll),
  yaw rate (yaw), climb rate (thrust).

API: ``load_step_capture(path) -> dict[seg, Segment]``, ``replay_segment(segment, params,
thrust_meaning, ...) -> Segment`` (the model's telemetry on the capture's clock),
``segment_figures(segment) -> dict``, ``compare(capture, model) -> dict``.
"""

from __future__ import annotations

import csv
import gzip
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vehicle.dynamics import Quadrotor, QuadrotorParams
from vehicle.mock import controller as nav
from vehicle.state import RateSetpoint

THRUST_MEANINGS = ("collective", "climb_rate")
#: the first seconds of a tilt hold that both autopilots' captures have
COMPARED_HOLD_S = 4.0


@dataclass(frozen=True)
class Segment:
    """One offboard segment: commands and telemetry on the capture's clock (s).

    ``cmd`` (N, 6): t, roll/pitch/yaw rate (rad/s), thrust, phase index into ``phases``;
    ``att`` (M, 4): t, roll, pitch, yaw (rad); ``pv`` (K, 7): t, n, e, d (m), vn, ve, vd
    (m/s); ``rate`` (L, 4): t, p, q, r (rad/s).
    """

    name: str
    phases: tuple[str, ...]
    cmd: np.ndarray
    att: np.ndarray
    pv: np.ndarray
    rate: np.ndarray


def load_step_capture(path: str | Path) -> dict[str, Segment]:
    """Read a trimmed capture (gzip CSV ``t_s,src,seg,phase,a..f``) into its segments."""
    raw: dict[str, dict[str, list[list[float]]]] = {}
    phases: dict[str, list[str]] = {}
    with gzip.open(path, "rt", newline="") as fh:
        for row in csv.DictReader(fh):
            seg = row["seg"]
            table = raw.setdefault(seg, {"cmd": [], "att": [], "pv": [], "rate": []})
            t = float(row["t_s"])
            src = row["src"]
            vals = [float(row[k]) for k in "abcdef" if row.get(k) not in (None, "")]
            if src == "cmd":
                names = phases.setdefault(seg, [])
                if row["phase"] not in names:
                    names.append(row["phase"])
                rates = [math.radians(v) for v in vals[:3]]
                table["cmd"].append([t, *rates, vals[3], float(names.index(row["phase"]))])
            elif src == "att":
                table["att"].append([t, *(math.radians(v) for v in vals[:3])])
            else:
                table[src].append([t, *vals])
    return {
        seg: Segment(
            seg,
            tuple(phases.get(seg, ())),
            *(
                np.array(t[k], dtype=float).reshape(-1, w)
                for k, w in (("cmd", 6), ("att", 4), ("pv", 7), ("rate", 4))
            ),
        )
        for seg, t in raw.items()
    }


def _interp(table: np.ndarray, t: float) -> np.ndarray:
    """Row of ``table`` (time in column 0) linearly interpolated at ``t`` (clamped)."""
    return np.array([np.interp(t, table[:, 0], table[:, j]) for j in range(1, table.shape[1])])


def replay_segment(
    segment: Segment,
    params: QuadrotorParams,
    thrust_meaning: str = "collective",
    climb_up_max_m_s: float = 2.5,
    climb_down_max_m_s: float = 1.5,
    climb_gains: nav.HoldGains | None = None,
) -> Segment:
    """The model's telemetry for ``segment``'s commands, sampled at the capture's times."""
    if thrust_meaning not in THRUST_MEANINGS:
        raise ValueError(
            f"thrust_meaning={thrust_meaning!r} is not allowed: expected one of {THRUST_MEANINGS}"
        )
    gains = climb_gains if climb_gains is not None else nav.HoldGains()
    cmd = segment.cmd
    t0 = cmd[0, 0]
    roll0, pitch0, yaw0 = _interp(segment.att, t0)
    pv0 = _interp(segment.pv, t0)
    quad = Quadrotor(params)
    quad.reset(
        pos_ned_m=(pv0[0], pv0[1], min(pv0[2], -1.0)),
        yaw_rad=yaw0,
        vel_ned_m_s=pv0[3:6],
        roll_rad=roll0,
        pitch_rad=pitch0,
    )
    hover = params.hover_thrust
    dt_max = 1.0 / params.physics_hz
    # every time at which something happens: commands and samples, in order
    sample_times = {
        name: table[:, 0]
        for name, table in (("att", segment.att), ("pv", segment.pv), ("rate", segment.rate))
    }
    out = {
        name: np.zeros((len(times), w))
        for name, times, w in (
            ("att", sample_times["att"], 4),
            ("pv", sample_times["pv"], 7),
            ("rate", sample_times["rate"], 4),
        )
    }
    events = [(t, 0, i) for i, t in enumerate(cmd[:, 0])]
    for kind, name in ((1, "att"), (2, "pv"), (3, "rate")):
        events += [(t, kind, i) for i, t in enumerate(sample_times[name]) if t >= t0]
    events.sort()
    now = t0
    current = cmd[0]
    for t, kind, i in events:
        while now < t - 1e-9:
            h = min(dt_max, t - now)
            quad.advance(
                _setpoint(
                    current,
                    quad,
                    thrust_meaning,
                    hover,
                    gains,
                    climb_up_max_m_s,
                    climb_down_max_m_s,
                ),
                h,
            )
            now += h
        if kind == 0:
            current = cmd[i]
            continue
        s = quad.state
        if kind == 1:
            out["att"][i] = (t, s.roll_rad, s.pitch_rad, s.yaw_rad)
        elif kind == 2:
            out["pv"][i] = (t, *s.pos_ned_m, *s.vel_ned_m_s)
        else:
            out["rate"][i] = (t, s.roll_rate_rad_s, s.pitch_rate_rad_s, s.yaw_rate_rad_s)
    keep = {name: out[name][sample_times[name] >= t0] for name in out}
    return Segment(segment.name, segment.phases, cmd, keep["att"], keep["pv"], keep["rate"])


def _setpoint(
    cmd_row: np.ndarray,
    quad: Quadrotor,
    thrust_meaning: str,
    hover: float,
    gains: nav.HoldGains,
    up_max: float,
    down_max: float,
) -> RateSetpoint:
    p, q, r, thrust = (float(x) for x in cmd_row[1:5])
    if thrust_meaning == "climb_rate":
        t = min(max(thrust, 0.0), 1.0)
        climb = (t - 0.5) * 2.0 * (up_max if t >= 0.5 else down_max)
        thrust = nav.climb_rate_thrust(quad.state, climb, hover, gains)
    return RateSetpoint(p, q, r, thrust)


def _phase_window(segment: Segment, phase: str, nth: int = 0) -> tuple[float, float]:
    """(start, end) of the ``nth`` run of ``phase`` (start = its first command)."""
    idx = segment.phases.index(phase)
    is_phase = segment.cmd[:, 5] == idx
    starts = np.flatnonzero(is_phase & ~np.r_[False, is_phase[:-1]])
    ends = np.flatnonzero(is_phase & ~np.r_[is_phase[1:], False])
    start = segment.cmd[starts[nth], 0]
    nxt = ends[nth] + 1
    end = segment.cmd[nxt, 0] if nxt < len(segment.cmd) else segment.cmd[ends[nth], 0] + 0.02
    return float(start), float(end)


def forward_speed(segment: Segment) -> np.ndarray:
    """(K, 2): t, NED velocity on the heading (yaw interpolated to the pv times)."""
    yaw = np.interp(segment.pv[:, 0], segment.att[:, 0], np.unwrap(segment.att[:, 3]))
    v = segment.pv[:, 4] * np.cos(yaw) + segment.pv[:, 5] * np.sin(yaw)
    return np.column_stack([segment.pv[:, 0], v])


def _mean_between(table: np.ndarray, col: int, start: float, end: float) -> float:
    sel = (table[:, 0] >= start) & (table[:, 0] < end)
    return float(np.mean(table[sel, col])) if sel.any() else math.nan


def _yaw_t63(segment: Segment, start: float, step_rad_s: float) -> float:
    rate = segment.rate
    base = _mean_between(rate, 3, start - 0.3, start)
    sel = (rate[:, 0] >= start) & (rate[:, 0] < start + 2.0)
    r = np.convolve(rate[sel, 3] - base, np.ones(5) / 5.0, mode="same")
    hit = np.flatnonzero(r >= 0.632 * step_rad_s)
    return float(rate[sel, 0][hit[0]] - start) if hit.size else math.nan


def segment_figures(segment: Segment) -> dict[str, float]:
    """The figures of the module docstring that apply to this segment."""
    out: dict[str, float] = {}
    if "hold_tilt" in segment.phases:
        start, _ = _phase_window(segment, "hold_tilt")
        end = start + COMPARED_HOLD_S
        out["forward_speed_end_m_s"] = _mean_between(forward_speed(segment), 1, end - 1.0, end)
    for phase in ("yaw_30dps", "yaw_60dps"):
        if phase in segment.phases:
            start, _ = _phase_window(segment, phase)
            step = segment.cmd[segment.cmd[:, 5] == segment.phases.index(phase), 3][0]
            out[f"{phase}_t63_s"] = _yaw_t63(segment, start, float(step))
    return out


def _rms_on(capture: np.ndarray, model: np.ndarray) -> float:
    n = min(len(capture), len(model))
    return float(np.sqrt(np.mean((capture[:n] - model[:n]) ** 2))) if n else math.nan


def compare(capture: Segment, model: Segment) -> dict[str, float]:
    """Figures of both and the RMS of model minus capture on the segment's main signal."""
    out: dict[str, float] = {}
    fig_c, fig_m = segment_figures(capture), segment_figures(model)
    for key in fig_c:
        out[f"capture_{key}"] = fig_c[key]
        out[f"model_{key}"] = fig_m[key]
    t0 = capture.cmd[0, 0]
    pv_c = capture.pv[capture.pv[:, 0] >= t0]
    if capture.name.startswith("pitch"):
        out["rms_forward_speed_m_s"] = _rms_on(
            forward_speed(pv_seg(capture, pv_c))[:, 1], forward_speed(model)[:, 1]
        )
    if capture.name.startswith("roll"):
        att_c = capture.att[capture.att[:, 0] >= t0]
        out["rms_roll_rad"] = _rms_on(att_c[:, 1], model.att[:, 1])
    if capture.name.startswith("yaw"):
        rate_c = capture.rate[capture.rate[:, 0] >= t0]
        out["rms_yaw_rate_rad_s"] = _rms_on(rate_c[:, 3], model.rate[:, 3])
    if capture.name.startswith("thrust"):
        out["rms_climb_rate_m_s"] = _rms_on(-pv_c[:, 6], -model.pv[:, 6])
    return out


def pv_seg(segment: Segment, pv: np.ndarray) -> Segment:
    """``segment`` with its ``pv`` table replaced (to compare on the same samples)."""
    return Segment(segment.name, segment.phases, segment.cmd, segment.att, pv, segment.rate)
