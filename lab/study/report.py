"""The study report: per condition JSE, path RMS, intent-change latency, lap time and ratings,
paired statistics, the paper's Fig. 2 and Fig. 4 from the person's trials, and the person's own
sticks replayed open loop through the filter sweeps (`teleopd study report DIR...`).

``load_trials(dirs)`` reads every complete counted trial of each participant folder: the
daemon's flight log (``daemon.report.load_flight``), the raw stick (sticks.csv) and trial.json.
``summarize(trials)`` gives the figures (pure numpy, what the tests check):

- JSE on the yaw axis (``intent.metrics``), of the command (the selected action, in stick
  units) and of the person's raw stick, on one alpha per participant: the 90th percentile of
  the prediction errors of that person's raw stick, pooled over the baseline condition's
  trials (``raw`` if flown, else every condition's), so the conditions are measured on the
  person's own error scale.
- path RMS: the offboard positions' distance to the course (from the trial's origin).
- intent-change latency (``intent_change_latency_ticks``): the person's intention is not
  observable, so the raw stick stands for it (steps of ``LATENCY_MIN_STEP`` between ticks); a
  keyboard's slewed stick has no such steps and gives none.
- lap time (the first lap, live), laps done, ratings (1-7) per question.
- ``paired``: each condition against the baseline with ``sim.stats.paired_comparison``, pairs
  being (participant, repetition): trial i of every condition shares its seed.
- ``replay``: the raw stick of each of the baseline's trials (``raw``: what the person did
  unassisted; every trial if no raw condition was flown) through the study's conditions and
  the filter sweeps of ``sim.experiment.DEFAULT_SWEEP`` (``sim.replay.replay_log``, one trial
  per process over the cores), averaged per participant (``sim.replay.aggregate``): the
  person's own front in (deviation, JSE).

``render_html`` draws the figures (matplotlib, optional: without it the page has the tables and
says so) and embeds them, so the page fetches nothing and runs no script.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lab.study.folder import COMPLETE, MANIFEST, STICKS_FILE, TRIAL_FILE, read_sticks

LATENCY_MIN_STEP = 0.1
_CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


@dataclass
class TrialData:
    """One complete counted trial, as the report reads it."""

    participant: str
    number: int
    condition: str
    repetition: int
    info: dict[str, Any]
    t_s: np.ndarray
    pos_ne_m: np.ndarray  # (n, 2) relative to the trial's course origin
    raw: np.ndarray  # (n, 3) the person's stick before any filter
    selected: np.ndarray  # (n, 3) the selected action in stick units
    belief: np.ndarray  # (n, 3) lower, upper, mean of the yaw belief (NaN if none)
    sticks_path: Path
    ratings: dict[str, int] = field(default_factory=dict)


def _trial(folder: Path, manifest: dict[str, Any], entry: dict[str, Any]) -> TrialData:
    from daemon.report import load_flight

    trial_dir = folder / entry["dir"]
    info = json.loads((trial_dir / TRIAL_FILE).read_text())
    sticks = read_sticks(trial_dir / STICKS_FILE)
    logs = sorted(trial_dir.glob("flight-*-[0-9][0-9][0-9].csv.gz"))
    if not logs:
        raise ValueError(f"{trial_dir}: no flight log")
    flight = load_flight(logs[0])
    ticks = flight.col("tick")
    index = {int(t): i for i, t in enumerate(ticks) if np.isfinite(t)}
    rows = np.array([index[int(t)] for t in sticks.get("tick", []) if int(t) in index], dtype=int)
    keep = np.array([int(t) in index for t in sticks.get("tick", [])], dtype=bool)
    origin = info.get("course_origin_ne_m") or [0.0, 0.0]
    pos = np.column_stack(
        [flight.col("veh_n_m")[rows] - origin[0], flight.col("veh_e_m")[rows] - origin[1]]
    )
    raw = np.column_stack(
        [np.asarray(sticks[k], dtype=float)[keep] for k in ("raw_speed", "raw_yaw", "raw_climb")]
    ) if rows.size else np.zeros((0, 3))  # fmt: skip
    selected = np.column_stack([flight.col(f"sel_{a}")[rows] for a in ("speed", "yaw", "climb")])
    flown = np.column_stack([flight.col(f"stick_{a}")[rows] for a in ("speed", "yaw", "climb")])
    selected = np.where(np.isfinite(selected), selected, flown)
    belief = np.column_stack(
        [flight.col(f"eng_belief_{b}_yaw")[rows] for b in ("lo", "hi", "mean")]
    )
    return TrialData(
        participant=str(manifest.get("participant", folder.name)),
        number=int(entry["number"]),
        condition=str(entry["condition"]),
        repetition=int(entry["repetition"]),
        info=info,
        t_s=flight.col("t_s")[rows],
        pos_ne_m=pos,
        raw=raw,
        selected=selected,
        belief=belief,
        sticks_path=trial_dir / STICKS_FILE,
        ratings=dict(info.get("ratings") or {}),
    )


def load_trials(folders: list[str | Path]) -> tuple[list[TrialData], list[dict[str, Any]]]:
    """Every complete counted trial of each participant folder, and the folders' manifests."""
    trials: list[TrialData] = []
    manifests = []
    for folder in map(Path, folders):
        try:
            manifest = json.loads((folder / MANIFEST).read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"{folder}: not a study folder ({exc})") from None
        manifests.append(manifest)
        for entry in manifest["trials"]:
            if entry["kind"] == "trial" and entry["status"] == COMPLETE:
                trials.append(_trial(folder, manifest, entry))
    if not trials:
        raise ValueError("no complete counted trial in " + ", ".join(map(str, folders)))
    return trials, manifests


