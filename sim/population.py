"""Populations, not sets: courses x pilots x seed streams, each set with the filters' sweeps.

A population file (``configs/population.yaml``) names courses (path sections, as an
experiment's ``path:``), pilots (built-in profile names, or name -> pilot section) and seed
streams (the first seed of each set's trials). Every (course, pilot, stream) is a **set**:
the experiment of ``sim.experiment`` with ``--sweep``, flown with the population's
``trials``, conditions, engine and sweep grid. All sets' trials go to one pool
(``sim.parallel``), so ``jobs`` processes stay busy to the last trial, and the summary is
the same for every ``jobs``.

Sessions: ``laps`` (closed courses only; an open course flies one lap) and ``carry_state``
(each condition's state carried from trial to trial of a set) are passed to every set; with
either, every figure is also given for the session's first lap and for its later laps.

What is reported (``run_population(...).summary``), for every engine condition:

- per set and per view (``all``, and with sessions ``first_lap``, ``later_laps``): the
  union front of the sweeps (path RMS, JSE; ``sim.fronts.pareto_front``), the settings
  that dominate the condition (both a lower JSE and a lower path RMS), and its **JSE
  excess over the front**: ``(jse - front) / front`` where ``front`` is the lowest JSE of a
  setting with no more path RMS (positive: above the front; None where the condition's path
  RMS is below every setting's). Each on the trials' means, and beside it on their medians
  (closed-loop path RMS has heavy tails);
- over the population: per condition and per filter setting, the geometric mean over the
  sets of its JSE and path RMS as ratios to the set's ``raw`` (on the means, and on the
  medians), with the median over the sets of the same ratios beside it;
- the verdict: sets dominated, the median (and mean) JSE excess, the filter settings better
  than the condition in both population geometric means, and per family the best setting
  at the condition's path RMS (the lowest JSE geometric mean whose path-RMS geometric mean
  is no higher).

Pure computation (no I/O); the CLI is ``teleopd experiment --population FILE``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from intent.params import Spec, validate
from sim.experiment import (
    Experiment,
    ExperimentConfig,
    Plan,
    ProgressFn,
    plan_experiment,
    summarise_experiment,
)
from sim.fronts import pareto_front
from sim.parallel import fly_tasks
from sim.paths import make_path
from sim.pilot import PROFILES

_TOP_KEYS: dict[str, Spec] = {
    "trials": Spec(int, 1, 1000, doc="trials per set"),
    "laps": Spec(int, 1, 100, doc="laps per trial on a closed course"),
    "carry_state": Spec(bool, doc="each condition's state carried from trial to trial"),
    "altitude_m": Spec(float, 0.5, 100.0),
    "timeout_factor": Spec(float, 1.1, 20.0),
}
_LISTS = ("courses", "pilots", "seed_streams")
#: sections passed to every set's experiment unchanged
_PASSED = ("engine", "setpoints", "dynamics", "conditions", "condition_defs", "sweep")
#: the two statistics over a set's trials, and the summary keys of each view
STATS = ("mean", "median")
#: how far under the union front a set's JSE must be to count in ``sets_under_front``
UNDER_FRONT_SHARE = 0.10
VIEWS = {
    "all": ("jse_cmd", "path_rms_m"),
    "first_lap": ("jse_cmd_first_lap", "path_rms_m_first_lap"),
    "later_laps": ("jse_cmd_later_laps", "path_rms_m_later_laps"),
}


@dataclass(frozen=True)
class PopulationSet:
    """One set of the population: its names and the experiment it flies."""

    course: str
    pilot: str
    stream: int
    config: ExperimentConfig

    @property
    def name(self) -> str:
        """``course/pilot/seed`` for tables and progress."""
        return f"{self.course}/{self.pilot}/s{self.stream}"


@dataclass(frozen=True)
class PopulationConfig:
    """The sets of a population file (see the module docstring); build with ``from_mapping``."""

    sets: tuple[PopulationSet, ...]
    settings: Mapping[str, Any]

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> PopulationConfig:
        """Validate a population mapping; ValueError names the key and the allowed values."""
        d = dict(d or {})
        allowed = sorted([*_TOP_KEYS, *_LISTS, *_PASSED])
        unknown = sorted(set(d) - set(allowed))
        if unknown:
            raise ValueError(
                f"unknown key population.{unknown[0]}: allowed are {', '.join(allowed)}"
            )
        top = validate(_TOP_KEYS, {k: d[k] for k in _TOP_KEYS if k in d}, "population.")
        courses = _courses(d.get("courses"))
        pilots = _pilots(d.get("pilots"))
        streams = _streams(d.get("seed_streams"))
        passed = {k: d[k] for k in _PASSED if k in d}
        sets = []
        for course, path_section in courses.items():
            closed = make_path(**path_section).closed
            for pilot, pilot_section in pilots.items():
                for stream in streams:
                    section = {**passed, **{k: v for k, v in top.items() if k != "laps"}}
                    section.update(path=dict(path_section), pilot=dict(pilot_section), seed=stream)
                    section["laps"] = top.get("laps", 1) if closed else 1
                    where = f"population set {course}/{pilot}/s{stream}: "
                    try:
                        cfg = ExperimentConfig.from_mapping(section)
                        cfg.trial_setup()  # feasibility: before any set flies
                    except ValueError as exc:
                        raise ValueError(where + str(exc)) from None
                    sets.append(PopulationSet(course, pilot, stream, cfg))
        return cls(tuple(sets), {**top, "courses": courses, "pilots": list(pilots)})


def _courses(value: Any) -> dict[str, dict[str, Any]]:
    if not isinstance(value, Mapping) or not value:
        raise ValueError(
            "population.courses must be a non-empty mapping of course name -> path section "
            "(for example lemniscate_1_1: {name: lemniscate, a_m: 1.1})"
        )
    out = {}
    for name, section in value.items():
        if not isinstance(section, Mapping) or "name" not in section:
            raise ValueError(f"population.courses.{name} must be a path section with a name")
        out[str(name)] = dict(section)
    return out


def _pilots(value: Any) -> dict[str, dict[str, Any]]:
    if isinstance(value, list | tuple) and value:
        value = {str(n): {"profile": str(n)} for n in value}
    if not isinstance(value, Mapping) or not value:
        raise ValueError(
            "population.pilots must be a non-empty list of profile names "
            f"({', '.join(PROFILES)}) or a mapping of pilot name -> pilot section"
        )
    out = {}
    for name, section in value.items():
        section = dict(section or {})
        section.setdefault("profile", name if name in PROFILES else "novice")
        out[str(name)] = section
    return out


def _streams(value: Any) -> list[int]:
    ok = isinstance(value, list | tuple) and value
    ok = ok and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value)
    if not ok or len(set(value)) != len(value):
        raise ValueError(
            "population.seed_streams must be a non-empty list of distinct whole numbers >= 0 "
            f"(each set's first trial seed), got {value!r}"
        )
    return [int(v) for v in value]


@dataclass
class Population:
    """Every set's experiment and the population summary built from them."""

    config: PopulationConfig
    experiments: list[Experiment]
    summary: dict[str, Any]


