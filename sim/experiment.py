"""The paper's closed-loop experiment and its extensions: trials, sweeps, summary JSON, verdict.

``ExperimentConfig.from_mapping(yaml_dict)`` validates one table of ranges
(unknown keys are errors). ``run_experiment(cfg, sweep=..., progress=...)``
flies ``trials`` seeded trials of every condition (trial i uses seed
``seed + i`` for pilot and engine alike, so conditions are paired), always
including ``raw``, whose pooled prediction errors give the one JSE alpha every
condition is scored with (commanded yaw rate and raw stick separately).

Summary (``Experiment.summary``)::

    {"conditions": {name: {"jse_cmd": [...], "jse_stick": [...], "path_rms_m": [...],
                           "lap_s": [...]}},
     "intent_change_latency_ticks": {name: {"median": .., "per_trial": [...], "steps": n}},
     "sweeps": {"lpf": [{"params": {...}, "jse_cmd": .., "path_rms_m": .., ...}],
                "one_euro": [...], "alpha_beta": [...]},  # only with sweep=True
     "pareto": {name: {"dominated_by": [...], "front_jse_at_path_rms": ..}},  # with sweep
     "diagnostic": {name: {"ahead_ticks": [1, 8], "rms": {predictor: {"1": .., "8": ..}}}},
                                               # with diagnose=True (sim.diagnose)
     "paired": {"adaptive_vs_raw": {"jse_cmd": {"wins": .., "pairs": .., "ratio": ..,
                                                "ci95": [lo, hi]}, "path_rms_m": {...}}, ...},
     "targets": {...}, "alpha": {"cmd": .., "stick": ..}, "setup": {...}}

Sweep rows also give ``jse_cmd_median`` and ``path_rms_m_median`` (over the trials).
Sessions (``laps`` > 1 laps of a closed path per trial, ``carry_state``: each condition's
state carried from trial to trial) add per trial ``jse_cmd_first_lap``,
``path_rms_m_first_lap``, ``jse_cmd_later_laps``, ``path_rms_m_later_laps`` (null where the
trial has none), to sweep rows their means and medians, and ``sessions``: per condition the
first lap (trial 1 of a carried session) and the later laps (trials 2..N), mean and median
of each figure beside its ratio to raw's. ``run_experiment(..., jobs=N)``
flies the trials on N processes (``sim.parallel``) with the same summary for every N.

``lap_s`` is null for a trial that timed out. Pure computation on a simulated
clock (no I/O); the CLI lives in ``lab.commands.experiment``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from intent.config import YAW, EngineConfig
from intent.metrics import (
    intent_change_latency_ticks,
    jse_alpha,
    path_rms_m,
    steering_entropy,
)
from intent.params import Spec, validate
from sim.axes import (
    adapt_all_vs_yaw,
    axis_alphas,
    axis_latency,
    axis_trial_metrics,
    format_axes_table,
    judge_3d,
    targets_3d,
)
from sim.conditions import (
    DEFAULT_ORDER,
    Condition,
    condition_from_mapping,
    resolve_conditions,
    sweep_conditions,
)
from sim.diagnose import format_diagnostic, horizon_ticks, prediction_errors
from sim.fronts import judge_against_sweeps, pareto_front
from sim.parallel import Task, fly_tasks
from sim.paths import make_path
from sim.pilot import PROFILES, PilotProfile, pilot_axes
from sim.runner import TrialResult, TrialSetup, check_feasible
from sim.stats import paired_comparison
from vehicle.dynamics import QuadrotorParams
from vehicle.estimate import EstimateErrorParams
from vehicle.setpoints import SetpointConfig

_TOP_KEYS: dict[str, Spec] = {
    "trials": Spec(int, 1, 1000),
    "seed": Spec(int, 0, 2**31 - 1),
    "altitude_m": Spec(float, 0.5, 100.0),
    "timeout_factor": Spec(float, 1.1, 20.0),
    "latency_min_step": Spec(float, 0.01, 2.0, doc="intended-yaw step that counts (stick units)"),
    # sessions: laps of a closed course per trial, and one engine through every trial
    "laps": Spec(int, 1, 100, doc="laps of a closed path flown in one trial"),
    "carry_state": Spec(bool, doc="each condition's state carried from trial to trial"),
}
_SECTIONS = (
    "path",
    "pilot",
    "engine",
    "setpoints",
    "dynamics",
    "estimate",
    "conditions",
    "condition_defs",
)
_SWEEP_KEYS = (
    "lpf_weight",
    "one_euro_min_cutoff_hz",
    "one_euro_beta",
    "alpha_beta_alpha",
    "alpha_beta_beta",
)

DEFAULT_SWEEP: dict[str, tuple[float, ...]] = {
    "lpf_weight": (0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95),
    "one_euro_min_cutoff_hz": (0.1, 0.3, 1.0, 2.0, 5.0),
    "one_euro_beta": (0.0, 0.5, 1.0),
    # the alpha x beta grid spans the issue's settings (0.2/0.01, 0.1/0.002, 0.05/0.01) and
    # both sides of them: from heavy smoothing to nearly raw
    "alpha_beta_alpha": (0.05, 0.1, 0.2, 0.4, 0.7),
    "alpha_beta_beta": (0.002, 0.005, 0.01, 0.03),
}
#: the per-axis figures a sweep row also averages (three axes, ``sim.axes``)
_AXIS_SWEEP_KEYS = ("jse_speed", "jse_climb", "jse_sum", "path_rms_3d_m", "height_rms_m")
#: the engine range the experiment uses: 0.5 m/s is a speed level (stick 0.4 of 11 levels)
DEFAULT_ENGINE = {"speed_max_m_s": 1.25}


@dataclass(frozen=True)
class ExperimentConfig:
    """Everything an experiment run needs; build with ``from_mapping`` (YAML) or directly."""

    path: str = "lemniscate"
    path_params: Mapping[str, Any] = field(default_factory=dict)
    pilot: PilotProfile = PROFILES["novice"]
    pilot_name: str = "novice"
    engine: EngineConfig = field(default_factory=lambda: EngineConfig(**DEFAULT_ENGINE))
    setpoints: SetpointConfig = field(default_factory=SetpointConfig)
    dynamics: QuadrotorParams = field(default_factory=QuadrotorParams)
    #: the autopilot estimator's errors the pilot and the setpoints see (default: the truth)
    estimate: EstimateErrorParams = field(default_factory=EstimateErrorParams)
    conditions: tuple[Condition, ...] = field(
        default_factory=lambda: tuple(resolve_conditions(DEFAULT_ORDER))
    )
    trials: int = 10
    seed: int = 0
    altitude_m: float = 2.0
    timeout_factor: float = 3.0
    latency_min_step: float = 0.1
    laps: int = 1
    carry_state: bool = False
    sweep: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: dict(DEFAULT_SWEEP))

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> ExperimentConfig:
        """Validate a YAML mapping (see ``configs/experiment.yaml``); ValueError names the key."""
        d = dict(d or {})
        unknown = sorted(set(d) - set(_TOP_KEYS) - set(_SECTIONS) - {"sweep"})
        if unknown:
            allowed = ", ".join(sorted([*_TOP_KEYS, *_SECTIONS, "sweep"]))
            raise ValueError(f"unknown key experiment.{unknown[0]}: allowed are {allowed}")
        top = validate(_TOP_KEYS, {k: d[k] for k in _TOP_KEYS if k in d}, "experiment.")
        kwargs: dict[str, Any] = dict(top)
        path_section = dict(d.get("path") or {})
        if path_section:
            kwargs["path"] = str(path_section.pop("name", "lemniscate"))
            kwargs["path_params"] = path_section
            make_path(kwargs["path"], **path_section)  # validate now
        pilot_section = dict(d.get("pilot") or {})
        if pilot_section:
            # start from the novice profile unless the section names another one
            pilot_section.setdefault("profile", "novice")
            name = str(pilot_section["profile"])
            kwargs["pilot"] = PilotProfile.from_mapping(pilot_section)
            same = PROFILES.get(name) == kwargs["pilot"]
            kwargs["pilot_name"] = name if same else f"{name}+custom"
        kwargs["engine"] = EngineConfig.from_mapping({**DEFAULT_ENGINE, **(d.get("engine") or {})})
        if d.get("setpoints"):
            kwargs["setpoints"] = SetpointConfig.from_mapping(d["setpoints"])
        if d.get("dynamics"):
            kwargs["dynamics"] = QuadrotorParams.from_mapping(d["dynamics"])
        if d.get("estimate"):
            kwargs["estimate"] = EstimateErrorParams.from_mapping(d["estimate"])
        defs = d.get("condition_defs") or {}
        for name, spec in defs.items():
            condition_from_mapping(str(name), spec)
        names = d.get("conditions") or list(DEFAULT_ORDER) + [
            n for n in defs if n not in DEFAULT_ORDER
        ]
        kwargs["conditions"] = tuple(resolve_conditions(list(names), defs))
        if d.get("sweep"):
            sweep = dict(DEFAULT_SWEEP)
            for key, values in dict(d["sweep"]).items():
                if key not in _SWEEP_KEYS:
                    raise ValueError(
                        f"unknown key experiment.sweep.{key}: allowed are {', '.join(_SWEEP_KEYS)}"
                    )
                sweep[key] = tuple(float(v) for v in values)
            kwargs["sweep"] = sweep
        return cls(**kwargs)

    def trial_setup(self) -> TrialSetup:
        """The per-trial setup (path built, feasibility checked)."""
        setup = TrialSetup(
            path=make_path(self.path, **self.path_params),
            pilot=self.pilot,
            engine=self.engine,
            setpoint=self.setpoints,
            dynamics=self.dynamics,
            estimate=self.estimate,
            altitude_m=self.altitude_m,
            timeout_factor=self.timeout_factor,
            laps=self.laps,
        )
        check_feasible(setup)
        return setup

    def sweep_conditions(self) -> dict[str, list[Condition]]:
        """The LPF, 1€ and alpha-beta settings of ``--sweep`` as conditions."""
        return sweep_conditions(self.sweep)


ProgressFn = Callable[[int, int, str], None]


@dataclass
class Experiment:
    """Raw trial results of one run and the summary built from them."""

    config: ExperimentConfig
    results: dict[str, list[TrialResult]]
    sweep_results: dict[str, list[tuple[Condition, list[TrialResult]]]]
    summary: dict[str, Any]


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _trial_metrics(
    r: TrialResult, alpha_cmd: float, alpha_stick: float, alpha_axes: dict[str, float]
) -> dict[str, Any]:
    return {
        "jse_cmd": steering_entropy(r.cmd_yaw_rate_rad_s, r.dt_s, alpha_cmd),
        "jse_stick": steering_entropy(r.stick[:, YAW], r.dt_s, alpha_stick),
        "path_rms_m": path_rms_m(r.distance_m),
        "lap_s": _finite_or_none(r.lap_s),
        **axis_trial_metrics(r, alpha_axes),  # speed and climb too (sim.axes)
    }


#: the per-trial figures of sessions (``laps`` > 1 or ``carry_state``): the session's first
#: lap apart from its later laps
LAP_SPLIT_KEYS = (
    "jse_cmd_first_lap",
    "path_rms_m_first_lap",
    "jse_cmd_later_laps",
    "path_rms_m_later_laps",
)


def lap_split_metrics(
    r: TrialResult, alpha_cmd: float, *, first_of_session: bool
) -> dict[str, float | None]:
    """JSE and path RMS of a trial's ticks on the session's first lap and on its later laps
    (None where the trial has none: a carried trial after the first is all later laps)."""
    first = r.lap_index == 0 if first_of_session else np.zeros(r.n_ticks, dtype=bool)
    out: dict[str, float | None] = {}
    for part, mask in (("first_lap", first), ("later_laps", ~first)):
        enough = int(mask.sum()) >= 10  # a few ticks past a lap's end are not a lap
        cmd = r.cmd_yaw_rate_rad_s[mask]
        out[f"jse_cmd_{part}"] = steering_entropy(cmd, r.dt_s, alpha_cmd) if enough else None
        out[f"path_rms_m_{part}"] = path_rms_m(r.distance_m[mask]) if enough else None
    return out


def _lap_split_row(ms: list[dict[str, Any]]) -> dict[str, float | None]:
    """A sweep row's means and medians of the trials' lap-split figures (when flown)."""
    out: dict[str, float | None] = {}
    for key in LAP_SPLIT_KEYS:
        if key in ms[0]:
            out[key] = _mean_of_present(m[key] for m in ms)
            out[f"{key}_median"] = _median_of_present(m[key] for m in ms)
    return out


def session_split(conditions: Mapping[str, Any]) -> dict[str, Any]:
    """Per condition, the session's first lap (trial 1 under ``carry_state``) and its later
    laps (trials 2..N): the mean and median over the trials of JSE and path RMS, and each as
    a ratio to ``raw``'s same statistic."""
    out: dict[str, Any] = {}
    raw = conditions.get("raw")
    for name, c in conditions.items():
        parts = {}
        for part in ("first_lap", "later_laps"):
            row: dict[str, float | None] = {}
            for key in (f"jse_cmd_{part}", f"path_rms_m_{part}"):
                short = key.removesuffix(f"_{part}")
                for stat, fn in (("mean", _mean_of_present), ("median", _median_of_present)):
                    value = fn(c[key])
                    base = None if raw is None else fn(raw[key])
                    row[f"{short}_{stat}"] = value
                    row[f"{short}_{stat}_ratio_to_raw"] = (
                        None if value is None or not base else value / base
                    )
            parts[part] = row
        out[name] = parts
    return out


