"""A queue of ``k`` LWPR models updated together in one vectorised pass (the paper's model queue).

Every tick, every queued model learns the same samples in order; the front model (the oldest,
which has seen exactly the last ``k`` ticks once the queue is full) predicts; then it is popped and
a fresh model pushed at the back. Each model thus lives ``k`` ticks, so memory and cost are
bounded whatever the flight's length. The results equal ``k`` independent :class:`intent.lwpr.LWPR`
models fed the same way (to 1e-9; tests prove it).

With ``groups=G`` the queue holds G independent queues of k models (one per adapted dimension of
the engine) in one bank: a tick's S samples of every group are learned in S vectorised steps,
each model with its own group's input, instead of G x S steps; all groups rotate together.
Group g equals a ``groups=1`` queue fed group g's samples (to 1e-9; tested).

Public API::

    queue = ModelQueue(k, n_in, *, groups=1, max_rfs=200, backend="numba", **lwpr_params)
    queue.update(X, Y)                    # X (S, n_in), Y (S,); with groups G: (G, S, n_in), (G, S)
    pred = queue.predict_front(X, group=0)  # QueuePrediction: mean, conf, trusted (n,); n_rfs
    queue.rotate()                        # pop every group's front model, push a fresh one
    preds = queue.tick(X, Y, candidates)  # the three above in one call (one kernel call)
    queue.front_n_rfs, queue.capacity_hits, queue.n_rfs (per model, front first; over all groups)
    queue.front_n_rfs_of(g), queue.capacity_hits_of(g), queue.n_rfs_of(g)   # one group's
    queue.front_model(group=0) -> LWPR    # an independent copy of a front model
    queue.to_dict(), ModelQueue.from_dict(d), queue.copy(), queue.reset()

``groups=1`` is the plain queue: same update (every model reads one shared input) and the same
``to_dict`` layout as before groups existed.

The reference's model-level running mean/variance of the raw inputs (statistics nothing uses) is
not kept by the queue, so copies from ``model()`` carry zeros there.

``trusted[i]`` says that an active (activation above the cutoff), trustworthy RF that already
carries error statistics covers row ``i``: only there is ``conf`` a meaningful one-sigma bound.
Deterministic; nothing allocates per candidate. ``backend="numba"`` (default) runs every
tick in the compiled kernel (:mod:`intent.lwpr_kernel`, one call per ``tick``), ``"numpy"`` in
the numpy reference bank; both give the same models to rounding.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from intent.lwpr import DEFAULT_CUTOFF, LWPR, check_rows, config_to_params, make_config
from intent.lwpr_compiled import make_bank, resolve_backend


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


def _check_count(name: str, value: Any, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 1 <= value <= hi:
        raise ValueError(f"{name}={value!r} is not allowed: expected an integer in [1, {hi}]")
    return int(value)


class ModelQueue:
    """``groups`` queues of ``k`` LWPR models (``n_in`` inputs, one output), oldest first, all
    updated together in one bank."""

    def __init__(
        self,
        k: int,
        n_in: int,
        *,
        groups: int = 1,
        max_rfs: int = 200,
        backend: str = "numba",
        **lwpr_params: Any,
    ):
        self.k = _check_count("k", k, 1000)
        self.groups = _check_count("groups", groups, 64)
        self.cfg = make_config(n_in, {**lwpr_params, "max_rfs": max_rfs})
        self.n_in = self.cfg.n_in
        #: the backend that runs ("numpy" also when "numba" was asked for but is unavailable)
        self.backend = resolve_backend(backend)
        # the model-level input statistics of the reference are not kept here (nothing uses them)
        self._bank = make_bank(self.cfg, self.groups * self.k, False, self.backend)
        # model slot of the oldest model of every group: bank row g * k + (front + i) % k holds
        # group g's i-th oldest
        self._front = 0
        self._retired_capacity_hits = np.zeros(self.groups, dtype=np.int64)
        self._ticks = 0

    # ------------------------------------------------------------------ properties
    @property
    def params(self) -> dict[str, Any]:
        """LWPR hyper-parameters shared by every queued model (including max_rfs)."""
        return config_to_params(self.cfg)

    def _slot(self, age_index: int, group: int = 0) -> int:
        return group * self.k + (self._front + age_index) % self.k

    def _check_group(self, group: Any) -> int:
        if isinstance(group, bool) or not isinstance(group, int | np.integer):
            group = -1
        if not 0 <= group < self.groups:
            raise ValueError(f"group={group!r} is not allowed: expected 0..{self.groups - 1}")
        return int(group)

    def n_rfs_of(self, group: int) -> list[int]:
        """Receptive-field count of each model of ``group``, front (oldest) first."""
        g = self._check_group(group)
        return [int(self._bank.n_rfs[self._slot(i, g)]) for i in range(self.k)]

    def front_n_rfs_of(self, group: int) -> int:
        """Receptive-field count of the front model of ``group``."""
        return int(self._bank.n_rfs[self._slot(0, self._check_group(group))])

    def capacity_hits_of(self, group: int) -> int:
        """How often, over the queue's life, a model of ``group`` wanted a new RF but held
        max_rfs already."""
        g = self._check_group(group)
        live = self._bank.capacity_hits[g * self.k : (g + 1) * self.k]
        return int(self._retired_capacity_hits[g]) + int(live.sum())

    @property
    def n_rfs(self) -> list[int]:
        """Receptive-field count of each model, front (oldest) first, group after group."""
        return [n for g in range(self.groups) for n in self.n_rfs_of(g)]

    @property
    def front_n_rfs(self) -> int:
        """Receptive-field count of the front model (summed over the groups' front models)."""
        return sum(self.front_n_rfs_of(g) for g in range(self.groups))

    @property
    def capacity_hits(self) -> int:
        """How often, over the queue's life, a model wanted a new RF but held max_rfs already."""
        return int(self._retired_capacity_hits.sum()) + int(self._bank.capacity_hits.sum())

    @property
    def ticks(self) -> int:
        """Number of update calls since construction or reset."""
        return self._ticks

    # ------------------------------------------------------------------ learning
    def update(self, X: Any, Y: Any) -> None:
        """Every queued model learns its group's rows in order: X (G, S, n_in) and Y (G, S) with
        G groups (the same S for every group); with one group also X (S, n_in) and Y (S,).

        Bad shapes or NaN/inf raise ValueError and leave the queue unchanged.
        """
        if self._bank.compiled:
            Xa, Ya = self._check_any(X, Y)
            self._bank.queue_tick(
                self._retired_capacity_hits, self.k, self._front, Xa, Ya, None, 0.0, False
            )
            self._ticks += 1
            return
        if self.groups == 1:  # either form: its k models share one input row per sample
            Xa, Ya = (a[0] for a in self._check_any(X, Y))
            Xn = Xa / self.cfg.norm_in
            Yn = Ya / self.cfg.p["norm_out"]
            yn = np.empty(self.k)
            for i in range(Xn.shape[0]):
                yn.fill(Yn[i])
                self._bank.update(Xa[i], Xn[i], yn, want_value=False)
            self._ticks += 1
            return
        Xa, Ya = self._check_groups(X, Y)
        # one input row and target per bank model for each sample: (S, G * k, n_in) and (S, G * k)
        X_models = np.ascontiguousarray(np.repeat(Xa, self.k, axis=0).transpose(1, 0, 2))
        Xn_models = X_models / self.cfg.norm_in
        Yn_models = np.ascontiguousarray(np.repeat(Ya, self.k, axis=0).T) / self.cfg.p["norm_out"]
        for i in range(Xa.shape[1]):
            self._bank.update(X_models[i], Xn_models[i], Yn_models[i], want_value=False)
        self._ticks += 1

    def _check_any(self, X: Any, Y: Any) -> tuple[np.ndarray, np.ndarray]:
        """X, Y in the grouped form (G, S, n_in), (G, S), from either form (ValueError if bad)."""
        if self.groups == 1 and np.ndim(X) != 3:
            Xa, _ = check_rows(X, self.n_in)
            Ya = np.asarray(Y, dtype=float)
            if Ya.ndim == 2 and Ya.shape[1] == 1:
                Ya = Ya[:, 0]
            if Ya.shape != (Xa.shape[0],):
                raise ValueError(f"Y must have shape ({Xa.shape[0]},), got {np.shape(Y)}")
            if not np.isfinite(Ya).all():
                raise ValueError("Y holds NaN or inf")
            return Xa[None], Ya[None]
        return self._check_groups(X, Y)

    def _check_groups(self, X: Any, Y: Any) -> tuple[np.ndarray, np.ndarray]:
        """X as a finite (G, S, n_in) array and Y as a finite (G, S) one (ValueError if not)."""
        G, n = self.groups, self.n_in
        Xa = np.asarray(X, dtype=float)
        if Xa.ndim != 3 or Xa.shape[0] != G or Xa.shape[2] != n:
            raise ValueError(f"X must have shape ({G}, S, {n}), got {np.shape(X)}")
        Ya = np.asarray(Y, dtype=float)
        if Ya.shape != Xa.shape[:2]:
            raise ValueError(f"Y must have shape {Xa.shape[:2]}, got {np.shape(Y)}")
        if not (np.isfinite(Xa).all() and np.isfinite(Ya).all()):
            raise ValueError("X or Y holds NaN or inf")
        return Xa, Ya

    # ------------------------------------------------------------------ prediction
    def predict_front(
        self, X: Any, cutoff: float = DEFAULT_CUTOFF, *, group: int = 0
    ) -> QueuePrediction:
        """The front model's mean, confidence and trusted flag at the rows of X (n, n_in), of
        ``group``'s queue."""
        g = self._check_group(group)
        Xa, _ = check_rows(X, self.n_in)
        if not (isinstance(cutoff, int | float) and math.isfinite(cutoff) and cutoff >= 0.0):
            raise ValueError(f"cutoff={cutoff!r} is not allowed: expected a finite number >= 0")
        slot = self._slot(0, g)
        n_rfs = int(self._bank.n_rfs[slot])
        if self._bank.compiled:
            return QueuePrediction(*self._bank.predict_raw(slot, Xa, float(cutoff), True), n_rfs)
        mean, conf, trusted = self._bank.predict(slot, Xa / self.cfg.norm_in, float(cutoff), True)
        scale = self.cfg.p["norm_out"]
        return QueuePrediction(mean * scale, conf * scale, trusted, n_rfs)

    def tick(
        self, X: Any, Y: Any, candidates: Any, cutoff: float = DEFAULT_CUTOFF
    ) -> tuple[QueuePrediction, ...]:
        """One whole tick: ``update(X, Y)`` (skipped when X is None), every group's front model
        predicts its rows ``candidates[g]`` (n, n_in), then ``rotate()``; one prediction per
        group. With the compiled backend and the same n for every group, one kernel call."""
        if len(candidates) != self.groups:
            raise ValueError(f"candidates must hold {self.groups} arrays, got {len(candidates)}")
        rows = [check_rows(c, self.n_in, "candidates")[0] for c in candidates]
        if not (isinstance(cutoff, int | float) and math.isfinite(cutoff) and cutoff >= 0.0):
            raise ValueError(f"cutoff={cutoff!r} is not allowed: expected a finite number >= 0")
        same_n = len({r.shape[0] for r in rows}) == 1
        if not (self._bank.compiled and same_n):
            if X is not None:
                self.update(X, Y)
            preds = tuple(self.predict_front(r, cutoff, group=g) for g, r in enumerate(rows))
            self.rotate()
            return preds
        Xa, Ya = (None, None) if X is None else self._check_any(X, Y)
        C = rows[0][None] if self.groups == 1 else np.stack(rows)
        mean, conf, trusted, n_rfs = self._bank.queue_tick(
            self._retired_capacity_hits, self.k, self._front, Xa, Ya, C, float(cutoff), True
        )
        self._front = (self._front + 1) % self.k
        if Xa is not None:
            self._ticks += 1
        return tuple(
            QueuePrediction(mean[g], conf[g], trusted[g], int(n_rfs[g])) for g in range(self.groups)
        )

    # ------------------------------------------------------------------ queue
    def rotate(self) -> None:
        """Pop every group's front (oldest) model and push a fresh, empty one at the back."""
        for g in range(self.groups):
            slot = self._slot(0, g)
            self._retired_capacity_hits[g] += int(self._bank.capacity_hits[slot])
            self._bank.reset_model(slot)
        self._front = (self._front + 1) % self.k

    def reset(self) -> None:
        """Empty every model (as constructed)."""
        for b in range(self._bank.n_models):
            self._bank.reset_model(b)
        self._front = 0
        self._retired_capacity_hits[...] = 0
        self._ticks = 0

    def front_model(self, group: int = 0) -> LWPR:
        """An independent LWPR copy of ``group``'s front model (for inspection or logging)."""
        return self.model(0, group)

    def model(self, age_index: int, group: int = 0) -> LWPR:
        """An independent LWPR copy of ``group``'s ``age_index``-th oldest model (0 = front)."""
        g = self._check_group(group)
        if not 0 <= age_index < self.k:
            raise ValueError(f"age_index={age_index!r} is not allowed: expected 0..{self.k - 1}")
        state = {
            "kind": "LWPR",
            "n_in": self.n_in,
            "n_out": 1,
            "params": self.params,
            "sub_models": [self._bank.model_state(self._slot(age_index, g))],
        }
        return LWPR.from_dict(state, backend=self.backend)

    # ------------------------------------------------------------------ state
    def to_dict(self) -> dict[str, Any]:
        """Exact, JSON-able state; models listed front (oldest) first. With groups, ``groups``
        is G and ``retired_capacity_hits`` and ``models`` are per-group lists."""
        state: dict[str, Any] = {
            "kind": "ModelQueue",
            "k": self.k,
            "n_in": self.n_in,
            "params": self.params,
            "ticks": self._ticks,
        }
        if self.groups == 1:
            state["retired_capacity_hits"] = int(self._retired_capacity_hits[0])
            state["models"] = self._group_states(0)
        else:
            state["groups"] = self.groups
            state["retired_capacity_hits"] = [int(v) for v in self._retired_capacity_hits]
            state["models"] = [self._group_states(g) for g in range(self.groups)]
        return state

    def _group_states(self, group: int) -> list[dict[str, Any]]:
        return [self._bank.model_state(self._slot(i, group)) for i in range(self.k)]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, backend: str = "numba") -> ModelQueue:
        """Rebuild a queue from :meth:`to_dict` output (ValueError if it is malformed)."""
        if d.get("kind") != "ModelQueue":
            raise ValueError("not a ModelQueue state (kind != 'ModelQueue')")
        params = dict(d["params"])
        max_rfs = params.pop("max_rfs")
        groups = d.get("groups", 1)
        queue = cls(
            int(d["k"]), int(d["n_in"]), groups=groups, max_rfs=max_rfs, backend=backend, **params
        )
        if groups == 1:
            per_group = [d["models"]]
            retired = [d["retired_capacity_hits"]]
        else:
            per_group = d["models"]
            retired = d["retired_capacity_hits"]
        if len(per_group) != queue.groups or len(retired) != queue.groups:
            raise ValueError("models or retired_capacity_hits does not match groups")
        for g, models in enumerate(per_group):
            if len(models) != queue.k:
                raise ValueError("models does not match k")
            for i, state in enumerate(models):
                queue._bank.load_model_state(g * queue.k + i, state)
        queue._ticks = int(d["ticks"])
        queue._retired_capacity_hits[...] = [int(v) for v in retired]
        return queue

    def copy(self) -> ModelQueue:
        """An independent deep copy."""
        other = object.__new__(ModelQueue)
        other.__dict__.update(self.__dict__)
        other._bank = self._bank.copy()
        other._retired_capacity_hits = self._retired_capacity_hits.copy()
        return other

    def __repr__(self) -> str:
        shape = f"k={self.k}, n_in={self.n_in}, groups={self.groups}"
        return f"ModelQueue({shape}, n_rfs={self.n_rfs})"
