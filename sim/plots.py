"""Figures of the experiment and the replay (matplotlib, Agg backend, PNG files).

- ``fig4_jse_per_trial.png``: the paper's Fig. 4, JSE of the commanded yaw rate
  (and of the raw stick) per trial per condition.
- ``fig2_time_series.png``: the paper's Fig. 2 for one trial of ``adaptive``:
  odometry against the path (raw, LPF, adaptive), and over time the raw input,
  the LPF (0.9) of that same input, the belief's mean with its bounds and the
  selected input.
- ``fig2_axes.png``: the Fig. 2 analogue with one panel per axis (speed, yaw rate, climb)
  for one trial of ``adaptive``: the pilot's held intention, the raw input, the
  LPF (0.9) of it, the belief's mean with its bounds and the selection.
- ``pareto.png``: the filters' sweep in the (path RMS, JSE) plane with their
  Pareto front and every condition's mean.
- ``pareto_3d.png``: the same in (3-D path RMS, JSE summed over the three commanded axes),
  the plane of the three-axis verdict.
- ``replay_<name>.png``: a replayed log's input, LPF, belief and selection,
  and JSE per condition.

Import this module only where figures are wanted (it imports matplotlib).
"""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

from intent.config import YAW  # noqa: E402
from intent.filters import LowPassFilter  # noqa: E402

_COLOURS = {
    "raw": "tab:red",
    "lpf": "tab:green",
    "one_euro": "tab:olive",
    "alpha_beta": "tab:orange",
    "px4_shaping": "tab:brown",
    "adaptive": "tab:blue",
    "adaptive_literal": "tab:purple",
    "prior_only": "tab:cyan",
    "adaptive_yaw": "tab:pink",
}


def _colour(name: str, i: int) -> str:
    return _COLOURS.get(name, f"C{i % 10}")


def _lpf(values: np.ndarray, dt_s: float, weight: float = 0.9) -> np.ndarray:
    f = LowPassFilter(dt_s, weight)
    return np.array([f(np.array([v]))[0] for v in values])


def plot_jse_per_trial(summary: dict[str, Any], out: FsPath) -> FsPath:
    """The paper's Fig. 4: JSE per trial per condition (commanded and stick)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for ax, key, title in (
        (axes[0], "jse_cmd", "JSE of the commanded yaw rate"),
        (axes[1], "jse_stick", "JSE of the raw stick (pilot workload)"),
    ):
        for i, (name, c) in enumerate(summary["conditions"].items()):
            trials = np.arange(1, len(c[key]) + 1)
            ax.plot(trials, c[key], "o-", color=_colour(name, i), label=name, ms=4, lw=1)
        ax.set_xlabel("trial")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("steering entropy (α from raw)")
    axes[1].legend(fontsize=8, loc="best")
    setup = summary.get("setup", {})
    fig.suptitle(f"{setup.get('path', '')}, pilot {setup.get('pilot', '')}: JSE per trial")
    fig.tight_layout()
    path = out / "fig4_jse_per_trial.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_time_series(experiment: Any, out: FsPath, condition: str = "adaptive") -> FsPath:
    """The paper's Fig. 2: odometry and, over time, raw, LPF, belief mean ± bounds, selected."""
    results = experiment.results
    name = condition if condition in results else next(iter(results))
    r = results[name][0]
    path = experiment.config.trial_setup().path
    fig, (ax_xy, ax_t) = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [1, 2]})
    ax_xy.plot(path.points_m[:, 1], path.points_m[:, 0], "k--", lw=1, label="path")
    for i, other in enumerate(("raw", "lpf", name)):
        if other in results:
            p = results[other][0].pos_ned_m
            ax_xy.plot(p[:, 1], p[:, 0], color=_colour(other, i), lw=1, label=other)
    ax_xy.set_aspect("equal")
    ax_xy.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    ax_xy.set_xlabel("east [m]")
    ax_xy.set_ylabel("north [m]")
    ax_xy.legend(fontsize=8)
    t = np.arange(r.n_ticks) * r.dt_s
    raw = r.stick[:, YAW]
    ax_t.fill_between(t, r.belief_lower, r.belief_upper, color="lightblue", label="belief bounds")
    ax_t.plot(t, raw, color="tab:red", lw=0.8, label="raw input")
    ax_t.plot(t, _lpf(raw, r.dt_s), color="tab:green", lw=1, label="LPF 0.9 of raw")
    ax_t.plot(t, r.belief_mean, color="tab:blue", lw=1, label="belief mean")
    ax_t.plot(t, r.selected[:, YAW], color="k", lw=0.6, label=f"selected ({name})")
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel("yaw-rate stick [-1, 1]")
    ax_t.legend(fontsize=8, ncol=3, loc="lower right")
    ax_t.grid(alpha=0.3)
    fig.suptitle(f"trial seed {r.seed}: {name}")
    fig.tight_layout()
    out_path = out / "fig2_time_series.png"
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path


