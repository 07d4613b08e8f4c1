"""Per-axis figures of a closed-loop trial set: speed, yaw rate and climb.

The experiment's yaw-only figures (``sim.experiment``) stay as they are; this module adds,
from the per-axis records of ``sim.runner.TrialResult``:

- per trial: the JSE of each commanded axis (forward speed m/s, yaw rate rad/s, climb rate
  m/s), each with its own alpha from the pooled ``raw`` trials of the set
  (``axis_alphas``), their sum ``jse_sum``, the 3-D path RMS and the height RMS;
- per condition: the intent-change latency of each axis (held intention against the
  selection, as for yaw);
- the three-axis verdict (``judge_3d``, ``targets_3d``): the sweep settings that dominate
  a condition in (mean ``jse_sum``, mean 3-D path RMS); the issue's targets for ``adaptive``
  (every axis's JSE below raw's in >= 90 % of the paired trials, 3-D path RMS <= 1.1x raw's,
  not dominated); and, when the set also flew ``adaptive_yaw`` (the same engine adapting yaw
  only), each axis's JSE of ``adaptive`` against it, pair by pair.

Pure numpy on finished trials; no clock.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from intent.metrics import intent_change_latency_ticks, jse_alpha, path_rms_m, steering_entropy
from sim.fronts import judge_against_sweeps
from sim.stats import paired_comparison

AXES = ("speed", "yaw", "climb")
#: the summary's per-trial key of each axis's JSE (yaw keeps the experiment's ``jse_cmd``)
JSE_KEYS = {"speed": "jse_speed", "yaw": "jse_cmd", "climb": "jse_climb"}
#: share of paired trials in which every axis's JSE must be below raw's
WIN_SHARE = 0.9
#: largest 3-D path RMS against raw's that the target allows
PATH_RATIO_MAX = 1.1


def axis_alphas(raw_results: list[Any], dt_s: float) -> dict[str, float]:
    """Alpha of each commanded axis from the pooled raw trials."""
    return {
        axis: jse_alpha([r.cmd_axes[:, i] for r in raw_results], dt_s)
        for i, axis in enumerate(AXES)
    }


def axis_trial_metrics(r: Any, alphas: dict[str, float]) -> dict[str, float]:
    """``jse_speed``, ``jse_climb``, ``jse_sum`` (all three axes), 3-D path and height RMS."""
    jse = {
        axis: steering_entropy(r.cmd_axes[:, i], r.dt_s, alphas[axis])
        for i, axis in enumerate(AXES)
    }
    return {
        "jse_speed": jse["speed"],
        "jse_climb": jse["climb"],
        "jse_sum": float(sum(jse.values())),
        "path_rms_3d_m": path_rms_m(r.distance_3d_m),
        "height_rms_m": path_rms_m(r.height_error_m),
    }


def axis_latency(results: list[Any], min_step: float) -> dict[str, dict[str, Any]]:
    """Per axis: median intent-change latency (ticks) pooled over trials, and the step count."""
    out = {}
    for i, axis in enumerate(AXES):
        lat = [
            intent_change_latency_ticks(r.intended_stick[:, i], r.selected[:, i], min_step)
            for r in results
        ]
        pooled = np.concatenate(lat + [np.zeros(0, dtype=int)])
        out[axis] = {
            "median": float(np.median(pooled)) if pooled.size else None,
            "steps": int(pooled.size),
        }
    return out


def judge_3d(conditions: dict[str, Any], sweeps: dict[str, list[dict[str, Any]]]) -> dict:
    """Per condition: the sweep settings with both a lower mean ``jse_sum`` and 3-D path RMS,
    and the union front's summed JSE at its 3-D path error (``sim.fronts``)."""
    return judge_against_sweeps(conditions, sweeps, jse_key="jse_sum", rms_key="path_rms_3d_m")


def _wins(a: list[float], b: list[float]) -> int:
    return sum(1 for x, y in zip(a, b, strict=True) if x < y)


