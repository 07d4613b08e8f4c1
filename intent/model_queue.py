"""A queue of ``k`` LWPR models updated together in one vectorised pass (the paper's model queue).

Every tick, every queued model learns the same samples in order; the front model (the oldest,
which has seen exactly the last ``k`` ticks once the queue is full) predicts; then it is popped and
a fresh model pushed at the back. Each model thus lives ``k`` ticks, so memory and cost are
bounded whatever the flight's length. The results equal ``k`` independent :class:`intent.lwpr.LWPR`
models fed the same way (to 1e-9; tests prove it).

Public API::

    queue = ModelQueue(k, n_in, *, max_rfs=200, **lwpr_params)
    queue.update(X, Y)                    # X (S, n_in), Y (S,): every model, samples in order
    pred = queue.predict_front(X)         # QueuePrediction: mean, conf, trusted (n,); n_rfs
    queue.rotate()                        # pop the front model, push a fresh one
    queue.front_n_rfs, queue.capacity_hits, queue.n_rfs (per model, front first)
    queue.front_model() -> LWPR           # an independent copy of the front model
    queue.to_dict(), ModelQueue.from_dict(d), queue.copy(), queue.reset()

The reference's model-level running mean/variance of the raw inputs (statistics nothing uses) is
not kept by the queue, so copies from ``model()`` carry zeros there.

``trusted[i]`` says that an active (activation above the cutoff), trustworthy RF that already
carries error statistics covers row ``i``: only there is ``conf`` a meaningful one-sigma bound.
Deterministic, pure numpy; nothing allocates per candidate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from intent.lwpr import DEFAULT_CUTOFF, LWPR, Bank, check_rows, config_to_params, make_config


@dataclass(frozen=True)
class QueuePrediction:
    """The front model's predictions at n rows: mean, one-sigma conf (>= 0), trusted flags."""

    mean: np.ndarray
    conf: np.ndarray
    trusted: np.ndarray
    n_rfs: int

    @property
    def trusted_fraction(self) -> float:
        """Share of rows covered by a trustworthy RF with error statistics."""
        return float(np.mean(self.trusted)) if self.trusted.size else 0.0


