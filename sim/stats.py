"""Paired comparisons of trial sets: win counts and a bootstrap interval of the ratio of means.

Path RMS varies a lot from trial to trial, so a difference of means alone says little; trial i
of every condition shares the seed i (pilot and engine), so conditions compare pair by pair.
``paired_comparison(a, b)`` gives how many pairs ``a`` is lower in, the ratio of the means
``mean(a) / mean(b)`` and its 95 % percentile bootstrap interval over resampled pairs (a
seeded generator: the same inputs give the same interval). Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

BOOTSTRAP_DRAWS = 2000


def paired_comparison(
    a: Sequence[float], b: Sequence[float], *, draws: int = BOOTSTRAP_DRAWS, seed: int = 0
) -> dict[str, Any]:
    """Wins of ``a`` over ``b`` (lower is better), ``mean(a) / mean(b)`` and its 95 % CI."""
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size == 0:
        raise ValueError(
            f"paired samples must be two equal, non-empty 1-d sets: {x.shape}, {y.shape}"
        )
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    out: dict[str, Any] = {"wins": int(np.sum(x < y)), "pairs": int(x.size)}
    if x.size == 0 or np.mean(y) <= 0.0:
        out.update(ratio=None, ci95=None)
        return out
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(draws, x.size))
    den = y[idx].mean(axis=1)
    ratios = x[idx].mean(axis=1) / np.where(den > 0.0, den, np.nan)
    lo, hi = np.nanpercentile(ratios, [2.5, 97.5])
    out.update(ratio=float(np.mean(x) / np.mean(y)), ci95=[float(lo), float(hi)])
    return out