def run_population(
    cfg: PopulationConfig, *, jobs: int = 1, progress: ProgressFn | None = None
) -> Population:
    """Fly every set (its conditions and sweeps) on ``jobs`` processes and judge them."""
    plans: list[Plan] = [plan_experiment(s.config, sweep=True) for s in cfg.sets]
    tasks = []
    spans = []
    for index, (pset, plan) in enumerate(zip(cfg.sets, plans, strict=True)):
        set_tasks = plan.tasks(pset.config, index, label=f"{pset.name} ")
        start = sum(t.session_trials for t in tasks)
        tasks.extend(set_tasks)
        spans.append((start, start + sum(t.session_trials for t in set_tasks)))
    flat = fly_tasks([p.setup for p in plans], tasks, jobs, progress)
    if progress is not None:
        progress(len(tasks), len(tasks), "done")
    experiments = [
        summarise_experiment(pset.config, plan, flat[a:b])
        for pset, plan, (a, b) in zip(cfg.sets, plans, spans, strict=True)
    ]
    return Population(cfg, experiments, summarise_population(cfg, experiments))


def _engine_conditions(summary: dict[str, Any]) -> list[str]:
    return [n for n, d in summary["setup"]["conditions"].items() if d.startswith("engine")]


def _stat(values: list[Any], stat: str) -> float | None:
    present = [float(v) for v in values if v is not None]
    if not present:
        return None
    return float(np.mean(present) if stat == "mean" else np.median(present))


