"""The learned centre of the predictive belief: where this pilot's intention goes next.

``CentreModel`` learns, online and from hindsight, a linear predictor of the intention the
pilot will reveal at the next tick, from what is known now: the last ``centre_taps`` raw
sticks, each taken as its offset from the constant-velocity (alpha-beta) extrapolation
``x`` of the stick. Its prediction is ``x + theta . d`` with ``d_k = u_{t-k} - x``, so a cold
model (``theta = 0``) predicts the extrapolation itself, and the prediction moves with the
stick's level without a bias term.

- **Label** (hindsight): once ``centre_label_half`` sticks after tick c are known, the
  zero-phase Gaussian smoothing ``L_c`` (std ``centre_label_sigma`` ticks) of the sticks
  around c is the intention the pilot revealed at c. The sample pairs the features known at
  c - 1 with ``L_c - x_{c-1}``: a one-tick-ahead prediction of the revealed intention.
- **Learner**: recursive least squares with exponential forgetting (``centre_forgetting``,
  a memory of ``1 / (1 - lambda)`` ticks). It is the closed form of what one LWPR
  receptive field covering the whole input space computes with full PLS projections and
  forgetting (Vijayakumar et al. 2005, section 3): the best predictor here is linear (a
  Wiener filter of the stick, whose coefficients depend on this pilot's motion and tremor
  spectra), so local models and a learned distance metric over 16 inputs would buy nothing
  at many times the cost. The covariance is bounded (trace at most ``_P_TRACE_MAX``), so a
  still stick, which excites nothing, cannot wind it up.
- **Confidence**: the forgetting mean of the squared one-tick prediction error against the
  labels, ``error_var``; the belief's width follows it.

Pure numpy, deterministic, no clock; the state is plain data (``state_dict``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from intent.config import EngineConfig

#: largest trace of the RLS covariance (bounds the gain after a long still stick)
_P_TRACE_MAX = 1e4
#: RLS regularisation: the initial covariance is I / _DELTA (a weak pull of theta to 0)
_DELTA = 0.01
#: initial error variance of the prediction before any label [stick^2]
_ERROR_VAR_INIT = 0.05**2


def gaussian_weights(sigma_ticks: float, half_window: int) -> np.ndarray:
    """Normalised zero-phase Gaussian weights over ``2 half_window + 1`` ticks."""
    j = np.arange(-half_window, half_window + 1, dtype=float)
    w = np.exp(-0.5 * (j / sigma_ticks) ** 2)
    return w / w.sum()


class CentreModel:
    """Online hindsight-trained linear predictor of one dimension's next revealed intention."""

    def __init__(
        self,
        taps: int,
        forgetting: float,
        label_sigma: float,
        label_half: int,
        smoothness: float = 0.0,
    ) -> None:
        self.taps = taps
        self.forgetting = forgetting
        self.label_half = label_half
        self.smooth_w = math.sqrt(smoothness)
        self.weights = gaussian_weights(label_sigma, label_half)
        self.theta = np.zeros(taps)
        self.P = np.eye(taps) / _DELTA
        self.error_var = _ERROR_VAR_INIT
        self.n_labelled = 0
        self._sticks: deque[float] = deque(maxlen=max(taps, 2 * label_half + 1))
        # (features, extrapolation) of the last label_half + 1 ticks, oldest first: at tick t
        # the oldest is t - 1 - label_half, the tick before the newest label's centre
        self._pending: deque[tuple[np.ndarray, float]] = deque(maxlen=max(label_half + 1, 3))

    @classmethod
    def from_config(cls, cfg: EngineConfig) -> CentreModel:
        """The centre model of one adapted dimension with ``cfg``'s ``centre_*`` keys (the
        label window is three label stds either side)."""
        return cls(
            cfg.centre_taps,
            cfg.centre_forgetting,
            cfg.centre_label_sigma,
            int(math.ceil(3.0 * cfg.centre_label_sigma)),
            cfg.centre_smoothness,
        )

    def features(self, extrapolation: float) -> np.ndarray | None:
        """The offsets of the last ``taps`` sticks from ``extrapolation`` (None while fewer)."""
        if len(self._sticks) < self.taps:
            return None
        recent = np.fromiter(
            (self._sticks[-1 - k] for k in range(self.taps)), dtype=float, count=self.taps
        )
        return recent - extrapolation

    def observe(self, stick: float, extrapolation: float) -> float:
        """Take tick t's stick and the extrapolation for t+1; learn the tick whose future is
        now known; return the predicted intention at t+1 (the extrapolation while cold)."""
        self._sticks.append(float(stick))
        self._learn()
        phi = self.features(extrapolation)
        if phi is None:
            return extrapolation
        self._pending.append((phi, float(extrapolation)))
        return extrapolation + float(self.theta @ phi)

    def _learn(self) -> None:
        """One RLS step on (features of c - 1, L_c - x_{c-1}) once L_c is known."""
        need = 2 * self.label_half + 1
        if len(self._sticks) < need or len(self._pending) < self._pending.maxlen:
            return
        window = np.fromiter(
            (self._sticks[len(self._sticks) - need + j] for j in range(need)),
            dtype=float,
            count=need,
        )
        label = float(self.weights @ window)  # the revealed intention at c
        phi, x = self._pending[-1 - self.label_half]  # known at c - 1
        err = self._rls(phi, label - x, self.forgetting)
        self.error_var = self.forgetting * self.error_var + (1.0 - self.forgetting) * err * err
        self.n_labelled += 1
        if self.smooth_w > 0.0:
            # roughness as a pseudo-sample: the prediction's second difference over the last
            # three ticks should be zero (the trade of label error against a rough centre)
            (p0, x0), (p1, x1), (p2, x2) = self._pending[-3], self._pending[-2], self._pending[-1]
            k = self.smooth_w
            self._rls(k * (p2 - 2.0 * p1 + p0), -k * (x2 - 2.0 * x1 + x0), 1.0)

    def _rls(self, phi: np.ndarray, target: float, lam: float) -> float:
        """One recursive-least-squares step with forgetting ``lam``; the prior error."""
        err = target - float(self.theta @ phi)
        Pphi = self.P @ phi
        gain = Pphi / (lam + float(phi @ Pphi))
        self.theta = self.theta + gain * err
        P = (self.P - np.outer(gain, Pphi)) / lam
        P = 0.5 * (P + P.T)
        tr = float(np.trace(P))
        if tr > _P_TRACE_MAX:
            P *= _P_TRACE_MAX / tr
        self.P = P
        return err

    @property
    def error_std(self) -> float:
        """The forgetting RMS of the one-tick prediction error against the labels [stick]."""
        return math.sqrt(self.error_var)

    def state_dict(self) -> dict[str, Any]:
        """Plain data from which ``load_state_dict`` continues identically."""
        return {
            "theta": self.theta.tolist(),
            "P": self.P.tolist(),
            "error_var": self.error_var,
            "n_labelled": self.n_labelled,
            "sticks": list(self._sticks),
            "pending": [(phi.tolist(), x) for phi, x in self._pending],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict`` output; ValueError if it holds another number of taps."""
        theta = np.array(state["theta"], dtype=float)
        if theta.shape != (self.taps,):
            raise ValueError(f"centre model state does not hold {self.taps} taps")
        self.theta = theta
        self.P = np.array(state["P"], dtype=float).reshape(self.taps, self.taps)
        self.error_var = float(state["error_var"])
        self.n_labelled = int(state["n_labelled"])
        self._sticks = deque((float(s) for s in state["sticks"]), maxlen=self._sticks.maxlen)
        self._pending = deque(
            ((np.array(phi, dtype=float), float(x)) for phi, x in state["pending"]),
            maxlen=self._pending.maxlen,
        )