def _median_of_present(values) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else None


def _mean_of_present(values) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else None


def _latency(results: list[TrialResult], min_step: float) -> dict[str, Any]:
    per_trial = []
    all_steps = []
    for r in results:
        lat = intent_change_latency_ticks(r.intended_yaw, r.selected[:, YAW], min_step)
        all_steps.append(lat)
        per_trial.append(float(np.median(lat)) if lat.size else None)
    pooled = np.concatenate(all_steps) if all_steps else np.zeros(0)
    return {
        "median": float(np.median(pooled)) if pooled.size else None,
        "per_trial": per_trial,
        "steps": int(pooled.size),
    }


#: the paired comparisons of the summary: (condition, baseline)
PAIRINGS = (
    ("adaptive", "raw"),
    ("prior_only", "raw"),
    ("adaptive_literal", "raw"),
    ("adaptive", "prior_only"),
    ("adaptive", "adaptive_literal"),
)


def _paired(conditions: dict[str, Any]) -> dict[str, Any]:
    """Per pairing present: wins and the bootstrap ratio of JSE and of path RMS."""
    out = {}
    for name, base in PAIRINGS:
        if name in conditions and base in conditions:
            out[f"{name}_vs_{base}"] = {
                key: paired_comparison(conditions[name][key], conditions[base][key])
                for key in ("jse_cmd", "path_rms_m")
            }
    return out


