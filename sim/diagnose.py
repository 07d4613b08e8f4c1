"""What the model knows: how well each signal predicts the pilot's noise-free intention.

``prediction_errors(results, ahead_ticks)`` takes closed-loop trials (``sim.runner``) and
measures, per tick t, how well each predictor known at t predicts the simulated pilot's
held, noise-free intended yaw stick (``TrialResult.intended_yaw``) at t + h, for every
horizon h in ``ahead_ticks`` (the next tick, and 150 ms ahead):

- ``last_selection``: the yaw stick selected at t (what a hold or a low-pass bets on);
- ``raw_stick``: the pilot's raw yaw stick at t;
- ``alpha_beta``: the alpha-beta (constant-velocity) estimate of the raw stick at t
  (``intent.filters.AlphaBetaFilter``, the condition's default gains), and
  ``alpha_beta_extrapolated``: that estimate extrapolated h ticks with its rate;
- ``belief_mean`` and ``belief_mode``: the engine's belief over t+1's primitives (its mean,
  and the available primitive of highest belief);
- ``learned_centre``: the engine's learned centre (``intent.centre.CentreModel`` with the
  engine's default keys) run on the trial's raw yaw stick on top of that alpha-beta
  extrapolation: its one-tick prediction, learned online from hindsight, used as it is for
  every horizon.

Errors are in stick units: the RMS over a trial's ticks, then the mean over trials (and
each trial's value). If the belief predicts no better than the last selection, the learned
part has nothing to add to a hold or a low-pass. Pure computation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from intent.centre import CentreModel
from intent.config import YAW, EngineConfig
from intent.filters import FILTER_DEFAULTS, AlphaBetaFilter
from sim.runner import TrialResult

PREDICTORS = (
    "last_selection",
    "raw_stick",
    "alpha_beta",
    "alpha_beta_extrapolated",
    "belief_mean",
    "belief_mode",
    "learned_centre",
)


def horizon_ticks(rate_hz: float, ahead_s: float = 0.15) -> tuple[int, int]:
    """The diagnostic's horizons: the next tick and ``ahead_s`` (rounded to whole ticks)."""
    return (1, max(1, int(round(ahead_s * rate_hz))))


def _predictions(r: TrialResult, h: int) -> dict[str, np.ndarray]:
    """Every predictor's value at each tick t for the intention at t + h."""
    stick = r.stick[:, YAW]
    ab = AlphaBetaFilter(r.dt_s, **FILTER_DEFAULTS["alpha_beta"])
    centre = CentreModel.from_config(EngineConfig())
    est = np.empty(stick.size)
    ahead = np.empty(stick.size)
    learned = np.empty(stick.size)
    for k, u in enumerate(stick):
        est[k] = ab(np.array([u]))[0]
        ahead[k] = float(np.clip(ab.predict(h * r.dt_s)[0], -1.0, 1.0))
        nxt = float(np.clip(ab.predict(r.dt_s)[0], -1.0, 1.0))
        learned[k] = float(np.clip(centre.observe(float(u), nxt), -1.0, 1.0))
    return {
        "last_selection": r.selected[:, YAW],
        "raw_stick": stick,
        "alpha_beta": est,
        "alpha_beta_extrapolated": ahead,
        "belief_mean": r.belief_mean,
        "belief_mode": r.belief_mode,
        "learned_centre": learned,
    }


def prediction_errors(results: list[TrialResult], ahead_ticks: tuple[int, ...]) -> dict[str, Any]:
    """Per predictor and horizon: mean over trials of the RMS error against the intention."""
    out: dict[str, Any] = {"ahead_ticks": list(ahead_ticks), "rms": {}, "per_trial": {}}
    for name in PREDICTORS:
        out["rms"][name] = {}
        out["per_trial"][name] = {}
    for h in ahead_ticks:
        per: dict[str, list[float]] = {name: [] for name in PREDICTORS}
        for r in results:
            if r.n_ticks <= h:
                continue
            target = r.intended_yaw[h:]
            for name, pred in _predictions(r, h).items():
                err = pred[:-h] - target
                per[name].append(float(np.sqrt(np.mean(err * err))))
        for name in PREDICTORS:
            out["per_trial"][name][str(h)] = per[name]
            out["rms"][name][str(h)] = float(np.mean(per[name])) if per[name] else None
    return out


def format_diagnostic(diagnostic: dict[str, Any], dt_s: float) -> str:
    """A table per condition: RMS prediction error of each predictor at each horizon."""
    lines = []
    for cond, d in diagnostic.items():
        hs = d["ahead_ticks"]
        head = "".join(f"{f'+{h} ({h * dt_s * 1000:.0f} ms)':>16}" for h in hs)
        lines.append(f"-- diagnostic {cond}: RMS error vs the intended yaw stick --")
        lines.append(f"   {'predictor':<24}{head}")
        for name, by_h in d["rms"].items():
            cells = "".join(
                f"{by_h[str(h)]:16.4f}" if by_h[str(h)] is not None else f"{'-':>16}" for h in hs
            )
            lines.append(f"   {name:<24}{cells}")
    return "\n".join(lines)
