"""Baseline stick filters, pure and per tick, in stick units ([-1, 1]).

These are the conditions the adaptive engine is judged against:

- ``LowPassFilter``: the paper's first-order filter ``y_t = w y_{t-1} + (1 - w) u_t``
  (paper: ``w = 0.9`` on the past).
- ``OneEuroFilter``: Casiez, Roussel and Vogel (2012), "1€ filter: a simple
  speed-based low-pass filter for noisy input in interactive systems", CHI'12:
  a first-order low-pass whose cut-off rises with the filtered speed of the
  signal, ``f_c = min_cutoff_hz + beta * |dx/dt|``, derivative filtered at
  ``d_cutoff_hz``.
- ``AlphaBetaFilter``: the steady-state constant-velocity Kalman filter (Kalata 1984,
  "The tracking index: a generalized parameter for alpha-beta and alpha-beta-gamma target
  trackers", IEEE Trans. AES-20:174): predict ``x- = x + v dt``, residual ``r = u - x-``,
  correct ``x = x- + alpha r``, ``v = v + beta r / dt``. It follows a ramp without lag in
  steady state (a type-2 loop), which a first-order low-pass cannot.
- ``Px4Shaping``: PX4-style stick expo ``(1 - e) x + e x^3`` followed by a
  first-order filter with time constant ``tau_s`` (PX4's yaw-rate setpoint
  filter), per dimension.

Every filter takes one stick vector per tick (any shape, elementwise), keeps
its own state, never returns NaN/inf (a non-finite input holds the last output)
and keeps the output inside [-1, 1]. ``reset()`` forgets the state. Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from spec import Spec, bad_value, one_of, validate

FILTER_PARAMS = {
    "lpf": {"weight": Spec(float, 0.0, 1.0, hi_open=True, doc="weight on the past output")},
    "one_euro": {
        "min_cutoff_hz": Spec(float, 0.0, 1000.0, lo_open=True, doc="cut-off at rest"),
        "beta": Spec(float, 0.0, 1000.0, doc="cut-off gain on speed [1/(stick unit)]"),
        "d_cutoff_hz": Spec(float, 0.0, 1000.0, lo_open=True, doc="cut-off of the speed estimate"),
    },
    "alpha_beta": {
        "alpha": Spec(float, 0.0, 1.0, lo_open=True, doc="position gain on the residual"),
        "beta": Spec(float, 0.0, 2.0, lo_open=True, doc="velocity gain on the residual"),
    },
    "px4_shaping": {
        "expo": Spec(float, 0.0, 1.0, doc="expo e of (1-e)x + e x^3"),
        "tau_s": Spec(float, 0.0, 10.0, doc="first-order filter time constant (0 = none)"),
    },
}
FILTER_DEFAULTS = {
    "lpf": {"weight": 0.9},
    "one_euro": {"min_cutoff_hz": 1.0, "beta": 0.5, "d_cutoff_hz": 1.0},
    "alpha_beta": {"alpha": 0.2, "beta": 0.01},
    "px4_shaping": {"expo": 0.6, "tau_s": 0.08},
}


def _smoothing_factor(dt_s: float, cutoff_hz: np.ndarray | float) -> np.ndarray | float:
    """Exponential-smoothing factor of a first-order low-pass at ``cutoff_hz`` for step ``dt_s``."""
    tau_s = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau_s / dt_s)


class StickFilter:
    """Common base: finite-input guard, clamp to [-1, 1], reset."""

    def __init__(self, dt_s: float) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise bad_value("dt_s", dt_s, "a finite number > 0")
        self.dt_s = float(dt_s)
        self._y: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the state: the next input passes through (after the filter's static map)."""
        self._y = None

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Filter one tick's stick vector and return the output (a new array)."""
        x = np.asarray(u, dtype=float)
        if self._y is not None:
            x = np.where(np.isfinite(x), x, self._y)
        else:
            x = np.where(np.isfinite(x), x, 0.0)
        y = np.clip(self._step(np.clip(x, -1.0, 1.0)), -1.0, 1.0)
        self._y = y
        return y.copy()

    def _step(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class LowPassFilter(StickFilter):
    """The paper's filter ``y = w y_prev + (1 - w) u``; the first sample passes through."""

    def __init__(self, dt_s: float, weight: float = 0.9) -> None:
        super().__init__(dt_s)
        self.weight = validate(FILTER_PARAMS["lpf"], {"weight": weight}, "lpf.")["weight"]

    def _step(self, x: np.ndarray) -> np.ndarray:
        if self._y is None:
            return x
        return self.weight * self._y + (1.0 - self.weight) * x


class OneEuroFilter(StickFilter):
    """The 1€ filter (Casiez et al. 2012): adaptive cut-off ``min_cutoff_hz + beta |dx/dt|``."""

    def __init__(
        self, dt_s: float, min_cutoff_hz: float = 1.0, beta: float = 0.5, d_cutoff_hz: float = 1.0
    ) -> None:
        super().__init__(dt_s)
        p = validate(
            FILTER_PARAMS["one_euro"],
            {"min_cutoff_hz": min_cutoff_hz, "beta": beta, "d_cutoff_hz": d_cutoff_hz},
            "one_euro.",
        )
        self.min_cutoff_hz = p["min_cutoff_hz"]
        self.beta = p["beta"]
        self.d_cutoff_hz = p["d_cutoff_hz"]
        self._dx: np.ndarray | None = None
        self._x_prev: np.ndarray | None = None

    def reset(self) -> None:
        super().reset()
        self._dx = None
        self._x_prev = None

    def _step(self, x: np.ndarray) -> np.ndarray:
        if self._y is None or self._x_prev is None:
            self._dx = np.zeros_like(x)
            self._x_prev = x
            return x
        raw_dx = (x - self._x_prev) / self.dt_s
        a_d = _smoothing_factor(self.dt_s, self.d_cutoff_hz)
        self._dx = a_d * raw_dx + (1.0 - a_d) * self._dx
        cutoff_hz = self.min_cutoff_hz + self.beta * np.abs(self._dx)
        a = _smoothing_factor(self.dt_s, cutoff_hz)
        self._x_prev = x
        return a * x + (1.0 - a) * self._y


class AlphaBetaFilter(StickFilter):
    """Steady-state constant-velocity Kalman (alpha-beta) filter; the first sample passes
    through with zero velocity.

    The state (estimate ``x``, rate ``v`` [stick/s]) is kept unclipped so that the
    recurrence is exact; only the output is clipped to [-1, 1]. Stable for
    ``0 < alpha``, ``0 < beta`` and ``2 alpha + beta < 4`` (Jury's test on the error
    dynamics ``z^2 - (2 - alpha - beta) z + (1 - alpha)``); every range allowed here is.
    """

    def __init__(self, dt_s: float, alpha: float = 0.2, beta: float = 0.01) -> None:
        super().__init__(dt_s)
        p = validate(FILTER_PARAMS["alpha_beta"], {"alpha": alpha, "beta": beta}, "alpha_beta.")
        self.alpha = p["alpha"]
        self.beta = p["beta"]
        self._x: np.ndarray | None = None
        self._v: np.ndarray | None = None

    def reset(self) -> None:
        super().reset()
        self._x = None
        self._v = None

    @property
    def rate(self) -> np.ndarray | None:
        """The estimated rate ``v`` [stick units / s] (None before the first sample)."""
        return None if self._v is None else self._v.copy()

    def predict(self, ahead_s: float) -> np.ndarray | None:
        """The constant-velocity extrapolation ``x + v ahead_s`` of the current state."""
        if self._x is None or self._v is None:
            return None
        return self._x + self._v * ahead_s

    def _step(self, x: np.ndarray) -> np.ndarray:
        if self._x is None or self._v is None:
            self._x = x.copy()
            self._v = np.zeros_like(x)
            return x
        predicted = self._x + self._v * self.dt_s
        residual = x - predicted
        self._x = predicted + self.alpha * residual
        self._v = self._v + (self.beta / self.dt_s) * residual
        return self._x.copy()


class Px4Shaping(StickFilter):
    """PX4-style expo ``(1 - e) x + e x^3`` then a first-order lag with time constant ``tau_s``."""

    def __init__(self, dt_s: float, expo: float = 0.6, tau_s: float = 0.08) -> None:
        super().__init__(dt_s)
        p = validate(FILTER_PARAMS["px4_shaping"], {"expo": expo, "tau_s": tau_s}, "px4_shaping.")
        self.expo = p["expo"]
        self.tau_s = p["tau_s"]
        self._a = 1.0 if self.tau_s == 0.0 else self.dt_s / (self.tau_s + self.dt_s)

    def _step(self, x: np.ndarray) -> np.ndarray:
        shaped = (1.0 - self.expo) * x + self.expo * x**3
        if self._y is None:
            return shaped
        return self._y + self._a * (shaped - self._y)


FILTER_TYPES = {
    "lpf": LowPassFilter,
    "one_euro": OneEuroFilter,
    "alpha_beta": AlphaBetaFilter,
    "px4_shaping": Px4Shaping,
}


def make_filter(kind: str, dt_s: float, **params: float) -> StickFilter:
    """Build a filter by name (``lpf``, ``one_euro``, ``alpha_beta``, ``px4_shaping``) with
    validated params."""
    if kind not in FILTER_TYPES:
        raise bad_value("filter kind", kind, one_of(FILTER_TYPES))
    validate(FILTER_PARAMS[kind], params, f"{kind}.")
    return FILTER_TYPES[kind](dt_s, **params)