def _sweep_stat(row: dict[str, Any], key: str, stat: str) -> float | None:
    return row.get(key) if stat == "mean" else row.get(f"{key}_median")


def _setting_name(family: str, params: Mapping[str, Any]) -> str:
    return f"{family}(" + ", ".join(f"{k}={v:g}" for k, v in params.items()) + ")"


def judge_set(summary: dict[str, Any], view: str, stat: str) -> dict[str, Any] | None:
    """One set, one view and statistic: the union front, and per engine condition the
    settings that dominate it and its JSE excess over the front (None if the view is empty)."""
    jse_key, rms_key = VIEWS[view]
    points = []
    for fam, rows in summary["sweeps"].items():
        for row in rows:
            jse, rms = _sweep_stat(row, jse_key, stat), _sweep_stat(row, rms_key, stat)
            if jse is not None and rms is not None:
                points.append((fam, row["params"], rms, jse))
    if not points:
        return None
    front = [points[i] for i in pareto_front([(p[2], p[3]) for p in points])]
    out: dict[str, Any] = {
        "union_front": [
            {"filter": f, "params": dict(pr), "jse_cmd": j, "path_rms_m": r}
            for f, pr, r, j in front
        ],
        "conditions": {},
    }
    raw = summary["conditions"]["raw"]
    raw_jse, raw_rms = _stat(raw[jse_key], stat), _stat(raw[rms_key], stat)
    for name in ["raw", *_engine_conditions(summary)]:
        c = summary["conditions"][name]
        jse, rms = _stat(c[jse_key], stat), _stat(c[rms_key], stat)
        if jse is None or rms is None:
            continue
        at_or_below = [j for _, _, r, j in points if r <= rms]
        front_jse = min(at_or_below) if at_or_below else None
        excess = None if front_jse is None or front_jse <= 0.0 else (jse - front_jse) / front_jse
        out["conditions"][name] = {
            "jse_cmd": jse,
            "path_rms_m": rms,
            "jse_ratio_to_raw": jse / raw_jse if raw_jse else None,
            "path_rms_ratio_to_raw": rms / raw_rms if raw_rms else None,
            "dominated_by": [_setting_name(f, pr) for f, pr, r, j in points if j < jse and r < rms],
            "front_jse_at_path_rms": front_jse,
            "jse_excess_over_front": excess,
        }
    return out


def _ratios(summary: dict[str, Any], view: str, stat: str) -> dict[str, tuple[float, float]]:
    """Per condition and filter setting: (JSE, path RMS) of the set as ratios to its raw."""
    jse_key, rms_key = VIEWS[view]
    raw = summary["conditions"]["raw"]
    raw_jse, raw_rms = _stat(raw[jse_key], stat), _stat(raw[rms_key], stat)
    if not raw_jse or not raw_rms:
        return {}
    out = {}
    for name in _engine_conditions(summary):
        c = summary["conditions"][name]
        jse, rms = _stat(c[jse_key], stat), _stat(c[rms_key], stat)
        if jse is not None and rms is not None:
            out[name] = (jse / raw_jse, rms / raw_rms)
    for fam, rows in summary["sweeps"].items():
        for row in rows:
            jse, rms = _sweep_stat(row, jse_key, stat), _sweep_stat(row, rms_key, stat)
            if jse is not None and rms is not None:
                out[_setting_name(fam, row["params"])] = (jse / raw_jse, rms / raw_rms)
    return out


def _geomean(values: list[float]) -> float:
    floor = 1e-9  # a JSE of exactly 0 (a filter that never moves) must not sink the mean
    return float(math.exp(np.mean(np.log(np.maximum(values, floor)))))


def population_means(summaries: list[dict[str, Any]], view: str) -> dict[str, Any]:
    """Per condition and setting: the geometric means over the sets of the ratios to raw (of
    the sets' means and of their medians) and the median over the sets of the mean ratios."""
    by_stat = {stat: [_ratios(s, view, stat) for s in summaries] for stat in STATS}
    names = [n for n in by_stat["mean"][0]] if by_stat["mean"] and by_stat["mean"][0] else []
    out = {}
    for name in names:
        means = [r[name] for r in by_stat["mean"] if name in r]
        medians = [r[name] for r in by_stat["median"] if name in r]
        if not means:
            continue
        out[name] = {
            "geomean_jse_cmd": _geomean([m[0] for m in means]),
            "geomean_path_rms_m": _geomean([m[1] for m in means]),
            "geomean_of_medians_jse_cmd": _geomean([m[0] for m in medians]) if medians else None,
            "geomean_of_medians_path_rms_m": _geomean([m[1] for m in medians]) if medians else None,
            "median_over_sets_jse_cmd": float(np.median([m[0] for m in means])),
            "median_over_sets_path_rms_m": float(np.median([m[1] for m in means])),
            "sets": len(means),
        }
    return out


