"""Evaluation metrics: joystick steering entropy, path error, lap time, intent-change latency.

Steering entropy follows Nakayama, Futami, Nakamura and Boer (1999), "Development
of a steering entropy method for evaluating driver workload", SAE 1999-01-0892:

1. resample the steering signal to 150 ms steps (linear interpolation here);
2. predict each sample from the previous three by a second-order Taylor
   expansion, ``p(n) = 2.5 x(n-1) - 2 x(n-2) + 0.5 x(n-3)``, and take the
   prediction errors ``e(n) = x(n) - p(n)``;
3. ``alpha`` is the 90th percentile of ``|e|`` of a *baseline* (in this project
   the ``raw`` condition of the same trial set), so conditions share one alpha;
4. histogram the errors into 9 bins with edges at ±0.5α, ±α, ±2.5α, ±5α (open
   outer bins) and return the entropy ``-Σ p log_9 p`` (0 = perfectly
   predictable, 1 = uniform over the bins).

With alpha taken from the signal itself, the value depends only on the shape of
the error distribution (a pure sine gives about 0.63, white noise about 0.54),
which is why it is only comparable across conditions through a shared alpha.

Pure numpy, no clock: times come in as arguments.
"""

from __future__ import annotations

import numpy as np

JSE_RESAMPLE_S = 0.150
JSE_ALPHA_PERCENTILE = 90.0
_BIN_EDGE_FACTORS = np.array([0.5, 1.0, 2.5, 5.0])  # the positive edges; bins are symmetric


def resample_uniform(signal: np.ndarray, dt_s: float, step_s: float = JSE_RESAMPLE_S) -> np.ndarray:
    """Linearly interpolate a uniformly sampled signal (period ``dt_s``) onto a ``step_s`` grid."""
    x = np.asarray(signal, dtype=float).ravel()
    if dt_s <= 0.0 or step_s <= 0.0:
        raise ValueError(f"dt_s={dt_s!r} and step_s={step_s!r} must be > 0")
    if x.size < 2:
        return x.copy()
    t = np.arange(x.size) * dt_s
    grid = np.arange(0.0, t[-1] + 1e-12, step_s)
    return np.interp(grid, t, x)


def taylor_prediction_errors(samples: np.ndarray) -> np.ndarray:
    """Errors of the second-order Taylor prediction ``2.5x(n-1) - 2x(n-2) + 0.5x(n-3)``.

    ``samples`` are already on the JSE grid; returns ``len(samples) - 3`` errors.
    """
    x = np.asarray(samples, dtype=float).ravel()
    if x.size < 4:
        return np.zeros(0)
    predicted = 2.5 * x[2:-1] - 2.0 * x[1:-2] + 0.5 * x[:-3]
    return x[3:] - predicted


def jse_errors(signal: np.ndarray, dt_s: float, step_s: float = JSE_RESAMPLE_S) -> np.ndarray:
    """Resample ``signal`` to the JSE grid and return its Taylor prediction errors."""
    return taylor_prediction_errors(resample_uniform(signal, dt_s, step_s))


def jse_alpha(
    baseline: np.ndarray | list[np.ndarray], dt_s: float, step_s: float = JSE_RESAMPLE_S
) -> float:
    """Alpha of the baseline: the 90th percentile of its absolute prediction errors.

    ``baseline`` may be one signal or a list of signals (e.g. every trial of the
    raw condition), whose errors are pooled.
    """
    signals = baseline if isinstance(baseline, list | tuple) else [baseline]
    errors = np.concatenate([jse_errors(s, dt_s, step_s) for s in signals] + [np.zeros(0)])
    if errors.size == 0:
        raise ValueError("baseline too short for JSE: need at least 4 samples on the 150 ms grid")
    return float(np.percentile(np.abs(errors), JSE_ALPHA_PERCENTILE))