def plot_time_series_axes(experiment: Any, out: FsPath, condition: str = "adaptive") -> FsPath:
    """Fig. 2 with one panel per axis: intention, raw, LPF, belief mean ± bounds, selected."""
    results = experiment.results
    name = condition if condition in results else next(iter(results))
    r = results[name][0]
    t = np.arange(r.n_ticks) * r.dt_s
    fig, axes = plt.subplots(3, 1, figsize=(12, 8), sharex=True)
    for dim, (ax, label) in enumerate(zip(axes, ("speed", "yaw rate", "climb"), strict=True)):
        raw = r.stick[:, dim]
        lower, upper, mean = (r.belief_axes[:, dim, j] for j in (1, 2, 0))
        ax.fill_between(t, lower, upper, color="lightblue", label="belief bounds")
        ax.plot(t, r.intended_stick[:, dim], color="0.5", lw=1.5, label="held intention")
        ax.plot(t, raw, color="tab:red", lw=0.8, label="raw input")
        ax.plot(t, _lpf(raw, r.dt_s), color="tab:green", lw=1, label="LPF 0.9 of raw")
        ax.plot(t, mean, color="tab:blue", lw=1, label="belief mean")
        ax.plot(t, r.selected[:, dim], color="k", lw=0.6, label=f"selected ({name})")
        ax.set_ylabel(f"{label} stick")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    setup = experiment.summary.get("setup", {})
    fig.suptitle(
        f"{setup.get('path', '')}, pilot {setup.get('pilot', '')}, adapt "
        f"{setup.get('adapt', '')}: trial seed {r.seed}, {name}"
    )
    fig.tight_layout()
    out_path = out / "fig2_axes.png"
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path


#: marker and colour of each filter family's sweep points and front
_FAMILY_STYLE = {
    "lpf": ("s", "tab:green"),
    "one_euro": ("^", "tab:olive"),
    "alpha_beta": ("D", "tab:orange"),
}


def _plot_fronts(
    summary: dict[str, Any],
    path: FsPath,
    keys: tuple[str, str],
    labels: tuple[str, str],
    title: str,
) -> FsPath:
    """Sweep points and each family's Pareto front in (``keys[0]``, ``keys[1]``) = (path error,
    JSE), the union front (the one the engine is judged against, dashed), and every
    condition's mean with its spread; saved to ``path``."""
    from sim.fronts import pareto_front

    rms_key, jse_key = keys
    fig, ax = plt.subplots(figsize=(7, 5))
    union: list[tuple[float, float]] = []
    for fam, rows in (summary.get("sweeps") or {}).items():
        if not rows:
            continue
        marker, colour = _FAMILY_STYLE.get(fam, ("o", "tab:gray"))
        pts = [(r[rms_key], r[jse_key]) for r in rows]
        union.extend(pts)
        xs, ys = zip(*pts, strict=True)
        ax.scatter(xs, ys, marker=marker, color=colour, alpha=0.5, label=f"{fam} sweep")
        front = pareto_front(pts)
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], color=colour, lw=1.5)
    if union:
        front = pareto_front(union)
        ax.step(
            [union[i][0] for i in front],
            [union[i][1] for i in front],
            where="post",
            color="k",
            ls="--",
            lw=1,
            label="union front",
        )
    for i, (name, c) in enumerate(summary["conditions"].items()):
        ax.errorbar(
            float(np.mean(c[rms_key])),
            float(np.mean(c[jse_key])),
            xerr=np.std(c[rms_key]),
            yerr=np.std(c[jse_key]),
            fmt="o",
            color=_colour(name, i),
            ms=7,
            capsize=2,
            label=name,
        )
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_pareto(summary: dict[str, Any], out: FsPath) -> FsPath:
    """The yaw verdict's plane: the filters' fronts and the conditions in (path RMS, JSE of
    the commanded yaw rate)."""
    setup = summary.get("setup", {})
    return _plot_fronts(
        summary,
        out / "pareto.png",
        ("path_rms_m", "jse_cmd"),
        ("path RMS error [m]", "JSE of the commanded yaw rate"),
        f"{setup.get('path', '')}, pilot {setup.get('pilot', '')}: filters' fronts",
    )


def plot_pareto_3d(summary: dict[str, Any], out: FsPath) -> FsPath:
    """The three-axis verdict's plane: the filters' fronts and the conditions in (3-D path
    RMS, JSE summed over speed, yaw rate and climb)."""
    setup = summary.get("setup", {})
    return _plot_fronts(
        summary,
        out / "pareto_3d.png",
        ("path_rms_3d_m", "jse_sum"),
        ("3-D path RMS error [m]", "JSE summed over speed, yaw rate and climb"),
        f"{setup.get('path', '')}, pilot {setup.get('pilot', '')}, adapt {setup.get('adapt', '')}",
    )


def plot_replay(replay: Any, out: FsPath, name: str) -> FsPath:
    """A replayed log: input, LPF, belief mean ± bounds, adaptive selection; JSE per condition."""
    fig, (ax_t, ax_j) = plt.subplots(1, 2, figsize=(13, 4), gridspec_kw={"width_ratios": [3, 1]})
    t = replay.t_s - replay.t_s[0]
    outputs = replay.outputs
    if "adaptive" in replay.belief:
        lo, hi, mean = replay.belief["adaptive"]
        ax_t.fill_between(t, lo, hi, color="lightblue", label="belief bounds")
        ax_t.plot(t, mean, color="tab:blue", lw=0.8, label="belief mean")
    ax_t.plot(t, replay.raw, color="tab:red", lw=0.8, label="recorded input")
    for cname in ("lpf", "adaptive"):
        if cname in outputs:
            ax_t.plot(t, outputs[cname], color=_colour(cname, 0), lw=0.8, label=cname)
    ax_t.set_xlabel("t [s]")
    ax_t.set_ylabel(f"{replay.column} [-1, 1]")
    ax_t.legend(fontsize=7, ncol=3)
    ax_t.grid(alpha=0.3)
    names = list(replay.summary["conditions"])
    values = [replay.summary["conditions"][n]["jse"] for n in names]
    ax_j.barh(names, values, color=[_colour(n, i) for i, n in enumerate(names)])
    ax_j.set_xlabel("JSE (α from raw)")
    fig.suptitle(name, fontsize=9)
    fig.tight_layout()
    path = out / f"replay_{name}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