def verdict(
    judged: list[dict[str, Any] | None], means: dict[str, Any], name: str, stat: str = "mean"
) -> dict[str, Any]:
    """One engine condition over the population, on one view and statistic: the per-set
    judgements of ``judged`` counted, and the population geometric means of the ``stat``
    (``mean``: of the sets' means; ``median``: of the sets' medians) compared."""
    jse_key, rms_key = (
        ("geomean_jse_cmd", "geomean_path_rms_m")
        if stat == "mean"
        else ("geomean_of_medians_jse_cmd", "geomean_of_medians_path_rms_m")
    )
    rows = [j["conditions"][name] for j in judged if j and name in j["conditions"]]
    excess = [r["jse_excess_over_front"] for r in rows if r["jse_excess_over_front"] is not None]
    mine = means.get(name)
    out: dict[str, Any] = {
        "sets": len(rows),
        "sets_dominated": sum(1 for r in rows if r["dominated_by"]),
        "sets_below_every_setting_path_rms": sum(
            1 for r in rows if r["front_jse_at_path_rms"] is None
        ),
        # at least UNDER_FRONT_SHARE under the front at its own path RMS, or below every
        # setting's path RMS (no filter flies a path that small)
        "sets_under_front": sum(
            1
            for r in rows
            if r["front_jse_at_path_rms"] is None
            or (
                r["jse_excess_over_front"] is not None
                and r["jse_excess_over_front"] <= -UNDER_FRONT_SHARE
            )
        ),
        "median_jse_excess_over_front": float(np.median(excess)) if excess else None,
        "mean_jse_excess_over_front": float(np.mean(excess)) if excess else None,
        "geomean": None
        if mine is None or mine[jse_key] is None
        else {"jse_cmd": mine[jse_key], "path_rms_m": mine[rms_key]},
        "settings_better_in_both_geomeans": [],
        "best_per_family": {},
    }
    if out["geomean"] is None:
        return out
    jse, rms = out["geomean"]["jse_cmd"], out["geomean"]["path_rms_m"]
    settings = {n: m for n, m in means.items() if "(" in n and m[jse_key] is not None}
    out["settings_better_in_both_geomeans"] = [
        {"setting": n, "jse_cmd": m[jse_key], "path_rms_m": m[rms_key]}
        for n, m in settings.items()
        if m[jse_key] < jse and m[rms_key] < rms
    ]
    for family in ("lpf", "one_euro", "alpha_beta"):
        fits = [
            (m[jse_key], n, m)
            for n, m in settings.items()
            if n.startswith(family + "(") and m[rms_key] <= rms
        ]
        best = min(fits, key=lambda f: f[0]) if fits else None
        out["best_per_family"][family] = (
            None
            if best is None
            else {"setting": best[1], "jse_cmd": best[2][jse_key], "path_rms_m": best[2][rms_key]}
        )
    return out


def summarise_population(cfg: PopulationConfig, experiments: list[Experiment]) -> dict[str, Any]:
    """The population summary (see the module docstring) from every set's experiment."""
    summaries = [e.summary for e in experiments]
    sessions = any(s.config.laps > 1 or s.config.carry_state for s in cfg.sets)
    views = list(VIEWS) if sessions else ["all"]
    engine = _engine_conditions(summaries[0])
    sets_out = []
    judged = {(v, st): [judge_set(s, v, st) for s in summaries] for v in views for st in STATS}
    for i, (pset, s) in enumerate(zip(cfg.sets, summaries, strict=True)):
        entry: dict[str, Any] = {
            "course": pset.course,
            "pilot": pset.pilot,
            "stream": pset.stream,
            "path": s["setup"]["path"],
            "path_length_m": s["setup"]["path_length_m"],
            "laps": pset.config.laps,
            "alpha_cmd": s["alpha"]["cmd"],
            "completed": {n: c["completed"] for n, c in s["conditions"].items()},
        }
        for v in views:
            entry[v] = {st: judged[(v, st)][i] for st in STATS}
        sets_out.append(entry)
    population: dict[str, Any] = {}
    for v in views:
        means = population_means(summaries, v)
        population[v] = {
            "means": means,
            "verdict": {
                name: {st: verdict(judged[(v, st)], means, name, st) for st in STATS}
                for name in engine
            },
        }
    first = cfg.sets[0].config
    return {
        "sets": sets_out,
        "population": population,
        "setup": {
            "sets": len(cfg.sets),
            "courses": list(cfg.settings["courses"]),
            "pilots": cfg.settings["pilots"],
            "seed_streams": sorted({s.stream for s in cfg.sets}),
            "trials": first.trials,
            "laps": cfg.settings.get("laps", 1),
            "carry_state": first.carry_state,
            "engine_conditions": engine,
            "views": views,
        },
    }


