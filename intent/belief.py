"""The belief over one dense set (paper Eq. 2, design section 5) and its available set.

``log w_n = beta * mu_n + beta^2 * s_n^2 / 2 + log prior_n``, normalised with
log-sum-exp: the first two terms are the expectation of a Boltzmann-rational
choice ``exp(beta R)`` under ``R ~ N(mu_n, s_n^2)``. Candidates the front model
does not cover with a trustworthy field (or predicts non-finitely) contribute
no likelihood, so a cold model leaves the belief equal to the prior. The mean
is clipped to the label range [0, 1] and the confidence to ``conf_cap``, so no
extrapolation can dominate. The available set is a systematic (low-variance)
resampling of ``(1 - eps) w + eps / N`` plus the extremes and the zero.
"""

from __future__ import annotations

import numpy as np


def log_likelihood(
    mean: np.ndarray, conf: np.ndarray, trusted: np.ndarray, beta: float, conf_cap: float
) -> np.ndarray:
    """Log of the expected Boltzmann likelihood per candidate; 0 where the model is not trusted."""
    if beta == 0.0:
        return np.zeros(mean.shape[0])
    ok = trusted & np.isfinite(mean) & np.isfinite(conf)
    mu = np.clip(np.where(ok, mean, 0.0), 0.0, 1.0)
    s = np.clip(np.where(ok, conf, 0.0), 0.0, conf_cap)
    return np.where(ok, beta * mu + 0.5 * (beta * s) ** 2, 0.0)


def log_prior(
    candidates: np.ndarray, last: float | None, prior: str, prior_std: float
) -> np.ndarray:
    """Log motion prior: Gaussian around the last selected value, or uniform (or no history)."""
    if prior == "uniform" or last is None:
        return np.zeros(candidates.shape[0])
    d = (candidates - last) / prior_std
    return -0.5 * d * d


def normalize_log(log_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Log-sum-exp normalisation: (weights, log_weights), finite, non-negative, sum 1."""
    top = float(np.max(log_w))
    shifted = log_w - top
    weights = np.exp(shifted)
    total = float(weights.sum())  # >= 1: the maximum contributes exp(0)
    weights /= total
    return weights, shifted - np.log(total)


def systematic_counts(weights: np.ndarray, n_draws: int, eps: float, offset: float) -> np.ndarray:
    """How often each candidate is drawn by systematic resampling of ``(1 - eps) w + eps/N``.

    ``offset`` in [0, 1) is the one uniform draw of systematic resampling; it
    is kept away from the ends so that equal weights give every candidate
    exactly ``n_draws / N`` draws whatever the rounding of the cumulative sum.
    """
    n = weights.shape[0]
    mixed = (1.0 - eps) * weights + eps / n
    cum = np.cumsum(mixed)
    cum *= n_draws / cum[-1]
    u = min(max(offset, 1e-9), 1.0 - 1e-9)
    marks = np.floor(cum + u)  # draw positions u, u+1, ... fall below cum
    marks[-1] = n_draws + np.floor(u)  # total exactly n_draws
    counts = np.diff(marks, prepend=np.floor(u))
    return counts.astype(np.int64)


def available_indices(counts: np.ndarray, always: np.ndarray) -> np.ndarray:
    """Sorted unique drawn indices plus the ``always`` ones (extremes and zero)."""
    mask = counts > 0
    mask[always] = True
    return np.flatnonzero(mask)


def belief_moments(values: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """Mean and standard deviation of the belief over the candidate values."""
    mean = float(weights @ values)
    var = float(weights @ (values - mean) ** 2)
    return mean, float(np.sqrt(max(var, 0.0)))
