"""IntentEngine: the per-tick intent model, a cheap ``select`` and a costly ``observe_and_prepare``.

Public API (contract 2)::

    engine = IntentEngine(EngineConfig(), seed=1)
    sel = engine.select(raw)                  # raw: (3,) stick units (speed, yaw, climb)
    rec = engine.observe_and_prepare(raw, sel)  # learn, prepare the next available set
    rec = engine.observe_and_prepare(raw, sel, ctx)  # ctx: the VehicleContext at the tick
    rec.prepared                              # PreparedSet for the next tick (picklable)
    rec.as_flat_dict(compute_us=...)          # one flight-log row
    Selector(cfg).select(rec.prepared, raw)   # the same selection in another process
    Selector(cfg).raw(raw)                    # the fallback when no set is ready

``select`` runs only the selector over the prepared set. ``observe_and_prepare``
takes the raw action and the selection that was flown at this tick t, updates
the reward model (``intent.reward``: one LWPR queue per adapted dimension, all
of them groups of one grouped queue, so three adapted dimensions learn their
samples in one batched pass instead of one after the other), forms each adapted
dimension's belief (``intent.belief``) and draws the available set for t+1.
The generator's draws come in a fixed order per tick: for each adapted
dimension, its training draw, then its resampling offset. Deterministic given
the seed: same inputs give bit-identical records, and ``state_dict`` /
``load_state_dict`` continue identically (exact replay of a flight log).
Cold start (no history, no trusted field) gives a uniform belief over the
full dense set: the first selection is the raw input. With ``hold_ticks`` > 0
the prepared set also carries, per adapted dimension, this tick's selection
and the range of the last ``hold_ticks`` raw sticks, for the selector's hold rule.
No clock and no I/O: the caller measures compute time and passes it to ``as_flat_dict``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np

from intent.bases import summarize_window
from intent.belief import (
    available_indices,
    belief_moments,
    log_likelihood,
    log_prior,
    normalize_log,
    systematic_counts,
)
from intent.centre import CentreModel
from intent.config import DIMENSIONS, EngineConfig
from intent.context import VehicleContext
from intent.predictive import (
    NoiseModel,
    centre_ramp_width,
    knob_correction_weight,
    knob_gain,
    knob_rate_gain,
    knob_width,
    log_predictive_belief,
    prior_width,
)
from intent.reward import RewardModel, merge_dimension_states
from intent.route_memory import RouteMemory, Suggestion
from intent.selector import PreparedSet, Selection, Selector, checked_raw
from intent.strength import STRENGTHS, StrengthEstimator

#: 3: one grouped reward state ("reward"); 2 (still loaded): one per adapted dimension ("rewards")
STATE_VERSION = 3


@dataclass(frozen=True, eq=False)
class TickRecord:
    """What one tick learned and prepared (design section 6); picklable; ``as_flat_dict``.

    Arrays are (3,) over (speed, yaw, climb). On a non-adapted dimension the
    belief mean and bounds equal the selected level and the model fields are 0.
    """

    tick: int
    raw: np.ndarray
    selected: np.ndarray
    action: np.ndarray
    assisted: bool
    authority: bool
    belief_mean: np.ndarray
    belief_lower: np.ndarray
    belief_upper: np.ndarray
    front_n_rfs: np.ndarray
    trusted_fraction: np.ndarray
    conf_median: np.ndarray
    n_available: np.ndarray
    n_labelled: int
    prepared: PreparedSet
    held: bool = False

    def as_flat_dict(self, compute_us: float = 0.0) -> dict[str, float | int | bool]:
        """One flat row with stable keys whatever the config (``compute_us`` from the caller)."""
        row: dict[str, float | int | bool] = {"tick": self.tick}
        for i, name in enumerate(DIMENSIONS):
            row[f"raw_{name}"] = float(self.raw[i])
            row[f"sel_{name}"] = float(self.selected[i])
        row["sel_speed_m_s"] = float(self.action[0])
        row["sel_yaw_rate_rad_s"] = float(self.action[1])
        row["sel_climb_norm"] = float(self.action[2])
        row["assisted"] = self.assisted
        row["authority"] = self.authority
        row["held"] = self.held
        for i, name in enumerate(DIMENSIONS):
            row[f"belief_mean_{name}"] = float(self.belief_mean[i])
            row[f"belief_lo_{name}"] = float(self.belief_lower[i])
            row[f"belief_hi_{name}"] = float(self.belief_upper[i])
            row[f"front_n_rfs_{name}"] = int(self.front_n_rfs[i])
            row[f"trusted_frac_{name}"] = float(self.trusted_fraction[i])
            row[f"conf_median_{name}"] = float(self.conf_median[i])
            row[f"n_available_{name}"] = int(self.n_available[i])
        row["n_labelled"] = self.n_labelled
        row["compute_us"] = float(compute_us)
        return row

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TickRecord):
            return NotImplemented
        a, b = self.__dict__, other.__dict__
        for key, value in a.items():
            if isinstance(value, np.ndarray):
                if not np.array_equal(value, b[key]):
                    return False
            elif value != b[key]:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]


class IntentEngine:
    """The adaptive motion-primitive engine of the paper's section 2, one instance per flight."""

    def __init__(self, config: EngineConfig, seed: int = 0) -> None:
        if not isinstance(config, EngineConfig):
            raise ValueError(f"config must be an EngineConfig, got {type(config).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ValueError(f"seed={seed!r} is not allowed: expected a non-negative integer")
        self.config = config
        self.seed = int(seed)
        self.selector = Selector(config)
        self.library = self.selector.library
        self._dims = config.adapted_dims
        self._dense = tuple(self.library.grids[d] for d in self._dims)
        # extremes and zero of every dense set are always available (full authority)
        self._always = tuple(np.array([0, (g.size - 1) // 2, g.size - 1]) for g in self._dense)
        self.reset()

    def reset(self) -> None:
        """Back to the state after construction (same seed): no history, fresh models."""
        cfg = self.config
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._tick = 0
        self._history = np.zeros((cfg.window, 3))
        self._n_hist = 0
        self._raw_recent = np.zeros((cfg.hold_ticks, 3))
        self._n_raw = 0
        self._reward = self._new_reward_model()
        self._noise = NoiseModel(cfg, len(self._dims))
        # predictive belief: the prior centre of the coming tick and the intention's rate
        self._centre: list[float | None] = [None] * len(self._dims)
        self._rate = [0.0] * len(self._dims)
        self._width = [self.config.predict_std] * len(self._dims)
        self._centre_models = self._new_centre_models()
        self._strength_models = self._new_strength_models()
        self._strength = [cfg.assist_strength] * len(self._dims)
        self._memory = RouteMemory(cfg) if cfg.memory_enabled else None
        self._suggestion: Suggestion | None = None
        self._prepared = self._cold_set()

    def _new_strength_models(self) -> list[StrengthEstimator]:
        cfg = self.config
        gains = tuple(knob_gain(s, cfg.sigma_sel) for s in STRENGTHS)
        return [
            StrengthEstimator(
                gains,
                tuple(min(cfg.knob_rate_gain, knob_rate_gain(g)) for g in gains),
                1.0 / cfg.rate_hz,
                cfg.centre_label_sigma,
                cfg.strength_forgetting,
                cfg.strength_warmup,
            )
            for _ in self._dims
        ]

    @property
    def strength(self) -> tuple[float, ...]:
        """The strength each adapted dimension flies with now (the knob's, or the learned one)."""
        return tuple(self._strength)

    def _knob_width(self, i: int, stick: float) -> float:
        """Under the knob: learn this tick's stick into the strength bank (with
        ``strength_adapt``), move the dimension's strength towards the bank's choice, and
        return the prior width of that strength."""
        cfg = self.config
        if cfg.strength_adapt:
            model = self._strength_models[i]
            model.observe(stick)
            target = model.strength(cfg.assist_strength)
            rate = (
                1.0
                if cfg.strength_tau_s == 0.0
                else min(1.0, 1.0 / (cfg.rate_hz * cfg.strength_tau_s))
            )
            self._strength[i] += rate * (target - self._strength[i])
        return knob_width(self._strength[i])

    def _new_centre_models(self) -> list[CentreModel]:
        return [CentreModel.from_config(self.config) for _ in self._dims]

    @property
    def _learned_centre(self) -> bool:
        cfg = self.config
        return cfg.beta > 0.0 and cfg.predict_centre == "learned"

    def _new_reward_model(self) -> RewardModel:
        return RewardModel(self.config, self._dense, tuple(d == 0 for d in self._dims))

    def _cold_set(self) -> PreparedSet:
        values = tuple(g.copy() for g in self._dense)
        logb = tuple(np.full(g.size, -np.log(g.size)) for g in self._dense)
        return self._build(0, values, logb)

    def _build(
        self, tick: int, values: tuple, log_belief: tuple, hold: tuple | None = None
    ) -> PreparedSet:
        cfg = self.config
        return PreparedSet.build(
            tick, self._dims, values, log_belief, cfg.selector, cfg.sigma_sel, hold
        )

    def _hold_info(self, u: np.ndarray, sel: np.ndarray) -> tuple | None:
        """Remember this tick's stick; the hold rule's (selection, lowest, highest) per dimension
        once ``hold_ticks`` sticks are known (None before, or with the hold off)."""
        n = self.config.hold_ticks
        if n == 0:
            return None
        recent = self._raw_recent
        recent[:-1] = recent[1:]
        recent[-1] = u
        self._n_raw = min(self._n_raw + 1, n)
        if self._n_raw < n:
            return None
        lo, hi = recent.min(axis=0), recent.max(axis=0)
        return tuple((float(sel[d]), float(lo[d]), float(hi[d])) for d in self._dims)

    @property
    def route_memory(self) -> RouteMemory | None:
        """The route memory (``memory_enabled``), for inspection; the engine owns it."""
        return self._memory

    @property
    def memory_weight(self) -> tuple[float, ...]:
        """The route memory's weight on each adapted dimension at the last tick (0 without one)."""
        s = self._suggestion
        return tuple(0.0 if s is None else s.weight[d] for d in self._dims)

    @property
    def tick(self) -> int:
        """Number of ticks observed so far (the tick the prepared set is for)."""
        return self._tick

    @property
    def reward_model(self) -> RewardModel:
        """The reward model of the adapted dimensions, group g for the g-th adapted dimension
        (for inspection; the engine owns it)."""
        return self._reward

    @property
    def prepared(self) -> PreparedSet:
        """The available set for the next ``select``."""
        return self._prepared

    def select(self, raw_action: np.ndarray) -> Selection:
        """Cheap half: the selector over the prepared set (the code of ``Selector.select``)."""
        return self.selector.select(self._prepared, raw_action)

    def observe_and_prepare(
        self,
        raw_action: np.ndarray,
        selection: Selection,
        context: VehicleContext | None = None,
    ) -> TickRecord:
        """Expensive half: learn from this tick's raw action and selection, prepare the next set.

        ``context`` is the vehicle's state at this tick (``intent.context``), or None when it is
        not known; None gives exactly the engine without context.
        Raises ValueError, with no state changed, for a non-finite or misshaped
        raw action or selection, or a context that is not a ``VehicleContext``.
        """
        u, sel = self._checked_tick(raw_action, selection, context)
        window = self._remember_selection(sel)
        if self.config.belief_model == "predictive":
            return self._observe_predictive(u, sel, selection, context)
        return self._observe_reward(u, sel, selection, window)

    @staticmethod
    def _checked_tick(
        raw_action: np.ndarray, selection: Selection, context: VehicleContext | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The tick's raw stick and its selection's stick clipped to [-1, 1], both (3,) stick
        units; ValueError for bad input, before any state changes (so a rejected tick is as if
        it never came)."""
        u = checked_raw(raw_action)
        if not isinstance(selection, Selection):
            raise ValueError(f"selection must be a Selection, got {type(selection).__name__}")
        if context is not None and not isinstance(context, VehicleContext):
            raise ValueError(
                f"context must be a VehicleContext or None, got {type(context).__name__}"
            )
        sel = np.array(selection.stick, dtype=float)
        if sel.shape != (3,) or not np.isfinite(sel).all():
            raise ValueError(
                f"selection.stick={sel.tolist()!r} is not allowed: expected 3 finite values"
            )
        np.clip(sel, -1.0, 1.0, out=sel)
        return u, sel

    def _remember_selection(self, sel: np.ndarray) -> np.ndarray:
        """Push this tick's selection into the history; the filled part of the window,
        (n, 3) stick units oldest first (the reward bases read it)."""
        cfg = self.config
        hist = self._history
        hist[:-1] = hist[1:]
        hist[-1] = sel
        self._n_hist = min(self._n_hist + 1, cfg.window)
        return hist[cfg.window - self._n_hist :]

    def _observe_predictive(
        self,
        u: np.ndarray,
        sel: np.ndarray,
        selection: Selection,
        context: VehicleContext | None,
    ) -> TickRecord:
        """The predictive belief's tick: the route memory's suggestion from the context, the
        belief of every adapted dimension and the draw of the set for t+1, the record."""
        if self._memory is not None:
            self._suggestion = self._memory.observe(u, context, self._tick / self.config.rate_hz)
        moments = (sel.copy(), sel.copy(), sel.copy())
        values: list[np.ndarray] = []
        logbs: list[np.ndarray] = []
        self._prepare_predictive(u, sel, bool(selection.authority), values, logbs, moments)
        coverage = self._predictive_coverage(values)
        return self._finish(
            u, sel, selection, values, logbs, moments, coverage, self._noise.n_labelled
        )

    def _observe_reward(
        self, u: np.ndarray, sel: np.ndarray, selection: Selection, window: np.ndarray
    ) -> TickRecord:
        """The paper's Eq. 2 belief's tick: the reward model learns this tick's sample and
        predicts over the dense set; per adapted dimension its training draw, the belief
        (likelihood times the motion prior) and the draw of the set for t+1; the record.
        The generator's draws come in this order: training, then resampling, per dimension."""
        cfg = self.config
        speeds = window[:, 0]
        summaries = [summarize_window(window[:, d], speeds) for d in self._dims]
        preds = self._reward.learn_and_predict([float(u[d]) for d in self._dims], summaries)
        moments = (sel.copy(), sel.copy(), sel.copy())
        n_rfs3 = np.zeros(3, dtype=np.int64)
        trusted3 = np.zeros(3)
        conf3 = np.zeros(3)
        n_avail3 = np.ones(3, dtype=np.int64)
        values: list[np.ndarray] = []
        logbs: list[np.ndarray] = []
        for i, d in enumerate(self._dims):
            pred = preds[i]
            self._reward.draw_training(i, summaries[i], self._rng)
            log_w = log_likelihood(pred.mean, pred.conf, pred.trusted, cfg.beta, cfg.conf_cap)
            log_w += log_prior(self._dense[i], float(sel[d]), cfg.prior, cfg.prior_std)
            self._draw_set(i, d, log_w, values, logbs, moments)
            n_rfs3[d] = pred.coverage.n_rfs
            trusted3[d] = pred.coverage.trusted_fraction
            conf3[d] = pred.coverage.conf_median
            n_avail3[d] = values[i].size
        coverage = (n_rfs3, trusted3, conf3, n_avail3)
        return self._finish(
            u, sel, selection, values, logbs, moments, coverage, self._reward.n_labelled
        )

    def _draw_set(
        self,
        i: int,
        d: int,
        log_w: np.ndarray,
        values: list[np.ndarray],
        logbs: list[np.ndarray],
        moments: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> None:
        """Normalize the unnormalized log belief ``log_w`` over the ``i``-th adapted dense set
        (dimension ``d``), draw the available set for t+1 from it (one draw of the generator:
        the systematic resampling's offset; the extremes and zero always in), append its values
        and log beliefs, and write the belief's mean and its two-std bounds into ``moments``."""
        cfg = self.config
        dense = self._dense[i]
        weights, log_weights = normalize_log(log_w)
        counts = systematic_counts(weights, cfg.available_count, cfg.eps, float(self._rng.random()))
        idx = available_indices(counts, self._always[i])
        values.append(dense[idx])
        logbs.append(log_weights[idx])
        m, sd = belief_moments(dense, weights)
        mean3, lower3, upper3 = moments
        mean3[d], lower3[d], upper3[d] = m, m - 2.0 * sd, m + 2.0 * sd

    def _finish(
        self,
        u: np.ndarray,
        sel: np.ndarray,
        selection: Selection,
        values: list[np.ndarray],
        logbs: list[np.ndarray],
        moments: tuple[np.ndarray, np.ndarray, np.ndarray],
        coverage: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        n_labelled: int,
    ) -> TickRecord:
        """Advance the tick, build the prepared set for t+1 and the tick's record."""
        self._tick += 1
        self._prepared = self._build(
            self._tick, tuple(values), tuple(logbs), self._hold_info(u, sel)
        )
        mean3, lower3, upper3 = moments
        n_rfs3, trusted3, conf3, n_avail3 = coverage
        return TickRecord(
            tick=self._tick - 1,
            raw=u,
            selected=sel,
            action=self.library.to_physical(sel),
            assisted=bool(selection.assisted),
            authority=bool(selection.authority),
            belief_mean=mean3,
            belief_lower=lower3,
            belief_upper=upper3,
            front_n_rfs=n_rfs3,
            trusted_fraction=trusted3,
            conf_median=conf3,
            n_available=n_avail3,
            n_labelled=n_labelled,
            prepared=self._prepared,
            held=bool(selection.held),
        )

    def _prepare_predictive(
        self,
        u: np.ndarray,
        sel: np.ndarray,
        authority: bool,
        values: list[np.ndarray],
        logbs: list[np.ndarray],
        moments: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> None:
        """The predictive belief (``intent.predictive``) of every adapted dimension for t+1:
        update the intention's rate from this tick's residual, extrapolate at constant
        velocity, centre the prior on the learned correction of that extrapolation
        (``intent.centre``; the extrapolation itself with learning off), size it by the
        learned error (or noise), move it towards the route memory's suggestion, draw the
        available set."""
        noise_used = self._noise_sizes_prior
        if noise_used:
            self._noise.learn(tuple(float(u[d]) for d in self._dims))
        self._noise_now = []
        for i, d in enumerate(self._dims):
            stick = float(u[d])
            knob_w, knob_base_w2 = self._knob_widths(i, stick)
            # the authority rule decided this dimension (not merely another one: with adapt all a
            # centred climb stick must not reset the yaw belief to the selection every tick)
            forced = authority and self.selector.authority_value(d, stick) is not None
            centre = self._extrapolated_centre(
                i, stick, float(sel[d]), forced, knob_w, knob_base_w2
            )
            if self._learned_centre:
                centre = self._corrected_centre(i, stick, centre)
            width = self._predictive_width(i, centre, knob_w, noise_used)
            if self._suggestion is not None:
                centre, width = self._remembered(d, centre, width)
            self._draw_set(i, d, self._predictive_log_w(i, centre, width), values, logbs, moments)
        if noise_used:
            self._noise.rotate()

    @property
    def _noise_sizes_prior(self) -> bool:
        """Whether the noise queue sizes the prior this tick, and so learns: not under the
        strength knob, nor under the learned centre's error width."""
        cfg = self.config
        return (
            cfg.beta > 0.0
            and not cfg.strength_knob
            and not (self._learned_centre and cfg.centre_width == "error")
        )

    def _knob_widths(self, i: int, stick: float) -> tuple[float, float]:
        """Under the strength knob, the prior width of the ``i``-th adapted dimension in stick
        units (narrowed towards the centred stick by the centre ramp) and the square of the
        knob's own width (the rate gain follows the knob, not the ramp); (0, 0) without it."""
        cfg = self.config
        knob_w = self._knob_width(i, stick) if cfg.strength_knob else 0.0
        base_w2 = knob_w * knob_w
        if cfg.strength_knob and cfg.knob_centre_ramp > 0.0:
            knob_w = centre_ramp_width(
                knob_w, stick, cfg.knob_centre_ramp, cfg.sigma_sel, cfg.predict_std_max
            )
        return knob_w, base_w2

    def _extrapolated_centre(
        self,
        i: int,
        stick: float,
        selected: float,
        forced: bool,
        knob_w: float,
        knob_base_w2: float,
    ) -> float:
        """The constant-velocity recurrence of the ``i``-th adapted dimension: the intention's
        estimate at this tick (the selection while there is no prior yet or the authority rule
        decided, else the posterior mean given the prior and the stick), its rate updated from
        the residual, and the estimate extrapolated to t+1 in [-1, 1] stick units (stored as
        the next tick's prior centre and returned)."""
        cfg = self.config
        dt_s = 1.0 / cfg.rate_hz
        centre = self._centre[i]
        if centre is None or forced:
            estimate = selected  # no prior yet, or the authority rule decided
        else:
            # the posterior mean of the intention given this tick's prior and stick (the
            # selection is this value on the available grid); its residual drives the rate.
            # Under a learned centre this recurrence runs with the fixed gain and its
            # extrapolation is the base that the learned correction moves
            residual = stick - centre
            if cfg.strength_knob:
                w2 = knob_w * knob_w  # the knob sets the extrapolation's gain too
            else:
                w2 = (cfg.predict_std if self._learned_centre else self._width[i]) ** 2
            estimate = centre + w2 / (w2 + cfg.sigma_sel**2) * residual
            if cfg.strength_knob:
                alpha = knob_base_w2 / (knob_base_w2 + cfg.sigma_sel**2)
                rate_gain = min(cfg.knob_rate_gain, knob_rate_gain(alpha))
                self._rate[i] += rate_gain * residual / dt_s
            else:
                self._rate[i] += cfg.predict_rate_gain * residual / dt_s
        nxt = min(1.0, max(-1.0, estimate + self._rate[i] * dt_s))
        self._centre[i] = nxt
        return nxt

    def _corrected_centre(self, i: int, stick: float, extrapolated: float) -> float:
        """The learned correction of the extrapolation (the extrapolation while cold), in
        [-1, 1] stick units; the centre model learns this tick's stick."""
        learned = self._centre_models[i].observe(stick, extrapolated)
        if self.config.strength_knob:
            # the heavy end fades the learned correction out: it is trained to undo lag,
            # so under heavy smoothing it would make the command rougher again
            learned = extrapolated + knob_correction_weight(self._strength[i]) * (
                learned - extrapolated
            )
        return min(1.0, max(-1.0, learned))

    def _predictive_width(self, i: int, centre: float, knob_w: float, noise_used: bool) -> float:
        """The prior's width in stick units for the ``i``-th adapted dimension: the knob's, the
        learned centre's error std (scaled, against the noise under ``centre_width`` ratio,
        clamped), or the width of the learned noise; it also records what sized it for the
        tick's record and keeps it for the next tick's gain."""
        cfg = self.config
        noise, n_rfs = self._noise.noise_std(i, centre) if noise_used else (None, 0)
        model = self._centre_models[i]
        if cfg.strength_knob:
            self._noise_now.append((None, 0))
            width = knob_w
        elif self._learned_centre and cfg.centre_width != "noise" and model.n_labelled > 0:
            error = model.error_std
            self._noise_now.append((error, 0))
            width = cfg.centre_width_scale * error
            if cfg.centre_width == "ratio" and noise is not None:
                width *= cfg.noise_ref / noise
            width = min(max(width, cfg.predict_std_min), cfg.predict_std_max)
        else:
            self._noise_now.append((noise, n_rfs))
            width = prior_width(cfg, noise)
        self._width[i] = width
        return width

    def _predictive_log_w(self, i: int, centre: float, width: float) -> np.ndarray:
        """The unnormalized log belief over the ``i``-th adapted dense set: the predictive prior
        at ``centre`` of ``width`` (stick units); flat with the uniform prior or the knob at 0."""
        cfg = self.config
        dense = self._dense[i]
        if cfg.prior == "uniform" or (cfg.strength_knob and cfg.assist_strength == 0.0):
            return np.zeros(dense.shape[0])
        return log_predictive_belief(dense, centre, width, cfg.predict_tail)

    def _remembered(self, d: int, centre: float, width: float) -> tuple[float, float]:
        """The prior's centre moved towards the route memory's suggestion on dimension ``d``
        and its width narrowed, both by the memory's weight (unchanged at weight 0: the engine
        without memory, exactly). Only the belief of the coming tick moves: the recurrence and
        the learned centre go on from their own state."""
        s = self._suggestion
        weight = s.weight[d] if s is not None else 0.0
        if weight <= 0.0:
            return centre, width
        cfg = self.config
        centre += cfg.memory_pull * weight * (s.stick[d] - centre)
        if cfg.memory_narrow > 0.0:
            narrowed = width * (1.0 - cfg.memory_narrow * weight)
            width = max(narrowed, min(width, cfg.predict_std_min))
        return min(1.0, max(-1.0, centre)), width

    def _predictive_coverage(
        self, values: list[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Record fields of the predictive belief: the noise queue's front field count, whether
        a learned quantity sized the prior (1) or the fixed width was used (0), that quantity
        (the noise std, or the learned centre's error std under ``centre_width`` error or
        ratio), the set sizes."""
        n_rfs3 = np.zeros(3, dtype=np.int64)
        trusted3 = np.zeros(3)
        conf3 = np.zeros(3)
        n_avail3 = np.ones(3, dtype=np.int64)
        for i, d in enumerate(self._dims):
            noise, n_rfs = self._noise_now[i]
            n_rfs3[d] = n_rfs
            trusted3[d] = 0.0 if noise is None else 1.0
            conf3[d] = 0.0 if noise is None else noise
            n_avail3[d] = values[i].size
        return n_rfs3, trusted3, conf3, n_avail3

    def state_dict(self) -> dict[str, Any]:
        """A deep, picklable snapshot from which ``load_state_dict`` continues bit-identically."""
        p = self._prepared
        return copy.deepcopy(
            {
                "version": STATE_VERSION,
                "config": self.config.to_mapping(),
                "seed": self.seed,
                "tick": self._tick,
                "rng": self._rng.bit_generator.state,
                "history": self._history,
                "n_hist": self._n_hist,
                "raw_recent": self._raw_recent,
                "n_raw": self._n_raw,
                "reward": self._reward.state_dict(),
                "predictive": {
                    "centre": list(self._centre),
                    "rate": list(self._rate),
                    "width": list(self._width),
                    "noise": self._noise.state_dict(),
                    "centre_models": [m.state_dict() for m in self._centre_models],
                    "strength_models": [m.state_dict() for m in self._strength_models],
                    "strength": list(self._strength),
                },
                "memory": None if self._memory is None else self._memory.state_dict(),
                "prepared": {
                    "tick": p.tick,
                    "values": list(p.values),
                    "log_belief": list(p.log_belief),
                    "hold": p.hold,
                },
            }
        )

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a ``state_dict`` of an engine with the same config (this version's, or
        version 2's with one reward state per adapted dimension); ValueError otherwise."""
        version = state.get("version")
        if version not in (2, STATE_VERSION):
            raise ValueError(
                f"state version {version!r} is not supported: expected 2 or {STATE_VERSION}"
            )
        if state["config"] != self.config.to_mapping():
            raise ValueError("state was taken with a different EngineConfig")
        state = copy.deepcopy(state)
        rng = np.random.Generator(np.random.PCG64())
        rng.bit_generator.state = state["rng"]
        reward = self._new_reward_model()
        if version == 2:
            if len(state["rewards"]) != len(self._dims):
                raise ValueError(f"state does not hold {len(self._dims)} reward state(s)")
            reward.load_state_dict(merge_dimension_states(state["rewards"]))
        else:
            reward.load_state_dict(state["reward"])
        self.seed = int(state["seed"])
        self._rng = rng
        self._tick = int(state["tick"])
        self._history = np.array(state["history"], dtype=float)
        self._n_hist = int(state["n_hist"])
        self._raw_recent = np.array(state["raw_recent"], dtype=float).reshape(-1, 3)
        self._n_raw = int(state["n_raw"])
        self._reward = reward
        noise = NoiseModel(self.config, len(self._dims))
        predictive = state.get("predictive")  # absent in states of the reward-only engine
        if predictive is not None:
            noise.load_state_dict(predictive["noise"])
            self._centre = [None if c is None else float(c) for c in predictive["centre"]]
            self._rate = [float(v) for v in predictive["rate"]]
            self._width = [float(v) for v in predictive["width"]]
        centre_models = self._new_centre_models()
        for model, saved in zip(
            centre_models, (predictive or {}).get("centre_models", ()), strict=False
        ):
            model.load_state_dict(saved)
        self._centre_models = centre_models
        strength_models = self._new_strength_models()
        for model, saved in zip(
            strength_models, (predictive or {}).get("strength_models", ()), strict=False
        ):
            model.load_state_dict(saved)
        self._strength_models = strength_models
        self._strength = [
            float(v)
            for v in (predictive or {}).get(
                "strength", [self.config.assist_strength] * len(self._dims)
            )
        ]
        if predictive is None:
            self._centre = [None] * len(self._dims)
            self._rate = [0.0] * len(self._dims)
            self._width = [self.config.predict_std] * len(self._dims)
        self._noise = noise
        self._memory = RouteMemory(self.config) if self.config.memory_enabled else None
        self._suggestion = None
        if self._memory is not None and state.get("memory") is not None:
            self._memory.load_state_dict(state["memory"])
        p = state["prepared"]
        self._prepared = self._build(
            int(p["tick"]), tuple(p["values"]), tuple(p["log_belief"]), p["hold"]
        )
