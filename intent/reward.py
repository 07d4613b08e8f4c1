"""Reward model of one adapted dimension: k queued LWPR models on delayed hindsight labels.

Timeline of one tick t (``RewardModel.step``): the training candidates drawn
at tick t-H are labelled now that the stick of ticks t-H+1 .. t is known,
``y(c) = exp(-(c - u_bar)^2 / (2 sigma_u^2))`` with ``u_bar`` the mean of
those H raw values; the candidates are S-1 drawn stratified over the dense
set plus the pilot's own action at t-H+1. Every queued model learns these S
samples; the front model (the oldest, which has seen exactly the last k
ticks) predicts reward mean, confidence and trust for every dense candidate
of t+1; then it is popped and a fresh model is pushed. Memory is bounded by
k, H and the queue's receptive-field cap, whatever the flight's length.

``Coverage`` reports what fraction of the dense candidates the front model
covers with a trustworthy field carrying error statistics (design section 4
warns this can silently be zero) and the spread of its confidence.

With ``beta = 0`` (the prior-only engine) the belief ignores the likelihood, so the model
does not learn or predict at all: ``step`` only advances the generator as the training
draw would (the selections stay those of a learning model with a likelihood weight of
zero) and returns the cold prediction (no trusted candidate, zero mean and confidence, no
receptive field). The queue stays empty, ``n_labelled`` stays 0 and ``state_dict`` holds
the empty queue and buffers.
"""

from __future__ import annotations

from collections import deque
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
    """The LWPR queue of one adapted dimension with its delayed-label buffer."""

    def __init__(self, cfg: EngineConfig, dense: np.ndarray, is_speed: bool) -> None:
        self.cfg = cfg
        self.dense = dense
        self.is_speed = is_speed
        self.n_in = n_inputs(cfg.candidate_input)
        self.queue = ModelQueue(
            cfg.queue_length, self.n_in, max_rfs=cfg.lwpr_max_rfs, **lwpr_params(cfg, self.n_in)
        )
        self._raw: deque[float] = deque(maxlen=cfg.label_delay)
        self._pending: deque[tuple[WindowSummary, np.ndarray]] = deque()
        self.n_labelled = 0
        #: False for beta = 0: the likelihood is unused, so nothing is learned or predicted
        self.learning = cfg.beta > 0.0
        n = dense.shape[0]
        cold = (np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool))
        for a in cold:
            a.setflags(write=False)
        self._cold = RewardPrediction(*cold, Coverage(0.0, 0.0, 0.0, 0))

    def reset(self) -> None:
        """Forget everything learned: empty queue and buffers."""
        self.queue.reset()
        self._raw.clear()
        self._pending.clear()
        self.n_labelled = 0

    def _bases(self, summary: WindowSummary, candidates: np.ndarray) -> np.ndarray:
        cfg = self.cfg
        return evaluate_bases(
            summary,
            candidates,
            form=cfg.bases,
            is_speed=self.is_speed,
            speed_floor=cfg.speed_floor,
            candidate_input=cfg.candidate_input,
        )

    def step(
        self, raw_value: float, summary: WindowSummary, rng: np.random.Generator
    ) -> RewardPrediction:
        """One tick: learn the labels now known, predict the dense set of t+1, rotate the queue.

        ``raw_value`` is this tick's stick on this dimension and ``summary``
        the window including this tick's selection.
        """
        cfg = self.cfg
        if not self.learning:
            stratified_indices(rng, self.dense.shape[0], cfg.train_samples - 1)  # same stream
            return self._cold
        self._raw.append(raw_value)
        if len(self._pending) == cfg.label_delay:
            old_summary, drawn = self._pending.popleft()
            own = self._raw[0]  # the stick at t-H+1, the tick those candidates were offered for
            candidates = np.append(drawn, own)
            labels = hindsight_labels(candidates, np.fromiter(self._raw, float), cfg.sigma_u)
            self.queue.update(self._bases(old_summary, candidates), labels)
            self.n_labelled += 1
        pred = self.queue.predict_front(self._bases(summary, self.dense))
        self.queue.rotate()
        idx = stratified_indices(rng, self.dense.shape[0], cfg.train_samples - 1)
        self._pending.append((summary, self.dense[idx]))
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

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue identically, as plain data: queue and buffers."""
        return {
            "queue": self.queue.to_dict(),
            "raw": list(self._raw),
            "pending": [(astuple(s), d.copy()) for s, d in self._pending],
            "n_labelled": self.n_labelled,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore from ``state_dict`` output (deep-copied, so the source stays untouched)."""
        self.queue = ModelQueue.from_dict(state["queue"])
        self._raw = deque((float(v) for v in state["raw"]), maxlen=self.cfg.label_delay)
        self._pending = deque(
            (WindowSummary(*s), np.array(d, dtype=float)) for s, d in state["pending"]
        )
        self.n_labelled = int(state["n_labelled"])
