"""The predictive belief (``belief_model="predictive"``): a motion prior centred on where the
pilot's intention is going, as wide as the learned model of the pilot says it should be.

Per adapted dimension, after tick t's raw stick ``u_t`` and selection ``a_t`` are known:

- **Prediction** (constant velocity, the steady-state Kalman form): the prior of tick t had
  its centre ``p_t``; its residual ``r_t = u_t - p_t`` updates the intention's rate
  ``v += predict_rate_gain * r_t / dt``, and the next centre is ``p_{t+1} = a_t + v dt``.
  With the posterior selector, the selection is then ``p + g (u - p)`` on the grid, with
  the gain ``g = w^2 / (w^2 + sigma_sel^2)`` set by the prior's width ``w``.
- **Learned model of the pilot** (``NoiseModel``): a queue of LWPR models learns, from
  hindsight, how far this pilot's stick strays from the intention it revealed: once the
  ``noise_window`` sticks after tick c are known, the zero-phase (Savitzky-Golay,
  quadratic) smoothing ``L_c`` of the sticks around c is the revealed intention, and the
  sample ``(L_c, |u_c - L_c| sqrt(pi/2))`` (an unbiased estimate of the stick noise's std
  for Gaussian noise) teaches the queue the pilot's stick noise as a function of where the
  stick is.
- **Width follows the confidence**: ``w = predict_std * (noise_ref / sigma_hat) **
  predict_noise_power`` with ``sigma_hat`` the front model's noise at the prediction
  (clipped to ``[predict_std_min, predict_std_max]``): a steady pilot (small noise) gets a
  wide prior, so the selection follows the stick; a shaky one a narrow prior, so it
  follows the prediction. Without learning (``beta = 0``, or a cold model) the width is
  ``predict_std``: a fixed-gain alpha-beta filter on the engine's grid, the ablation.
- **Learned centre** (``predict_centre="learned"``, the default; ``intent.centre``): the
  prior is centred on ``CentreModel``'s prediction, the extrapolation above corrected by an
  online linear predictor of the revealed intention, and (``centre_width="error"``, the
  default) its width is ``centre_width_scale`` times that predictor's learned error; the
  extrapolation then runs with the fixed gain of ``predict_std`` and the noise queue only
  learns when it sizes the prior (``centre_width`` ``noise`` or ``ratio``).
- **Tail**: the belief is ``(1 - predict_tail) N(c; p, w^2) + predict_tail / N``, so a stick
  that leaves the predicted band is followed at once instead of being pulled back.

Pure numpy, deterministic; the state is plain data (``state_dict``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from intent.config import EngineConfig
from intent.model_queue import ModelQueue
from intent.reward import lwpr_params

#: unbiased std estimate of a zero-mean Gaussian from one absolute value: E|d| = sigma sqrt(2/pi)
_ABS_TO_STD = math.sqrt(math.pi / 2.0)
#: smallest noise std the width formula divides by [stick units]
_NOISE_FLOOR = 1e-3


def zero_phase_weights(half_window: int) -> np.ndarray:
    """Savitzky-Golay weights: the centre value of the least-squares quadratic through
    ``2 half_window + 1`` ticks. Zero-phase, and it passes ramps and bends unchanged, so the
    residual of a stick from it is the stick's noise, not the pilot's motion."""
    j = np.arange(-half_window, half_window + 1, dtype=float)
    vander = np.stack([np.ones_like(j), j, j * j], axis=1)
    return np.linalg.pinv(vander)[0]


class NoiseModel:
    """The learned stick noise of the adapted dimensions: one LWPR queue group per dimension,
    one hindsight sample per tick, each model living ``noise_queue_length`` ticks."""

    def __init__(self, cfg: EngineConfig, groups: int) -> None:
        self.cfg = cfg
        self.groups = groups
        self.half = cfg.noise_window
        self.weights = zero_phase_weights(self.half)
        self.queue = ModelQueue(
            cfg.noise_queue_length,
            1,
            groups=groups,
            max_rfs=cfg.lwpr_max_rfs,
            backend=cfg.lwpr_backend,
            **{**lwpr_params(cfg, 1), "init_D": cfg.noise_init_d},
        )
        self._sticks: deque[tuple[float, ...]] = deque(maxlen=2 * self.half + 1)
        self.n_labelled = 0

    def learn(self, sticks: tuple[float, ...]) -> None:
        """Remember this tick's sticks (one per dimension); learn the tick whose future is known."""
        self._sticks.append(tuple(float(v) for v in sticks))
        if len(self._sticks) < self._sticks.maxlen:
            return
        window = np.array(self._sticks)  # (2H + 1, G), oldest first
        revealed = self.weights @ window  # (G,): the intention at the centre tick
        centre = window[self.half]
        X = revealed.reshape(self.groups, 1, 1)
        Y = (np.abs(centre - revealed) * _ABS_TO_STD).reshape(self.groups, 1)
        self.queue.update(X, Y)
        self.n_labelled += 1

    def noise_std(self, group: int, at: float) -> tuple[float | None, int]:
        """The front model's stick noise std at stick value ``at`` (None while it has no
        receptive field there) and its receptive-field count; then rotate after every group."""
        pred = self.queue.predict_front(np.array([[at]]), group=group)
        mean = float(pred.mean[0])
        if pred.n_rfs == 0 or not math.isfinite(mean):
            return None, pred.n_rfs
        return max(mean, _NOISE_FLOOR), pred.n_rfs

    def rotate(self) -> None:
        """Pop the front models and push fresh ones (once per tick, after the predictions)."""
        self.queue.rotate()

    def state_dict(self) -> dict[str, Any]:
        """Plain data from which ``load_state_dict`` continues identically."""
        return {
            "queue": self.queue.to_dict(),
            "sticks": [list(s) for s in self._sticks],
            "n_labelled": self.n_labelled,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict`` output; ValueError if it holds another number of groups."""
        queue = ModelQueue.from_dict(state["queue"], backend=self.cfg.lwpr_backend)
        if queue.groups != self.groups:
            raise ValueError(f"noise model state does not hold {self.groups} dimension(s)")
        self.queue = queue
        self._sticks = deque(
            (tuple(float(v) for v in s) for s in state["sticks"]), maxlen=2 * self.half + 1
        )
        self.n_labelled = int(state["n_labelled"])


def prior_width(cfg: EngineConfig, noise_std: float | None) -> float:
    """The prior's std: ``predict_std`` scaled by the learned noise (fixed without one)."""
    if noise_std is None:
        return cfg.predict_std
    w = cfg.predict_std * (cfg.noise_ref / noise_std) ** cfg.predict_noise_power
    return float(min(max(w, cfg.predict_std_min), cfg.predict_std_max))


def log_predictive_belief(
    candidates: np.ndarray, centre: float, width: float, tail: float
) -> np.ndarray:
    """Unnormalised log of ``(1 - tail) N(c; centre, width^2) + tail / N`` over the candidates
    (finite everywhere: the Gaussian part is taken relative to its peak)."""
    d = (candidates - centre) / width
    gauss = -0.5 * d * d
    if tail <= 0.0:
        return gauss
    n = candidates.shape[0]
    # the Gaussian's peak mass on the grid relative to a uniform one: step / (width sqrt(2 pi))
    step = float(candidates[1] - candidates[0]) if n > 1 else 1.0
    peak = (1.0 - tail) * step / (width * math.sqrt(2.0 * math.pi))
    return np.logaddexp(math.log(peak) + gauss, math.log(tail / n))


#: the prior width at assist_strength 0+ and 1 [stick]: the posterior gain w^2 / (w^2 + s^2)
#: runs from 0.94 (nearly raw) to 0.04 (a time constant of about half a second at 50 Hz)
KNOB_WIDTH_MAX = 0.2
KNOB_WIDTH_MIN = 0.016
#: strength from which the learned centre's correction fades out, reaching 0 at strength 1
KNOB_FADE_FROM = 0.5


def knob_width(strength: float) -> float:
    """The prior std of ``assist_strength``: geometric from ``KNOB_WIDTH_MAX`` at 0 to
    ``KNOB_WIDTH_MIN`` at 1, so equal steps of the knob are equal ratios of the width."""
    return KNOB_WIDTH_MAX * (KNOB_WIDTH_MIN / KNOB_WIDTH_MAX) ** strength


def knob_gain(strength: float, sigma_sel: float) -> float:
    """The posterior gain ``w^2 / (w^2 + sigma_sel^2)`` of ``knob_width(strength)`` (1 at 0:
    the raw stick)."""
    if strength <= 0.0:
        return 1.0
    w2 = knob_width(strength) ** 2
    return w2 / (w2 + sigma_sel * sigma_sel)


def knob_rate_gain(gain: float) -> float:
    """The rate gain that keeps the alpha-beta recurrence of position gain ``gain`` damped:
    Benedict-Bordner, ``beta = alpha^2 / (2 - alpha)``. A fixed rate gain under a falling
    position gain leaves the recurrence underdamped (damping ~ alpha / (2 sqrt(beta))): it
    rings, and the command grows rougher as the knob asks for more smoothing."""
    return gain * gain / (2.0 - gain)


def centre_ramp_width(
    width: float, stick: float, ramp: float, sigma_sel: float, cap: float
) -> float:
    """The prior width near the centre: as ``|stick|`` falls below ``ramp`` the posterior gain
    rises from that of ``width`` to 1 (``g + (1 - g)(1 - |u| / ramp)^2``), so the command has
    caught up with the stick by the time the full-authority rule makes a centred stick select
    zero (a lagging command would otherwise snap to zero there: the knob's heavy end rougher
    than its middle). Capped at ``cap``."""
    a = abs(stick)
    if a >= ramp:
        return width
    s2 = sigma_sel * sigma_sel
    g = width * width / (width * width + s2)
    g += (1.0 - g) * (1.0 - a / ramp) ** 2
    if g >= 1.0:
        return cap
    return min(cap, math.sqrt(g * s2 / (1.0 - g)))


def knob_correction_weight(strength: float) -> float:
    """The share of the learned centre's correction kept at ``strength``: 1 up to
    ``KNOB_FADE_FROM``, then linearly down to 0 at 1 (the heavy end is the plain recurrence)."""
    if strength <= KNOB_FADE_FROM:
        return 1.0
    return max(0.0, (1.0 - strength) / (1.0 - KNOB_FADE_FROM))