def _pct(x: float | None) -> str:
    return "   -  " if x is None else f"{x:+6.1%}"


def format_population_table(summary: dict[str, Any]) -> str:
    """A readable table: per set and engine condition, dominated settings and JSE excess (on
    the means, the medians beside); then the population's geometric means and the verdict."""
    engine = summary["setup"]["engine_conditions"]
    lines = []
    for view in summary["setup"]["views"]:
        lines.append(f"== view: {view} (JSE cmd, path RMS; excess over the union front) ==")
        head = f"{'set':<36}" + "".join(f"{n[:24]:>25}" for n in engine)
        lines.append(head + "   (dominated by n settings, excess on means | on medians)")
        for entry in summary["sets"]:
            cells = []
            for name in engine:
                mean = (entry[view]["mean"] or {}).get("conditions", {}).get(name)
                med = (entry[view]["median"] or {}).get("conditions", {}).get(name)
                if mean is None:
                    cells.append(f"{'-':>25}")
                    continue
                m_ex = mean["jse_excess_over_front"]
                d_ex = None if med is None else med["jse_excess_over_front"]
                cell = f"{len(mean['dominated_by'])} {_pct(m_ex)} | {_pct(d_ex)}"
                cells.append(f"{cell:>25}")
            set_name = f"{entry['course']}/{entry['pilot']}/s{entry['stream']}"
            lines.append(f"{set_name:<36}" + "".join(cells))
        pop = summary["population"][view]
        lines.append(
            "population geometric means, ratios to raw (JSE, path RMS; of the sets' means | "
            "of their medians | median over the sets)"
        )
        for name in engine:
            lines.append(_means_line(name, pop["means"].get(name)))
        for name in engine:
            v = pop["verdict"][name]["mean"]
            med = pop["verdict"][name]["median"]["median_jse_excess_over_front"]
            lines.append(
                f"{name}: dominated on {v['sets_dominated']}/{v['sets']} sets, "
                f"{UNDER_FRONT_SHARE:.0%} under the front on {v['sets_under_front']}; "
                "median JSE excess "
                f"over the front {_pct(v['median_jse_excess_over_front'])} (mean "
                f"{_pct(v['mean_jse_excess_over_front'])}; on medians {_pct(med)}); "
                f"{len(v['settings_better_in_both_geomeans'])} settings better in both geomeans"
            )
            for family, best in v["best_per_family"].items():
                if best is None:
                    lines.append(f"   best {family:<10} none at or under its path RMS")
                else:
                    lines.append(
                        _means_line(
                            f"   best {family}: {best['setting']}", pop["means"][best["setting"]]
                        )
                    )
            for row in v["settings_better_in_both_geomeans"][:8]:
                lines.append(
                    _means_line(f"   better: {row['setting']}", pop["means"][row["setting"]])
                )
    return "\n".join(lines)


def _means_line(label: str, m: dict[str, Any] | None) -> str:
    if m is None:
        return f"{label:<52} -"

    def pair(j: float | None, r: float | None) -> str:
        return "  -  " if j is None else f"{j:.3f} / {r:.3f}"

    return (
        f"{label:<52} {pair(m['geomean_jse_cmd'], m['geomean_path_rms_m'])} | "
        f"{pair(m['geomean_of_medians_jse_cmd'], m['geomean_of_medians_path_rms_m'])} | "
        f"{pair(m['median_over_sets_jse_cmd'], m['median_over_sets_path_rms_m'])}"
    )