def _median(values: list[float | None]) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.median(v)) if v else None


def _mean(values: list[float | None]) -> float | None:
    v = [x for x in values if x is not None and math.isfinite(x)]
    return float(np.mean(v)) if v else None


def _baseline(conditions: list[str]) -> str:
    return "raw" if "raw" in conditions else conditions[0]


def trial_metrics(trial: TrialData, path: Any, alpha: float, dt_s: float) -> dict[str, Any]:
    """One trial's figures on the participant's alpha."""
    from intent.metrics import (
        entropy_of_errors,
        intent_change_latency_ticks,
        jse_errors,
        path_rms_m,
    )

    enough = trial.raw.shape[0] > 10
    jse_cmd = entropy_of_errors(jse_errors(trial.selected[:, 1], dt_s), alpha) if enough else None
    jse_stick = entropy_of_errors(jse_errors(trial.raw[:, 1], dt_s), alpha) if enough else None
    lat = (
        intent_change_latency_ticks(trial.raw[:, 1], trial.selected[:, 1], LATENCY_MIN_STEP)
        if enough
        else np.zeros(0)
    )
    dist = path.distance_to(trial.pos_ne_m) if trial.pos_ne_m.shape[0] else np.zeros(0)
    return {
        "participant": trial.participant,
        "trial": trial.number,
        "condition": trial.condition,
        "repetition": trial.repetition,
        "jse_cmd": jse_cmd,
        "jse_stick": jse_stick,
        "path_rms_m": path_rms_m(np.atleast_1d(dist)),
        "latency_ticks": float(np.median(lat)) if lat.size else None,
        "latency_steps": int(lat.size),
        "lap_time_s": trial.info.get("lap_time_s"),
        "laps_done": trial.info.get("laps_done"),
        "ratings": trial.ratings,
    }


def _alpha(trials: list[TrialData], dt_s: float) -> float:
    from intent.metrics import JSE_ALPHA_PERCENTILE, jse_errors

    errors = np.concatenate([jse_errors(t.raw[:, 1], dt_s) for t in trials] + [np.zeros(0)])
    return float(np.percentile(np.abs(errors), JSE_ALPHA_PERCENTILE)) if errors.size else 0.0