def entropy_of_errors(errors: np.ndarray, alpha: float) -> float:
    """Nakayama's 9-bin entropy (log base 9) of prediction ``errors`` for a given ``alpha``.

    A zero alpha (a perfectly predictable baseline) puts every nonzero error in
    an outer bin; the result is always finite and in [0, 1].
    """
    e = np.asarray(errors, dtype=float).ravel()
    if e.size == 0:
        return 0.0
    if not np.isfinite(alpha) or alpha < 0.0:
        raise ValueError(f"alpha={alpha!r} must be a finite number >= 0")
    # ring 0 is |e| <= 0.5α (the centre bin), ring r holds edge[r-1] < |e| <= edge[r], ring 4 is
    # the open outer bin; the sign of e picks the side, so bin = 4 ± ring (0..8)
    rings = np.searchsorted(_BIN_EDGE_FACTORS * alpha, np.abs(e), side="left")
    bins = 4 + np.sign(e).astype(int) * rings
    counts = np.bincount(bins, minlength=9).astype(float)
    p = counts[counts > 0] / e.size
    return float(max(0.0, -np.sum(p * np.log(p)) / np.log(9.0)))


def stick_and_command_jse(
    stick: np.ndarray, command: np.ndarray, dt_s: float
) -> tuple[float, float]:
    """JSE of the pilot's ``stick`` and of the ``command`` flown, both on the stick's alpha.

    One alpha for both puts the command's entropy on the pilot's own error scale, so a lower
    command JSE than stick JSE is smoothing the assistance did (the flight report and
    ``teleopd sim``'s summary both show this pair).
    """
    stick_errors = jse_errors(stick, dt_s)
    alpha = (
        float(np.percentile(np.abs(stick_errors), JSE_ALPHA_PERCENTILE))
        if stick_errors.size
        else 0.0
    )
    return (
        entropy_of_errors(stick_errors, alpha),
        entropy_of_errors(jse_errors(command, dt_s), alpha),
    )


def steering_entropy(
    signal: np.ndarray, dt_s: float, alpha: float | None = None, step_s: float = JSE_RESAMPLE_S
) -> float:
    """JSE of ``signal`` sampled every ``dt_s``; ``alpha`` from a baseline (default: itself)."""
    errors = jse_errors(signal, dt_s, step_s)
    if alpha is None:
        alpha = float(np.percentile(np.abs(errors), JSE_ALPHA_PERCENTILE)) if errors.size else 0.0
    return entropy_of_errors(errors, alpha)


def path_rms_m(distances_m: np.ndarray) -> float:
    """Root-mean-square of distances to the path (one per tick)."""
    d = np.asarray(distances_m, dtype=float).ravel()
    if d.size == 0:
        return 0.0
    return float(np.sqrt(np.mean(d * d)))


def lap_time_s(progress_m: np.ndarray, dt_s: float, length_m: float) -> float:
    """Time at which the path progress first reaches ``length_m`` (inf if never)."""
    p = np.asarray(progress_m, dtype=float).ravel()
    reached = np.nonzero(p >= length_m)[0]
    if reached.size == 0:
        return float("inf")
    return float((reached[0] + 1) * dt_s)


def intended_steps(intended: np.ndarray, min_step: float = 0.2) -> np.ndarray:
    """Indices where the intended signal jumps by at least ``min_step`` between two ticks."""
    x = np.asarray(intended, dtype=float).ravel()
    if x.size < 2:
        return np.zeros(0, dtype=int)
    return np.nonzero(np.abs(np.diff(x)) >= min_step)[0] + 1


def intent_change_latency_ticks(
    intended: np.ndarray, selected: np.ndarray, min_step: float = 0.2, fraction: float = 0.9
) -> np.ndarray:
    """Ticks from each step in ``intended`` until ``selected`` covers ``fraction`` of the step.

    A step at tick ``k`` goes from ``intended[k-1]`` to ``intended[k]``; the
    latency is the first ``j >= k`` with ``selected[j]`` past
    ``intended[k-1] + fraction * (intended[k] - intended[k-1])``, minus ``k``.
    Steps the selection never completes before the next step are left out
    (censored). Returns an int array, one entry per completed step.
    """
    x = np.asarray(intended, dtype=float).ravel()
    y = np.asarray(selected, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"intended {x.shape} and selected {y.shape} must have the same shape")
    steps = intended_steps(x, min_step)
    if steps.size == 0:  # a constant intention (a held speed stick, say) has no step to time
        return np.zeros(0, dtype=int)
    ends = np.append(steps[1:], x.size)
    latencies = []
    for k, end in zip(steps, ends, strict=True):
        delta = x[k] - x[k - 1]
        target = x[k - 1] + fraction * delta
        window = y[k:end]
        reached = np.nonzero(np.sign(delta) * (window - target) >= 0.0)[0]
        if reached.size:
            latencies.append(int(reached[0]))
    return np.asarray(latencies, dtype=int)