def _targets(summary: dict[str, Any], name: str = "adaptive") -> dict[str, Any] | None:
    conds = summary["conditions"]
    if name not in conds or "raw" not in conds:
        return None
    a, r = conds[name], conds["raw"]
    wins = sum(1 for x, y in zip(a["jse_cmd"], r["jse_cmd"], strict=True) if x < y)
    rms_ratio = float(np.mean(a["path_rms_m"]) / max(np.mean(r["path_rms_m"]), 1e-12))
    lat = summary["intent_change_latency_ticks"]
    la, lr = lat[name]["median"], lat["raw"]["median"]
    latency_delta = None if la is None or lr is None else la - lr
    return {
        "condition": name,
        "jse_cmd_wins_vs_raw": wins,
        "trials": len(a["jse_cmd"]),
        "path_rms_ratio_vs_raw": rms_ratio,
        "latency_delta_ticks": latency_delta,
        "met": bool(
            wins >= math.ceil(0.9 * len(a["jse_cmd"]))
            and rms_ratio <= 1.05
            and latency_delta is not None
            and latency_delta <= 2
        ),
    }


@dataclass(frozen=True)
class Plan:
    """What one experiment flies: its setup, its conditions (``raw`` always among them) and
    the sweeps' filter settings, in the order their trials are flown and reported."""

    setup: TrialSetup
    conditions: tuple[Condition, ...]
    sweep_sets: Mapping[str, tuple[Condition, ...]]

    @property
    def flown(self) -> list[Condition]:
        """Every condition flown: the named ones, then each sweep family's settings."""
        return [*self.conditions, *(c for conds in self.sweep_sets.values() for c in conds)]

    def tasks(self, cfg: ExperimentConfig, setup_index: int = 0, label: str = "") -> list[Task]:
        """The trials as tasks: one per trial, or one session per condition (``carry_state``);
        the trials' results come back in the same order either way (condition, then trial)."""
        if cfg.carry_state:
            return [
                Task(setup_index, c, cfg.seed, f"{label}{c.name} session", cfg.trials)
                for c in self.flown
            ]
        return [
            Task(setup_index, c, cfg.seed + i, f"{label}{c.name} trial {i + 1}/{cfg.trials}")
            for c in self.flown
            for i in range(cfg.trials)
        ]