def summarize(
    trials: list[TrialData], study: Any, dt_s: float, replay: bool = True
) -> dict[str, Any]:
    """Every figure of the report (see the module docstring)."""
    from sim.stats import paired_comparison

    path = study.path()
    conditions = [c for c in study.conditions if any(t.condition == c for t in trials)]
    base = _baseline(conditions)
    per_trial = []
    alphas = {}
    for person in sorted({t.participant for t in trials}):
        own = [t for t in trials if t.participant == person]
        baseline_trials = [t for t in own if t.condition == base] or own
        alphas[person] = _alpha(baseline_trials, dt_s)
        per_trial += [trial_metrics(t, path, alphas[person], dt_s) for t in own]
    keys = ("jse_cmd", "jse_stick", "path_rms_m", "latency_ticks", "lap_time_s")
    summary: dict[str, Any] = {
        "study": study.name,
        "course": {"path": study.course, "params": study.course_params, "laps": study.laps},
        "participants": sorted(alphas),
        "alpha": alphas,
        "baseline": base,
        "conditions": {},
        "paired": {},
        "trials": per_trial,
    }
    questions = sorted({q for t in per_trial for q in t["ratings"]})
    for name in conditions:
        rows = sorted(
            (r for r in per_trial if r["condition"] == name),
            key=lambda r: (r["participant"], r["repetition"]),
        )
        entry: dict[str, Any] = {"trials": len(rows)}
        for key in keys:
            values = [r[key] for r in rows]
            entry[key] = values
            entry[f"mean_{key}"] = _mean(values)
            entry[f"median_{key}"] = _median(values)
        entry["ratings"] = {
            q: {
                "values": [r["ratings"][q] for r in rows if q in r["ratings"]],
                "mean": _mean([r["ratings"].get(q) for r in rows]),
                "median": _median([r["ratings"].get(q) for r in rows]),
            }
            for q in questions
        }
        summary["conditions"][name] = entry
    pair_key = {(r["participant"], r["repetition"], r["condition"]): r for r in per_trial}
    for name in conditions:
        if name == base:
            continue
        pairs = sorted((p, k) for (p, k, c) in pair_key if c == name and (p, k, base) in pair_key)
        if not pairs:
            continue
        out = {}
        for key in ("jse_cmd", "path_rms_m", "lap_time_s"):
            a = [pair_key[p, k, name][key] for p, k in pairs]
            b = [pair_key[p, k, base][key] for p, k in pairs]
            a = [np.nan if v is None else v for v in a]
            b = [np.nan if v is None else v for v in b]
            out[key] = paired_comparison(a, b)
        summary["paired"][f"{name}_vs_{base}"] = out
    if replay:
        summary["replay"] = replay_sticks(trials, study, dt_s)
    return summary


def _replay_one(job: tuple[str, list[Any], float, int]) -> dict[str, Any]:
    """One trial's sticks through the conditions and the sweeps (a process pool's job)."""
    from intent.config import EngineConfig
    from sim.experiment import DEFAULT_SWEEP
    from sim.replay import replay_log

    sticks, conditions, dt_s, seed = job
    engine = EngineConfig(rate_hz=1.0 / dt_s)
    return replay_log(
        sticks, conditions, engine, column="raw_yaw", seed=seed, sweep=DEFAULT_SWEEP
    ).summary


