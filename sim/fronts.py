"""The filters' fronts: which settings of the sweeps are not dominated, and how a condition
stands against them.

A point is (path RMS, JSE), both lower-is-better; the engine is judged against the union of
the LPF, 1€ and alpha-beta sweeps' points (docs/evaluation.md, "How it is measured"). The
yaw verdict uses the commanded yaw rate's JSE and the 2-D path RMS, the three-axis verdict
(``sim.axes``) the JSE summed over the axes and the 3-D path RMS: one computation, two pairs
of keys. Pure computation.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points of (path_rms, jse) pairs (both lower-is-better)."""
    front = []
    for i, (x, y) in enumerate(points):
        dominated = any(
            (x2 <= x and y2 <= y) and (x2 < x or y2 < y)
            for j, (x2, y2) in enumerate(points)
            if j != i
        )
        if not dominated:
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def judge_against_sweeps(
    conditions: dict[str, Any],
    sweeps: dict[str, list[dict[str, Any]]],
    jse_key: str = "jse_cmd",
    rms_key: str = "path_rms_m",
) -> dict[str, Any]:
    """Per condition: the sweep settings that dominate it (both a lower mean ``jse_key`` and a
    lower mean ``rms_key``), and the union front's JSE at its path error. The yaw verdict uses
    the commanded yaw rate's JSE and the 2-D path RMS; the three-axis verdict (``sim.axes``)
    the JSE summed over the axes and the 3-D path RMS."""
    settings = [(fam, s) for fam, rows in sweeps.items() for s in rows]
    out = {}
    for name, c in conditions.items():
        rms = float(np.mean(c[rms_key]))
        jse = float(np.mean(c[jse_key]))
        dominated_by = [
            {"filter": fam, "params": s["params"], jse_key: s[jse_key], rms_key: s[rms_key]}
            for fam, s in settings
            if s[jse_key] < jse and s[rms_key] < rms
        ]
        at_or_below = [s[jse_key] for _, s in settings if s[rms_key] <= rms]
        front_jse = min(at_or_below) if at_or_below else None
        out[name] = {
            f"mean_{jse_key}": jse,
            f"mean_{rms_key}": rms,
            "dominated_by": dominated_by,
            "front_jse_at_path_rms": front_jse,
            # relative gap below the front; undefined where the front is (near) zero JSE
            "below_front_by": None
            if front_jse is None or front_jse < 0.01
            else (front_jse - jse) / front_jse,
        }
    return out