def plan_experiment(cfg: ExperimentConfig, sweep: bool = False) -> Plan:
    """The experiment's plan (the setup built and checked, ``raw`` added when not named)."""
    conditions = list(cfg.conditions)
    if not any(c.name == "raw" for c in conditions):
        conditions.insert(0, resolve_conditions(["raw"])[0])  # the JSE baseline is always flown
    sweep_sets = cfg.sweep_conditions() if sweep else {}
    return Plan(cfg.trial_setup(), tuple(conditions), {f: tuple(c) for f, c in sweep_sets.items()})


def run_experiment(
    cfg: ExperimentConfig,
    *,
    sweep: bool = False,
    diagnose: bool = False,
    progress: ProgressFn | None = None,
    jobs: int = 1,
) -> Experiment:
    """Fly every condition (and the sweeps), score them with one shared alpha, and summarise.

    ``jobs`` processes fly the trials (``sim.parallel``); the summary is the same for any
    ``jobs``, because every trial's seed is its own (``seed + i``), not its worker's.

    With ``diagnose`` the summary's ``diagnostic`` holds, for ``raw`` and every engine
    condition, the prediction errors of ``sim.diagnose`` (next tick and 150 ms ahead).
    """
    plan = plan_experiment(cfg, sweep)
    tasks = plan.tasks(cfg)
    flat = fly_tasks([plan.setup], tasks, jobs, progress)
    if progress is not None:
        progress(len(tasks), len(tasks), "done")
    return summarise_experiment(cfg, plan, flat, diagnose=diagnose)