def replay_sticks(trials: list[TrialData], study: Any, dt_s: float) -> dict[str, Any]:
    """Each participant's raw sticks of the baseline's trials (what the person did unassisted;
    every trial if the study has no raw condition), open loop through the conditions and the
    filter sweeps, one trial per job over the machine's cores."""
    import os
    from concurrent.futures import ProcessPoolExecutor

    from sim.replay import aggregate

    conditions = study.resolved_conditions()
    base = _baseline(list(study.conditions))
    jobs: dict[str, list[tuple[str, list[Any], float, int]]] = {}
    for person in sorted({t.participant for t in trials}):
        own = [t for t in trials if t.participant == person and t.raw.shape[0] >= 20]
        chosen = [t for t in own if t.condition == base] if base == "raw" else own
        jobs[person] = [(str(t.sticks_path), conditions, dt_s, t.number) for t in chosen or own]
    flat = [job for person_jobs in jobs.values() for job in person_jobs]
    workers = max(1, min(len(flat), os.cpu_count() or 1))
    if workers > 1:
        import multiprocessing as mp

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            results = list(pool.map(_replay_one, flat))
    else:
        results = [_replay_one(job) for job in flat]
    out = {}
    k = 0
    for person, person_jobs in jobs.items():
        summaries = results[k : k + len(person_jobs)]
        k += len(person_jobs)
        if summaries:
            agg = aggregate(summaries)
            agg["sticks_of"] = base if base == "raw" else "every condition"
            agg["per_trial"] = [
                {k2: s[k2] for k2 in ("log", "alpha", "jse_input")}
                | {"conditions": s["conditions"], "sweeps": s["sweeps"]}
                for s in summaries
            ]
            out[person] = agg
    return out


# ------------------------------------------------------------------ figures
def _figures(trials: list[TrialData], summary: dict[str, Any], study: Any, dt_s: float) -> list:
    """(title, base64 PNG) of Fig. 4, Fig. 2 and each participant's replay front."""
    import tempfile
    from types import SimpleNamespace

    from sim import plots

    figures = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for person in summary["participants"]:
            conds = {}
            for name in summary["conditions"]:
                rows = [
                    r for r in summary["trials"]
                    if r["participant"] == person and r["condition"] == name
                ]  # fmt: skip
                conds[name] = {
                    "jse_cmd": [r["jse_cmd"] for r in rows],
                    "jse_stick": [r["jse_stick"] for r in rows],
                }
            fig4 = {"conditions": conds, "setup": {"path": study.course, "pilot": person}}
            figures.append(
                (f"Fig. 4, {person}: JSE per trial", _b64(plots.plot_jse_per_trial(fig4, out)))
            )
            own = [t for t in trials if t.participant == person]
            results = {}
            for name in summary["conditions"]:
                first = sorted((t for t in own if t.condition == name), key=lambda t: t.repetition)
                if first:
                    results[name] = [_as_trial_result(first[0], dt_s)]
            engine_first = next(
                (n for n in ("adaptive", *results) if n in results and _has_belief(results[n][0])),
                next(iter(results)),
            )
            experiment = SimpleNamespace(
                results=results,
                config=SimpleNamespace(trial_setup=lambda: SimpleNamespace(path=study.path())),
            )
            figures.append(
                (
                    f"Fig. 2, {person}: first trial of each condition, and {engine_first} over "
                    "time (raw input, its LPF 0.9, the belief, the selection)",
                    _b64(plots.plot_time_series(experiment, out, engine_first)),
                )
            )
            replay = summary.get("replay", {}).get(person)
            if replay:
                figures.append((f"{person}: own sticks replayed open loop", _replay_png(replay)))
    return figures


def _has_belief(r: Any) -> bool:
    return bool(np.isfinite(r.belief_mean).any())


def _as_trial_result(t: TrialData, dt_s: float) -> Any:
    """A trial in the shape ``sim.plots.plot_time_series`` reads (``sim.runner.TrialResult``)."""
    from types import SimpleNamespace

    return SimpleNamespace(
        n_ticks=t.raw.shape[0],
        dt_s=dt_s,
        stick=t.raw,
        selected=t.selected,
        pos_ned_m=t.pos_ne_m,
        belief_lower=t.belief[:, 0],
        belief_upper=t.belief[:, 1],
        belief_mean=t.belief[:, 2],
        seed=f"{t.info.get('seed')} (trial {t.number})",
    )


