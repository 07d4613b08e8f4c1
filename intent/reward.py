"""Reward model of the adapted dimensions: per dimension, k queued LWPR models on delayed
hindsight labels; all dimensions' queues are groups of one grouped queue, learned in one pass.

Timeline of one tick t (``RewardModel.learn_and_predict``, then ``draw_training`` per
dimension): the training candidates drawn at tick t-H are labelled now that the stick of ticks
t-H+1 .. t is known, ``y(c) = exp(-(c - u_bar)^2 / (2 sigma_u^2))`` with ``u_bar`` the mean of
those H raw values; the candidates are S-1 drawn stratified over the dense set plus the
pilot's own action at t-H+1. Every queued model of a dimension learns that dimension's S
samples (every dimension has the same S and H, so their labels are due at the same ticks and
the grouped queue learns them in S steps, not one set of S steps per dimension); each front
model (the oldest, which has seen exactly the last k ticks) predicts reward mean, confidence
and trust for every dense candidate of t+1; then the front models are popped and fresh ones
pushed. The training draws of tick t come after the predictions, one dimension after the other
(the engine interleaves them with its own draws). Memory is bounded by k, H and the queue's
receptive-field cap, whatever the flight's length.

``Coverage`` reports what fraction of the dense candidates the front model
covers with a trustworthy field carrying error statistics (design section 4
warns this can silently be zero) and the spread of its confidence.

With ``beta = 0`` (the prior-only engine) the belief ignores the likelihood, so the model
does not learn or predict at all: ``draw_training`` only advances the generator as the training
draw would (the selections stay those of a learning model with a likelihood weight of
zero) and returns the cold prediction (no trusted candidate, zero mean and confidence, no
receptive field). The queue stays empty, ``n_labelled`` stays 0 and ``state_dict`` holds
the empty queue and buffers.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import astuple, dataclass
from typing import Any

import numpy as np

from intent.bases import WindowSummary, evaluate_bases, n_inputs
from intent.config import EngineConfig
from intent.model_queue import ModelQueue


def hindsight_labels(candidates: np.ndarray, future_raw: np.ndarray, sigma_u: float) -> np.ndarray:
    """Labels of ``candidates`` (S,) against the mean of the next ``future_raw`` (H,) sticks."""
    d = (candidates - float(np.mean(future_raw))) / sigma_u
    return np.exp(-0.5 * d * d)


def stratified_indices(rng: np.random.Generator, n_dense: int, n_draws: int) -> np.ndarray:
    """One index drawn uniformly in each of ``n_draws`` equal strata of ``range(n_dense)``."""
    pos = (np.arange(n_draws) + rng.random(n_draws)) * (n_dense / n_draws)
    return np.minimum(pos.astype(np.int64), n_dense - 1)


def lwpr_params(cfg: EngineConfig, n_in: int) -> dict[str, Any]:
    """The LWPR parameters of the queued models, from the engine config (reference names)."""
    return {
        "init_D": cfg.lwpr_init_d,
        "init_alpha": cfg.lwpr_init_alpha,
        "init_lambda": cfg.lwpr_init_lambda,
        "final_lambda": cfg.lwpr_final_lambda,
        "tau_lambda": cfg.lwpr_tau_lambda,
        "w_gen": cfg.lwpr_w_gen,
        "w_prune": cfg.lwpr_w_prune,
        "update_D": cfg.lwpr_update_d,
    }


@dataclass(frozen=True)
class Coverage:
    """Front-model coverage of the dense set: trusted fraction, confidence, field count."""

    trusted_fraction: float
    conf_median: float
    conf_max: float
    n_rfs: int


@dataclass(frozen=True, eq=False)
class RewardPrediction:
    """The front model's prediction per dense candidate: mean, confidence, trust, coverage."""

    mean: np.ndarray
    conf: np.ndarray
    trusted: np.ndarray
    coverage: Coverage