def summarise_experiment(
    cfg: ExperimentConfig, plan: Plan, flat: list[TrialResult], *, diagnose: bool = False
) -> Experiment:
    """The summary of a plan's flown trials (``flat``: condition by condition, trial by trial)."""
    setup = plan.setup
    conditions = list(plan.conditions)
    sweep = bool(plan.sweep_sets)
    flown_trials = iter(flat[k * cfg.trials : (k + 1) * cfg.trials] for k in range(len(plan.flown)))
    results = {c.name: next(flown_trials) for c in conditions}
    sweep_results = {
        fam: [(c, next(flown_trials)) for c in conds] for fam, conds in plan.sweep_sets.items()
    }

    dt_s = setup.dt_s
    alpha_cmd = jse_alpha([r.cmd_yaw_rate_rad_s for r in results["raw"]], dt_s)
    alpha_stick = jse_alpha([r.stick[:, YAW] for r in results["raw"]], dt_s)
    alpha_axes = axis_alphas(results["raw"], dt_s)
    summary: dict[str, Any] = {"conditions": {}, "intent_change_latency_ticks": {}}
    summary["intent_change_latency_axes"] = {}
    sessions = cfg.laps > 1 or cfg.carry_state

    def metrics(rs: list[TrialResult]) -> list[dict[str, Any]]:
        rows = [_trial_metrics(r, alpha_cmd, alpha_stick, alpha_axes) for r in rs]
        if sessions:
            for i, (row, r) in enumerate(zip(rows, rs, strict=True)):
                row.update(
                    lap_split_metrics(r, alpha_cmd, first_of_session=i == 0 or not cfg.carry_state)
                )
        return rows

    for name, rs in results.items():
        rows = metrics(rs)
        summary["conditions"][name] = {k: [row[k] for row in rows] for k in rows[0]}
        summary["conditions"][name]["completed"] = sum(r.completed for r in rs)
        summary["intent_change_latency_ticks"][name] = _latency(rs, cfg.latency_min_step)
        summary["intent_change_latency_axes"][name] = axis_latency(rs, cfg.latency_min_step)
    if sweep:
        summary["sweeps"] = {}
        for fam, pairs in sweep_results.items():
            rows = []
            for cond, rs in pairs:
                rows.append(
                    _sweep_row(cond.params, metrics(rs), _latency(rs, cfg.latency_min_step))
                )
            summary["sweeps"][fam] = rows
        summary["pareto"] = judge_against_sweeps(summary["conditions"], summary["sweeps"])
        summary["pareto_3d"] = judge_3d(summary["conditions"], summary["sweeps"])
    if diagnose:
        ahead = horizon_ticks(cfg.engine.rate_hz)
        summary["diagnostic"] = {
            c.name: prediction_errors(results[c.name], ahead)
            for c in conditions
            if c.kind in ("raw", "engine")
        }
    if sessions:
        summary["sessions"] = session_split(summary["conditions"])
    summary["paired"] = _paired(summary["conditions"])
    summary["targets"] = _targets(summary)
    summary["targets_3d"] = targets_3d(summary)
    summary["adapt_all_vs_yaw"] = adapt_all_vs_yaw(summary["conditions"])
    summary["alpha"] = {"cmd": alpha_cmd, "stick": alpha_stick, "axes": alpha_axes}
    summary["setup"] = _setup_summary(cfg, setup, conditions)
    return Experiment(cfg, results, sweep_results, summary)