def _b64(png: Path) -> str:
    import base64

    return base64.b64encode(png.read_bytes()).decode()


def _replay_png(replay: dict[str, Any]) -> str:
    import matplotlib.pyplot as plt

    from daemon.report import _png
    from sim.fronts import pareto_front

    fig, ax = plt.subplots(figsize=(7, 4.5))
    points = replay.get("sweeps", [])
    families = sorted({p["filter"] for p in points})
    for i, fam in enumerate(families):
        pts = [(p["mean_rms_deviation"], p["mean_jse"]) for p in points if p["filter"] == fam]
        xs, ys = zip(*pts, strict=True)
        ax.scatter(xs, ys, s=14, alpha=0.5, color=f"C{i + 2}", label=f"{fam} sweep")
        front = pareto_front(pts)
        ax.plot([pts[k][0] for k in front], [pts[k][1] for k in front], color=f"C{i + 2}")
    for i, (name, c) in enumerate(replay["conditions"].items()):
        ax.scatter(c["mean_rms_deviation"], c["mean_jse"], s=60, marker="o", color=f"C{i}",
                   edgecolor="k", label=name, zorder=3)  # fmt: skip
    ax.set_xlabel("RMS deviation from the person's stick (stick units)")
    ax.set_ylabel("JSE of the output (the raw condition's alpha)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _png(fig)


# ------------------------------------------------------------------ the page
def _fmt(value: Any, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def _table(head: tuple[str, ...], rows: list[tuple[Any, ...]]) -> str:
    from daemon.report import _table as table

    return table(head, rows)


def render_html(summary: dict[str, Any], figures: list[tuple[str, str]], note: str = "") -> str:
    """The whole page: tables of the summary and the embedded figures."""
    conds = summary["conditions"]
    rows = []
    for name, c in conds.items():
        rows.append(
            (
                name,
                c["trials"],
                f"{_fmt(c['mean_jse_cmd'])} / {_fmt(c['median_jse_cmd'])}",
                f"{_fmt(c['mean_jse_stick'])} / {_fmt(c['median_jse_stick'])}",
                f"{_fmt(c['mean_path_rms_m'])} / {_fmt(c['median_path_rms_m'])}",
                f"{_fmt(c['mean_latency_ticks'], 1)} / {_fmt(c['median_latency_ticks'], 1)}",
                f"{_fmt(c['mean_lap_time_s'], 1)} / {_fmt(c['median_lap_time_s'], 1)}",
            )
        )
    paired = []
    for pairing, by_key in summary["paired"].items():
        for key, p in by_key.items():
            ci = p.get("ci95")
            paired.append(
                (
                    pairing,
                    key,
                    f"{p['wins']} of {p['pairs']}",
                    _fmt(p.get("ratio")),
                    "n/a" if not ci else f"[{ci[0]:.3f}, {ci[1]:.3f}]",
                )
            )
    ratings = [
        (name, q, _fmt(r["mean"], 2), _fmt(r["median"], 1), len(r["values"]))
        for name, c in conds.items()
        for q, r in c["ratings"].items()
    ]
    replay_rows = []
    for person, rep in summary.get("replay", {}).items():
        for name, c in rep["conditions"].items():
            replay_rows.append(
                (
                    person,
                    name,
                    _fmt(c["mean_jse"]),
                    _fmt(c["mean_rms_deviation"]),
                    f"{c['jse_below_raw']} of {rep['logs']}",
                    len(c.get("dominated_by", [])),
                )
            )
    trials = [
        (
            r["participant"],
            r["trial"],
            r["condition"],
            r["repetition"],
            _fmt(r["jse_cmd"]),
            _fmt(r["jse_stick"]),
            _fmt(r["path_rms_m"]),
            _fmt(r["latency_ticks"], 1),
            _fmt(r["lap_time_s"], 1),
            ", ".join(f"{k} {v}" for k, v in r["ratings"].items()),
        )
        for r in summary["trials"]
    ]
    figs = "".join(
        f'<figure><img alt="{html.escape(title)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(title)}</figcaption></figure>"
        for title, data in figures
    )
    people = ", ".join(summary["participants"])
    course = summary["course"]
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_CSP}">
<title>teleopd study report: {html.escape(summary["study"])}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #212121; max-width: 1200px; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 8px; text-align: left; font-size: 90%; }}
figure {{ margin: 1em 0; }} img {{ max-width: 100%; }}
</style></head><body>
<h1>teleopd study report: {html.escape(summary["study"])}</h1>
<p>Participants: {html.escape(people)}. Course: {html.escape(course["path"])}
{html.escape(json.dumps(course["params"]))}, {course["laps"]} lap(s). Baseline:
{html.escape(summary["baseline"])}.</p>
{f"<p><b>{html.escape(note)}</b></p>" if note else ""}
<h2>Per condition (mean / median)</h2>
<p>JSE on the yaw axis on one alpha per participant (the 90th percentile of the prediction
errors of that person's raw stick in the baseline's trials): of the command (the selected
action) and of the person's stick. Latency: ticks from a step of the person's stick until the
selection covers 90 % of it.</p>
{_table(("condition", "trials", "JSE command", "JSE stick", "path RMS (m)",
         "latency (ticks)", "lap time (s)"), rows)}
<h2>Paired against the baseline</h2>
<p>Pairs: trial i of each condition (same seed) per participant. Wins: pairs where the
condition is lower; ratio of means with its 95 % bootstrap interval.</p>
{_table(("pairing", "figure", "wins", "ratio of means", "95 % CI"), paired)}
<h2>Ratings (1-7)</h2>
{_table(("condition", "question", "mean", "median", "n"), ratings)}
<h2>The person's own sticks, open loop</h2>
<p>Each counted trial's raw stick replayed through the study's conditions and the filter
sweeps (LPF, 1&euro;, alpha-beta): deviation from the stick against JSE; "dominated by" counts
the sweep settings with both a lower mean JSE and a lower mean deviation.</p>
{_table(("participant", "condition", "mean JSE", "mean deviation", "JSE below raw",
         "dominated by"), replay_rows)}
<h2>Figures</h2>
{figs or "<p>No figures (see above).</p>"}
<h2>Every trial</h2>
{_table(("participant", "trial", "condition", "rep", "JSE cmd", "JSE stick", "path RMS",
         "latency", "lap s", "ratings"), trials)}
</body></html>
"""  # fmt: skip


def build_report(
    folders: list[str | Path], output: str | Path, json_output: str | Path | None = None
) -> tuple[dict[str, Any], str]:
    """Read the folders, write the page (and the JSON); returns the summary and a note ("" or
    why the figures are missing)."""
    from lab.study.runner import base_config
    from lab.study.studyfile import read_study_text, study_from_mapping

    trials, _ = load_trials(folders)
    first = Path(folders[0])
    text, data = read_study_text(first / "study.yaml")
    for other in folders[1:]:
        if read_study_text(Path(other) / "study.yaml")[0] != text:
            raise ValueError(f"{other} flew another study file than {first}: report them apart")
    study = study_from_mapping(data, source=str(first / "study.yaml"))
    dt_s = base_config(study).control.period_s
    summary = summarize(trials, study, dt_s)
    note = ""
    try:
        import matplotlib  # noqa: F401

        figures = _figures(trials, summary, study, dt_s)
    except ImportError:
        figures = []
        note = "matplotlib is not installed: the page has no figures (pip install matplotlib)"
    Path(output).write_text(render_html(summary, figures, note), encoding="utf-8")
    if json_output is not None:
        Path(json_output).write_text(json.dumps(summary, indent=1, default=_plain) + "\n")
    return summary, note


def _plain(value: Any) -> Any:
    if hasattr(value, "item"):
        return value.item()
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)