class RewardModel:
    """The LWPR queues of the adapted dimensions (one group each of one grouped queue) with
    their delayed-label buffers; ``dense[g]`` and ``is_speed[g]`` describe dimension g."""

    def __init__(
        self, cfg: EngineConfig, dense: Sequence[np.ndarray], is_speed: Sequence[bool]
    ) -> None:
        self.cfg = cfg
        self.dense = tuple(dense)
        self.is_speed = tuple(bool(v) for v in is_speed)
        if not self.dense or len(self.is_speed) != len(self.dense):
            raise ValueError("dense and is_speed must name the same, non-zero number of dimensions")
        self.groups = len(self.dense)
        self.n_in = n_inputs(cfg.candidate_input)
        self.queue = ModelQueue(
            cfg.queue_length,
            self.n_in,
            groups=self.groups,
            max_rfs=cfg.lwpr_max_rfs,
            backend=cfg.lwpr_backend,
            **lwpr_params(cfg, self.n_in),
        )
        self._raw: list[deque[float]] = [deque(maxlen=cfg.label_delay) for _ in self.dense]
        self._pending: list[deque[tuple[WindowSummary, np.ndarray]]] = [deque() for _ in self.dense]
        self.n_labelled = 0
        #: False for beta = 0: the likelihood is unused, so nothing is learned or predicted
        self.learning = cfg.beta > 0.0
        self._cold = tuple(self._cold_prediction(g.shape[0]) for g in self.dense)

    @staticmethod
    def _cold_prediction(n: int) -> RewardPrediction:
        cold = (np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool))
        for a in cold:
            a.setflags(write=False)
        return RewardPrediction(*cold, Coverage(0.0, 0.0, 0.0, 0))

    def reset(self) -> None:
        """Forget everything learned: empty queue and buffers."""
        self.queue.reset()
        for buffer in (*self._raw, *self._pending):
            buffer.clear()
        self.n_labelled = 0

    def _bases(self, group: int, summary: WindowSummary, candidates: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        return evaluate_bases(
            summary,
            candidates,
            form=cfg.bases,
            is_speed=self.is_speed[group],
            speed_floor=cfg.speed_floor,
            candidate_input=cfg.candidate_input,
        )

    def learn_and_predict(
        self, raw_values: Sequence[float], summaries: Sequence[WindowSummary]
    ) -> tuple[RewardPrediction, ...]:
        """Learn the labels now known, predict every dimension's dense set of t+1, rotate.

        ``raw_values[g]`` is this tick's stick on dimension g and ``summaries[g]`` its window
        including this tick's selection. Call ``draw_training`` for every dimension afterwards.
        """
        if not self.learning:
            return self._cold
        cfg = self.cfg
        for raw, value in zip(self._raw, raw_values, strict=True):
            raw.append(float(value))
        X = Y = None
        if all(len(p) == cfg.label_delay for p in self._pending):
            X = np.empty((self.groups, cfg.train_samples, self.n_in))
            Y = np.empty((self.groups, cfg.train_samples))
            for g in range(self.groups):
                old_summary, drawn = self._pending[g].popleft()
                own = self._raw[g][0]  # the stick at t-H+1, the tick those candidates were for
                candidates = np.append(drawn, own)
                future = np.fromiter(self._raw[g], float)
                Y[g] = hindsight_labels(candidates, future, cfg.sigma_u)
                X[g] = self._bases(g, old_summary, candidates)
            self.n_labelled += 1
        rows = [self._bases(g, s, self.dense[g]) for g, s in enumerate(summaries)]
        # learn, predict every front model and rotate: one call (one kernel call when compiled)
        return tuple(self._prediction(p) for p in self.queue.tick(X, Y, rows))

    @staticmethod
    def _prediction(pred: Any) -> RewardPrediction:
        trusted = np.asarray(pred.trusted, dtype=bool)
        conf = np.asarray(pred.conf, dtype=float)
        n_trusted = int(trusted.sum())
        if n_trusted:
            tc = conf[trusted]
            conf_median, conf_max = float(np.median(tc)), float(np.max(tc))
        else:
            conf_median = conf_max = 0.0
        coverage = Coverage(n_trusted / trusted.shape[0], conf_median, conf_max, int(pred.n_rfs))
        return RewardPrediction(np.asarray(pred.mean, dtype=float), conf, trusted, coverage)

    def draw_training(self, group: int, summary: WindowSummary, rng: np.random.Generator) -> None:
        """Draw dimension ``group``'s training candidates of this tick (labelled H ticks later;
        ``summary`` as given to ``learn_and_predict``); the draw happens even when not learning,
        so the generator's stream does not depend on ``beta``."""
        idx = stratified_indices(rng, self.dense[group].shape[0], self.cfg.train_samples - 1)
        if self.learning:
            self._pending[group].append((summary, self.dense[group][idx]))

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue identically, as plain data: queue and buffers (the
        buffers as one list per dimension)."""
        return {
            "queue": self.queue.to_dict(),
            "raw": [list(r) for r in self._raw],
            "pending": [[(astuple(s), d.copy()) for s, d in p] for p in self._pending],
            "n_labelled": self.n_labelled,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from ``state_dict`` output (deep-copied, so the source stays untouched);
        ValueError if it holds another number of dimensions."""
        queue = ModelQueue.from_dict(state["queue"], backend=self.cfg.lwpr_backend)
        if queue.groups != self.groups or len(state["raw"]) != self.groups:
            raise ValueError(f"reward state does not hold {self.groups} dimension(s)")
        self.queue = queue
        self._raw = [
            deque((float(v) for v in raw), maxlen=self.cfg.label_delay) for raw in state["raw"]
        ]
        self._pending = [
            deque((WindowSummary(*s), np.array(d, dtype=float)) for s, d in pending)
            for pending in state["pending"]
        ]
        self.n_labelled = int(state["n_labelled"])


def merge_dimension_states(states: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """One ``RewardModel.state_dict`` from the per-dimension reward states of engine state
    version 2 (one single-dimension queue and buffer per adapted dimension)."""
    queues = [s["queue"] for s in states]
    queue = dict(queues[0])
    if len(queues) > 1:
        queue["groups"] = len(queues)
        queue["retired_capacity_hits"] = [q["retired_capacity_hits"] for q in queues]
        queue["models"] = [q["models"] for q in queues]
    return {
        "queue": queue,
        "raw": [s["raw"] for s in states],
        "pending": [s["pending"] for s in states],
        "n_labelled": states[0]["n_labelled"],
    }