def _sweep_row(params: Any, ms: list[dict[str, Any]], lat: dict[str, Any]) -> dict[str, Any]:
    """One sweep setting's row: its trials' means (and medians) of the figures."""
    laps = [m["lap_s"] for m in ms if m["lap_s"] is not None]
    return {
        "params": dict(params),
        "jse_cmd": float(np.mean([m["jse_cmd"] for m in ms])),
        "jse_stick": float(np.mean([m["jse_stick"] for m in ms])),
        "path_rms_m": float(np.mean([m["path_rms_m"] for m in ms])),
        "jse_cmd_median": float(np.median([m["jse_cmd"] for m in ms])),
        "path_rms_m_median": float(np.median([m["path_rms_m"] for m in ms])),
        "lap_s": float(np.mean(laps)) if laps else None,
        "latency_ticks": lat["median"],
        **{key: float(np.mean([m[key] for m in ms])) for key in _AXIS_SWEEP_KEYS},
        **_lap_split_row(ms),
    }


def _setup_summary(cfg: ExperimentConfig, setup: Any, conditions: list[Any]) -> dict[str, Any]:
    """What the experiment flew: the course, the pilot, the trials and the engine's axes."""
    return {
        "path": cfg.path,
        "path_length_m": setup.path.length_m,
        "pilot": cfg.pilot_name,
        "pilot_speed_m_s": cfg.pilot.speed_m_s,
        "trials": cfg.trials,
        "seed": cfg.seed,
        "rate_hz": cfg.engine.rate_hz,
        "yaw_rate_max_rad_s": cfg.engine.yaw_rate_max_rad_s,
        "adapt": cfg.engine.adapt,
        "laps": cfg.laps,
        "carry_state": cfg.carry_state,
        "pilot_axes": pilot_axes(cfg.pilot, setup.path),
        "conditions": {c.name: c.describe() for c in conditions},
    }


def _split_cell(row: Mapping[str, float | None]) -> str:
    """One part of a session: mean and median JSE / path RMS with their ratios to raw."""

    def one(stat: str) -> str:
        jse, rms = row[f"jse_cmd_{stat}"], row[f"path_rms_m_{stat}"]
        if jse is None or rms is None:
            return "-"
        rj, rr = row[f"jse_cmd_{stat}_ratio_to_raw"], row[f"path_rms_m_{stat}_ratio_to_raw"]
        ratio = "" if rj is None or rr is None else f" (x{rj:.2f} / x{rr:.2f})"
        return f"{jse:.3f} / {rms:.3f}{ratio}"

    return f"{one('mean')} | {one('median')}"