def targets_3d(summary: dict[str, Any], name: str = "adaptive") -> dict[str, Any] | None:
    """The issue's three-axis targets for ``name`` against ``raw`` (and the sweeps, if flown)."""
    conds = summary["conditions"]
    if name not in conds or "raw" not in conds:
        return None
    a, r = conds[name], conds["raw"]
    trials = len(a["jse_cmd"])
    need = math.ceil(WIN_SHARE * trials)
    wins = {axis: _wins(a[key], r[key]) for axis, key in JSE_KEYS.items()}
    ratio = float(np.mean(a["path_rms_3d_m"]) / max(np.mean(r["path_rms_3d_m"]), 1e-12))
    judged = (summary.get("pareto_3d") or {}).get(name)
    dominated = None if judged is None else len(judged["dominated_by"])
    return {
        "condition": name,
        "trials": trials,
        "jse_wins_vs_raw": wins,
        "path_rms_3d_ratio_vs_raw": ratio,
        "height_rms_ratio_vs_raw": float(
            np.mean(a["height_rms_m"]) / max(np.mean(r["height_rms_m"]), 1e-12)
        ),
        "dominated_by": dominated,
        "met": bool(
            all(w >= need for w in wins.values())
            and ratio <= PATH_RATIO_MAX
            and dominated is not None
            and dominated == 0
        ),
    }


def adapt_all_vs_yaw(
    conditions: dict[str, Any], name: str = "adaptive", other: str = "adaptive_yaw"
) -> dict[str, Any] | None:
    """Each axis's JSE, and the 3-D path RMS, of ``name`` against ``other``, pair by pair."""
    if name not in conditions or other not in conditions:
        return None
    a, b = conditions[name], conditions[other]
    keys = {
        **{f"jse_{axis}": key for axis, key in JSE_KEYS.items()},
        "path_rms_3d_m": "path_rms_3d_m",
    }
    return {label: paired_comparison(a[key], b[key]) for label, key in keys.items()}


def format_axes_table(summary: dict[str, Any]) -> str:
    """Per-axis means of every condition, and the three-axis verdict, for stderr."""
    lines = [
        f"{'condition':<20} {'JSE speed':>9} {'JSE yaw':>8} {'JSE climb':>9} {'JSE sum':>8} "
        f"{'3-D RMS m':>9} {'height m':>8} {'latency s/y/c':>14}"
    ]
    for name, c in summary["conditions"].items():
        lat = summary.get("intent_change_latency_axes", {}).get(name, {})
        cells = "/".join(
            "-" if lat.get(axis, {}).get("median") is None else f"{lat[axis]['median']:g}"
            for axis in AXES
        )
        lines.append(
            f"{name:<20} {np.mean(c['jse_speed']):9.3f} {np.mean(c['jse_cmd']):8.3f} "
            f"{np.mean(c['jse_climb']):9.3f} {np.mean(c['jse_sum']):8.3f} "
            f"{np.mean(c['path_rms_3d_m']):9.3f} {np.mean(c['height_rms_m']):8.3f} {cells:>14}"
        )
    t = summary.get("targets_3d")
    if t:
        wins = ", ".join(f"{axis} {w}/{t['trials']}" for axis, w in t["jse_wins_vs_raw"].items())
        lines.append(
            f"three-axis target ({t['condition']} vs raw): JSE lower in {wins}; 3-D path RMS "
            f"x{t['path_rms_3d_ratio_vs_raw']:.3f}; dominated by {t['dominated_by']} "
            f"-> {'MET' if t['met'] else 'NOT met'}"
        )
    for label, p in (summary.get("adapt_all_vs_yaw") or {}).items():
        ratio = "-" if p["ratio"] is None else f"x{p['ratio']:.3f}"
        lines.append(f"adaptive vs adaptive_yaw, {label}: lower {p['wins']}/{p['pairs']}, {ratio}")
    return "\n".join(lines)
