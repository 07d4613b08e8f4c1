"""The three hindsight bases (smoothness, time, orthogonality) of a window (design section 3).

A window of the last ``m`` selected values of one dimension is summarised once
per tick (``summarize_window``); ``evaluate_bases`` then gives the LWPR inputs
of every candidate at once, in stick units:

- ``signed`` (default): ``c - a_t`` (smoothness step), ``c - q`` (offset from
  the quadratic-in-time extrapolation ``q`` of the window to t+1) and the time
  basis; the signed offsets tell which side of the optimum a candidate is on.
- ``squared`` (the paper's statement): the mean squared difference between
  successive actions over the window extended by ``c``, ``(c - q)^2``, and the
  time basis.

The time basis is the inverse of the mean forward speed over the window
extended by the candidate, scaled by the floor so that it lies in (0, 1]:
``speed_floor / max(mean |speed|, speed_floor)``. It is constant across
candidates unless speed is the adapted dimension. With fewer than 3 samples
the extrapolation is the last value; with no history the last value is 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=256)
def extrapolation_weights(n: int) -> np.ndarray:
    """Weights ``w`` (n,): ``w @ window`` is the least-squares quadratic through it, one step on.

    For n < 3 the extrapolation is constant (the last value).
    """
    w = np.zeros(n)
    if n == 0:
        return w
    if n < 3:
        w[-1] = 1.0
        w.setflags(write=False)
        return w
    t = np.arange(n + 1, dtype=float)
    tau = (t - (n - 1) / 2.0) / max(n - 1, 1)  # centred and scaled for conditioning
    vander = np.stack([np.ones(n), tau[:n], tau[:n] ** 2], axis=1)
    at_next = np.array([1.0, tau[n], tau[n] ** 2])
    w = at_next @ np.linalg.pinv(vander)
    w.setflags(write=False)
    return w


@dataclass(frozen=True)
class WindowSummary:
    """One dimension's window as the bases need it: last, extrapolation, smoothness, speed."""

    last: float
    extrapolated: float
    sq_diff_sum: float
    n_steps: int
    speed_abs_sum: float
    n_speed: int
    last_speed_abs: float


def summarize_window(values: np.ndarray, speeds: np.ndarray) -> WindowSummary:
    """Summarise one dimension's window ``values`` (n,), oldest first, with its ``speeds`` (n,)."""
    n = int(values.shape[0])
    if n == 0:
        return WindowSummary(0.0, 0.0, 0.0, 0, 0.0, 0, 0.0)
    diffs = np.diff(values)
    abs_speeds = np.abs(speeds)
    return WindowSummary(
        last=float(values[-1]),
        extrapolated=float(extrapolation_weights(n) @ values),
        sq_diff_sum=float(diffs @ diffs),
        n_steps=n - 1,
        speed_abs_sum=float(abs_speeds.sum()),
        n_speed=n,
        last_speed_abs=float(abs_speeds[-1]),
    )


def n_inputs(candidate_input: bool) -> int:
    """Number of LWPR inputs per candidate: the three bases, plus the candidate itself if asked."""
    return 4 if candidate_input else 3


def evaluate_bases(
    summary: WindowSummary,
    candidates: np.ndarray,
    *,
    form: str = "signed",
    is_speed: bool = False,
    speed_floor: float = 0.05,
    candidate_input: bool = False,
) -> np.ndarray:
    """LWPR inputs (K, 3 or 4) of all ``candidates`` (K,) for t+1 given the window ``summary``.

    ``is_speed`` says the candidates are speeds, so the time basis varies with
    them; otherwise the candidate keeps the last speed.
    """
    c = np.asarray(candidates, dtype=float)
    out = np.empty((c.shape[0], n_inputs(candidate_input)))
    step = c - summary.last
    offset = c - summary.extrapolated
    if form == "signed":
        out[:, 0] = step
        out[:, 1] = offset
    elif form == "squared":
        out[:, 0] = (summary.sq_diff_sum + step * step) / (summary.n_steps + 1)
        out[:, 1] = offset * offset
    else:
        raise ValueError(f"form={form!r} is not allowed: expected one of 'signed', 'squared'")
    n = summary.n_speed + 1
    if is_speed:
        mean_speed = (summary.speed_abs_sum + np.abs(c)) / n
        out[:, 2] = speed_floor / np.maximum(mean_speed, speed_floor)
    else:
        mean_speed = (summary.speed_abs_sum + summary.last_speed_abs) / n
        out[:, 2] = speed_floor / max(mean_speed, speed_floor)
    if candidate_input:
        out[:, 3] = c
    return out
