"""Per-pilot strength, learned online: how much smoothing this pilot's flying pays for.

The engine's knob (``assist_strength``, ``intent.predictive.knob_width``) sets one gain
``g(s) = w(s)^2 / (w(s)^2 + sigma_sel^2)`` of the engine's alpha-beta recurrence; a pilot
with a shaky hand gains from a low one, a pilot who revises fast and sharply loses path to
its lag. ``StrengthEstimator`` finds the pilot's point itself, from the pilot's own sticks:

- a **bank** of the recurrence at the candidate strengths ``STRENGTHS`` (the engine's own
  arithmetic, on the raw stick, a few floats per candidate) runs beside the engine;
- once ``label_half`` sticks after tick c are known, the zero-phase Gaussian smoothing
  ``L_c`` of the sticks around c is the intention the pilot revealed at c (the learned
  centre's label, ``intent.centre``); every candidate's output at c, and the raw stick
  itself, is scored against it: a forgetting mean square error ``err_j``;
- the **criterion** (docs/evaluation.md, "Per-pilot strength"): the command may not be a
  worse estimate of what the pilot meant than the pilot's own stick, scaled by what the
  pilot asked for: the chosen strength is the largest candidate with
  ``err_j <= tolerance * err_raw``. More tremor raises ``err_raw`` and so the strength; fast,
  sharp revisions raise the lag error of the strong candidates and so lower it.
  ``tolerance`` comes from the user's ``assist_strength`` (``tolerance_for``), so the knob
  moves the engine monotonically with the adaptation under it.

Until ``warmup_labels`` labels are known the estimator gives the knob's own strength (the
engine of the fixed knob). Pure Python floats, deterministic, bounded state (``state_dict``).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from intent.centre import gaussian_weights

#: candidate strengths of the bank (0 = raw); the knob's strength interpolates between them
STRENGTHS: tuple[float, ...] = tuple(j / 10.0 for j in range(11))


def tolerance_for(assist_strength: float) -> float:
    """The criterion's error tolerance for the user's knob: 1 at 0.5 (no worse an estimate of
    the intention than the stick), x4 at 1, /4 at 0; increasing, so the knob is monotone."""
    return 4.0 ** (2.0 * assist_strength - 1.0)


class StrengthEstimator:
    """One dimension's online choice of strength: a bank of recurrences scored in hindsight."""

    def __init__(
        self,
        gains: tuple[float, ...],
        rate_gains: tuple[float, ...],
        dt_s: float,
        label_sigma: float,
        forgetting: float,
        warmup_labels: int,
    ) -> None:
        if len(gains) != len(STRENGTHS):
            raise ValueError(f"gains must hold {len(STRENGTHS)} values, got {len(gains)}")
        self.gains = tuple(float(g) for g in gains)
        self.rate_gains = tuple(float(b) for b in rate_gains)
        self.dt_s = float(dt_s)
        self.label_half = int(math.ceil(3.0 * label_sigma))
        self.weights = gaussian_weights(label_sigma, self.label_half).tolist()
        self.forgetting = float(forgetting)
        self.warmup_labels = int(warmup_labels)
        n = len(STRENGTHS)
        self._centre: list[float | None] = [None] * n  # each candidate's prior centre
        self._rate = [0.0] * n
        self.err = [0.0] * n  # forgetting mean square error against the labels (0: raw)
        self.n_labelled = 0
        need = 2 * self.label_half + 1
        self._sticks: deque[float] = deque(maxlen=need)
        self._outputs: deque[tuple[float, ...]] = deque(maxlen=self.label_half + 1)

    def observe(self, stick: float) -> None:
        """Take tick t's raw stick: step every candidate, score the tick whose future is known."""
        u = float(stick)
        outputs = [u]
        for j in range(1, len(STRENGTHS)):
            centre = self._centre[j]
            if centre is None:
                estimate = u
            else:
                residual = u - centre
                estimate = centre + self.gains[j] * residual
                self._rate[j] += self.rate_gains[j] * residual / self.dt_s
            self._centre[j] = min(1.0, max(-1.0, estimate + self._rate[j] * self.dt_s))
            outputs.append(estimate)
        self._sticks.append(u)
        self._outputs.append(tuple(outputs))
        if len(self._sticks) < self._sticks.maxlen:
            return
        label = math.fsum(w * s for w, s in zip(self.weights, self._sticks, strict=True))
        scored = self._outputs[0]  # the outputs at the label's centre tick
        lam = self.forgetting
        for j, out in enumerate(scored):
            e = out - label
            self.err[j] = lam * self.err[j] + (1.0 - lam) * e * e
        self.n_labelled += 1

    def strength(self, assist_strength: float) -> float:
        """The strength the criterion picks for this pilot at the user's ``assist_strength``
        (the knob's own strength while warming up)."""
        if self.n_labelled < self.warmup_labels:
            return assist_strength
        bound = tolerance_for(assist_strength) * self.err[0]
        best = 0.0
        for j in range(1, len(STRENGTHS)):
            if self.err[j] <= bound:
                best = STRENGTHS[j]
        return best

    def state_dict(self) -> dict[str, Any]:
        """Plain data from which ``load_state_dict`` continues identically."""
        return {
            "centre": list(self._centre),
            "rate": list(self._rate),
            "err": list(self.err),
            "n_labelled": self.n_labelled,
            "sticks": list(self._sticks),
            "outputs": [list(o) for o in self._outputs],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict`` output."""
        if len(state["err"]) != len(STRENGTHS):
            raise ValueError(f"strength state does not hold {len(STRENGTHS)} candidates")
        self._centre = [None if c is None else float(c) for c in state["centre"]]
        self._rate = [float(v) for v in state["rate"]]
        self.err = [float(v) for v in state["err"]]
        self.n_labelled = int(state["n_labelled"])
        self._sticks = deque((float(s) for s in state["sticks"]), maxlen=self._sticks.maxlen)
        self._outputs = deque(
            (tuple(float(v) for v in o) for o in state["outputs"]), maxlen=self._outputs.maxlen
        )