class ModelQueue:
    """``k`` LWPR models of ``n_in`` inputs and one output, oldest first, updated together."""

    def __init__(self, k: int, n_in: int, *, max_rfs: int = 200, **lwpr_params: Any):
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= 1000:
            raise ValueError(f"k={k!r} is not allowed: expected an integer in [1, 1000]")
        self.cfg = make_config(n_in, {**lwpr_params, "max_rfs": max_rfs})
        self.k = int(k)
        self.n_in = self.cfg.n_in
        # the model-level input statistics of the reference are not kept here (nothing uses them)
        self._bank = Bank(self.cfg, self.k, track_input_stats=False)
        self._front = 0  # bank slot of the oldest model; slot (front + i) % k is i-th oldest
        self._retired_capacity_hits = 0
        self._ticks = 0

    # ------------------------------------------------------------------ properties
    @property
    def params(self) -> dict[str, Any]:
        """LWPR hyper-parameters shared by every queued model (including max_rfs)."""
        return config_to_params(self.cfg)

    def _slot(self, age_index: int) -> int:
        return (self._front + age_index) % self.k

    @property
    def n_rfs(self) -> list[int]:
        """Receptive-field count of each model, front (oldest) first."""
        return [int(self._bank.n_rfs[self._slot(i)]) for i in range(self.k)]

    @property
    def front_n_rfs(self) -> int:
        """Receptive-field count of the front model."""
        return int(self._bank.n_rfs[self._front])

    @property
    def capacity_hits(self) -> int:
        """How often, over the queue's life, a model wanted a new RF but held max_rfs already."""
        return self._retired_capacity_hits + int(self._bank.capacity_hits.sum())

    @property
    def ticks(self) -> int:
        """Number of update calls since construction or reset."""
        return self._ticks

    # ------------------------------------------------------------------ learning
    def update(self, X: Any, Y: Any) -> None:
        """Every queued model learns the rows of X (S, n_in) with targets Y (S,), in order.

        Bad shapes or NaN/inf raise ValueError and leave the queue unchanged.
        """
        Xa, _ = check_rows(X, self.n_in)
        Ya = np.asarray(Y, dtype=float)
        if Ya.ndim == 2 and Ya.shape[1] == 1:
            Ya = Ya[:, 0]
        if Ya.shape != (Xa.shape[0],):
            raise ValueError(f"Y must have shape ({Xa.shape[0]},), got {np.shape(Y)}")
        if not np.all(np.isfinite(Ya)):
            raise ValueError("Y holds NaN or inf")
        Xn = Xa / self.cfg.norm_in
        Yn = Ya / self.cfg.p["norm_out"]
        yn = np.empty(self.k)
        for i in range(Xn.shape[0]):
            yn.fill(Yn[i])
            self._bank.update(Xa[i], Xn[i], yn, want_value=False)
        self._ticks += 1

    # ------------------------------------------------------------------ prediction
    def predict_front(self, X: Any, cutoff: float = DEFAULT_CUTOFF) -> QueuePrediction:
        """The front model's mean, confidence and trusted flag at the rows of X (n, n_in)."""
        Xa, _ = check_rows(X, self.n_in)
        if not (isinstance(cutoff, int | float) and math.isfinite(cutoff) and cutoff >= 0.0):
            raise ValueError(f"cutoff={cutoff!r} is not allowed: expected a finite number >= 0")
        mean, conf, trusted = self._bank.predict(
            self._front, Xa / self.cfg.norm_in, float(cutoff), True
        )
        scale = self.cfg.p["norm_out"]
        return QueuePrediction(mean * scale, conf * scale, trusted, self.front_n_rfs)

    # ------------------------------------------------------------------ queue
    def rotate(self) -> None:
        """Pop the front (oldest) model and push a fresh, empty one at the back."""
        self._retired_capacity_hits += int(self._bank.capacity_hits[self._front])
        self._bank.reset_model(self._front)
        self._front = (self._front + 1) % self.k

    def reset(self) -> None:
        """Empty every model (as constructed)."""
        for b in range(self.k):
            self._bank.reset_model(b)
        self._front = 0
        self._retired_capacity_hits = 0
        self._ticks = 0

    def front_model(self) -> LWPR:
        """An independent LWPR copy of the front model (for inspection or logging)."""
        return self.model(0)

    def model(self, age_index: int) -> LWPR:
        """An independent LWPR copy of the ``age_index``-th oldest model (0 = front)."""
        if not 0 <= age_index < self.k:
            raise ValueError(f"age_index={age_index!r} is not allowed: expected 0..{self.k - 1}")
        state = {
            "kind": "LWPR",
            "n_in": self.n_in,
            "n_out": 1,
            "params": self.params,
            "sub_models": [self._bank.model_state(self._slot(age_index))],
        }
        return LWPR.from_dict(state)

    # ------------------------------------------------------------------ state
    def to_dict(self) -> dict[str, Any]:
        """Exact, JSON-able state; models listed front (oldest) first."""
        return {
            "kind": "ModelQueue",
            "k": self.k,
            "n_in": self.n_in,
            "params": self.params,
            "ticks": self._ticks,
            "retired_capacity_hits": self._retired_capacity_hits,
            "models": [self._bank.model_state(self._slot(i)) for i in range(self.k)],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ModelQueue:
        """Rebuild a queue from :meth:`to_dict` output (ValueError if it is malformed)."""
        if d.get("kind") != "ModelQueue":
            raise ValueError("not a ModelQueue state (kind != 'ModelQueue')")
        params = dict(d["params"])
        max_rfs = params.pop("max_rfs")
        queue = cls(int(d["k"]), int(d["n_in"]), max_rfs=max_rfs, **params)
        models = d["models"]
        if len(models) != queue.k:
            raise ValueError("models does not match k")
        for i, state in enumerate(models):
            queue._bank.load_model_state(i, state)
        queue._ticks = int(d["ticks"])
        queue._retired_capacity_hits = int(d["retired_capacity_hits"])
        return queue

    def copy(self) -> ModelQueue:
        """An independent deep copy."""
        other = object.__new__(ModelQueue)
        other.__dict__.update(self.__dict__)
        other._bank = self._bank.copy()
        return other

    def __repr__(self) -> str:
        return f"ModelQueue(k={self.k}, n_in={self.n_in}, n_rfs={self.n_rfs})"