def format_table(summary: dict[str, Any]) -> str:
    """A readable mean ± std table of the conditions (and the sweep front), for stderr."""
    lines = [
        f"{'condition':<20} {'JSE cmd':>14} {'JSE stick':>14} {'path RMS m':>15} "
        f"{'lap s':>7} {'latency':>8}"
    ]
    for name, c in summary["conditions"].items():
        laps = [x for x in c["lap_s"] if x is not None]
        lat = summary["intent_change_latency_ticks"][name]["median"]
        lines.append(
            f"{name:<20} {np.mean(c['jse_cmd']):6.3f} ± {np.std(c['jse_cmd']):5.3f} "
            f"{np.mean(c['jse_stick']):6.3f} ± {np.std(c['jse_stick']):5.3f} "
            f"{np.mean(c['path_rms_m']):6.3f} ± {np.std(c['path_rms_m']):6.3f} "
            f"{(np.mean(laps) if laps else float('nan')):7.2f} "
            f"{(lat if lat is not None else float('nan')):8.1f}"
        )
    for fam, rows in (summary.get("sweeps") or {}).items():
        points = [(r["path_rms_m"], r["jse_cmd"]) for r in rows]
        lines.append(f"-- {fam} sweep: Pareto front (path RMS m, JSE cmd) --")
        for i in pareto_front(points):
            params = ", ".join(f"{k}={v:g}" for k, v in rows[i]["params"].items())
            lines.append(f"   {params:<34} {rows[i]['path_rms_m']:.3f} m  {rows[i]['jse_cmd']:.3f}")
    sweeps = summary.get("sweeps") or {}
    if sweeps:
        union = [(fam, r) for fam, rows in sweeps.items() for r in rows]
        points = [(r["path_rms_m"], r["jse_cmd"]) for _, r in union]
        lines.append("-- union front of every sweep (path RMS m, JSE cmd) --")
        for i in pareto_front(points):
            fam, r = union[i]
            params = ", ".join(f"{k}={v:g}" for k, v in r["params"].items())
            lines.append(f"   {fam:<10} {params:<24} {r['path_rms_m']:.3f} m  {r['jse_cmd']:.3f}")
    if summary["setup"].get("laps", 1) > 1 or summary["setup"].get("carry_state"):
        lines.append(
            "-- sessions: the first lap (trial 1) apart from the later laps (JSE cmd, path RMS "
            "m; mean (x raw) | median (x raw)) --"
        )
        for name, parts in (summary.get("sessions") or {}).items():
            cells = [f"{part.replace('_', ' ')} {_split_cell(row)}" for part, row in parts.items()]
            lines.append(f"   {name:<20} " + "; ".join(cells))
    for pair, by_key in (summary.get("paired") or {}).items():
        cells = []
        for key, p in by_key.items():
            ci = p["ci95"]
            ratio = "-" if p["ratio"] is None else f"x{p['ratio']:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"
            cells.append(f"{key} lower {p['wins']}/{p['pairs']}, {ratio}")
        lines.append(f"{pair}: " + "; ".join(cells))
    if summary.get("diagnostic"):
        lines.append(format_diagnostic(summary["diagnostic"], 1.0 / summary["setup"]["rate_hz"]))
    t = summary.get("targets")
    if t:
        lines.append(
            f"target ({t['condition']} vs raw): JSE lower in "
            f"{t['jse_cmd_wins_vs_raw']}/{t['trials']}, "
            f"path RMS x{t['path_rms_ratio_vs_raw']:.3f}, latency "
            f"{t['latency_delta_ticks']:+} ticks -> {'MET' if t['met'] else 'NOT met'}"
        )
    for name, p in (summary.get("pareto") or {}).items():
        if name in ("adaptive", "adaptive_literal", "prior_only"):
            below = p["below_front_by"]
            lines.append(
                f"{name}: dominated by {len(p['dominated_by'])} filter settings; front JSE at its "
                f"path error {p['front_jse_at_path_rms']}, "
                f"{'below' if below is not None and below > 0 else 'not below'} the front"
                + (f" ({below:+.1%})" if below is not None else "")
            )
    if any("jse_sum" in c for c in summary["conditions"].values()):
        lines.append(format_axes_table(summary))
    return "\n".join(lines)
