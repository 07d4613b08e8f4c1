"""``teleopd experiment [PATH]``: the paper's closed-loop experiment, its figures and JSON summary.

    teleopd experiment lemniscate --trials 10 --json [--plot DIR] [--config FILE]
                       [--sweep] [--diagnose] [--profile expert|novice|fatigued] [--path NAME]
                       [--conditions raw,adaptive,...] [--seed N] [--adapt yaw|all]
                       [--jobs N] [--laps N] [--carry-state]
    teleopd experiment --population configs/population.yaml [--jobs N] [--json]

``--jobs N`` flies the trials on N processes (default: the cores this process may use;
``sim.parallel``); every trial keeps its own seed, so the output is the same for any N.
``--laps N`` flies N laps of a closed path per trial and ``--carry-state`` carries each
condition's state from trial to trial (a session, as the paper's operator flew); with
either, the table and JSON give the session's first lap apart from its later laps.
``--population FILE`` flies a population of sets (courses x pilots x seed streams, each
with the filters' sweeps, ``sim.population``) and reports per set the union front, the
settings that dominate each engine condition and its JSE excess over the front, and over
the population the geometric means as ratios to raw, medians beside means.

``--adapt all`` sets ``engine.adapt: all`` (speed, yaw rate and climb each adapted; the
filters then act on all three too); on a 3-D course (``climbing_lemniscate``,
``gate_slalom``) the pilot flies all three axes with intent, and ``--plot`` adds
``fig2_axes.png``, the Fig. 2 analogue with one panel per axis, and ``pareto_3d.png``, the
sweeps in (3-D path RMS, JSE summed over the axes).

The summary JSON (see ``sim.experiment``) goes to stdout with ``--json``; a
table, the filters' Pareto front and the target verdict go to stderr, with a
progress bar. Exit 2 on a bad config (including a path the stick range cannot
fly), 1 on a runtime failure.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path as FsPath
from typing import TYPE_CHECKING, Any

from daemon.cli import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from lab.commands import write_json

if TYPE_CHECKING:
    from sim.experiment import ExperimentConfig
    from sim.population import PopulationConfig

#: `teleopd experiment` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "closed-loop experiments reproducing the paper's figures"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the experiment's arguments."""
    from sim.paths import PATH_NAMES

    parser.add_argument(
        "path_name",
        nargs="?",
        default=None,
        metavar="PATH",
        help="reference path, one of sim/paths.py's courses: "
        + ", ".join(PATH_NAMES)
        + " (default lemniscate)",
    )
    parser.add_argument("--path", dest="path_flag", default=None, help="same as PATH")
    parser.add_argument(
        "--trials", type=int, default=None, help="trials per condition (default 10)"
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of trial 1 (trial i: seed+i-1)"
    )
    parser.add_argument(
        "--profile",
        default=None,
        help="pilot profile: expert, novice, fatigued, shaky, hurried, cautious, lapsing",
    )
    parser.add_argument(
        "--conditions", default=None, help="comma-separated condition names (default: all built-in)"
    )
    parser.add_argument("--config", type=FsPath, default=None, help="experiment YAML file")
    parser.add_argument(
        "--sweep", action="store_true", help="also sweep the LPF, 1€ and alpha-beta filters"
    )
    parser.add_argument(
        "--diagnose",
        action="store_true",
        help="also measure how well selection, stick, alpha-beta and belief predict the intention",
    )
    parser.add_argument(
        "--adapt",
        choices=("yaw", "all"),
        default=None,
        help="engine.adapt: the adapted dimensions (yaw rate only, or speed, yaw and climb)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="processes flying trials in parallel (default: the cores this process may use); "
        "the output is the same for every N",
    )
    parser.add_argument(
        "--laps", type=int, default=None, help="laps of a closed path per trial (default 1)"
    )
    parser.add_argument(
        "--carry-state",
        action="store_true",
        default=None,
        help="a session: each condition's state (the engine's models) carried trial to trial",
    )
    parser.add_argument(
        "--population",
        type=FsPath,
        default=None,
        metavar="FILE",
        help="fly a population file's courses x pilots x seed streams, each with the sweeps, "
        "and judge the engine conditions against the filters' fronts (configs/population.yaml)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary JSON on stdout")
    parser.add_argument(
        "--plot", type=FsPath, default=None, metavar="DIR", help="write PNG figures"
    )


class _Progress:
    """A one-line progress bar on stderr (a line per update when stderr is not a terminal)."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.start = time.monotonic()
        self.last = ""

    def __call__(self, done: int, total: int, what: str) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "-" * (width - filled)
        line = f"[{bar}] {done}/{total} {time.monotonic() - self.start:6.1f}s {what}"
        if self.tty:
            sys.stderr.write("\r" + line.ljust(90))
            if what == "done":
                sys.stderr.write("\n")
        else:
            key = what.split(" trial")[0]
            if key != self.last or what == "done":
                sys.stderr.write(line + "\n")
            self.last = key
        sys.stderr.flush()


def _load(args: argparse.Namespace):
    import yaml

    from sim.experiment import ExperimentConfig

    data = {}
    if args.config is not None:
        with open(args.config, encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
        if not isinstance(data, dict):
            raise ValueError(f"{args.config}: expected a mapping at the top level")
        data = dict(data.get("experiment", data))
    name = args.path_flag or args.path_name
    if name is not None:
        section = dict(data.get("path") or {})
        if section.get("name", name) != name:
            section = {}  # a different path than the file's: its parameters do not apply
        section["name"] = name
        data["path"] = section
    if args.profile is not None:
        data["pilot"] = {**(data.get("pilot") or {}), "profile": args.profile}
    if args.trials is not None:
        data["trials"] = args.trials
    if args.seed is not None:
        data["seed"] = args.seed
    if args.adapt is not None:
        data["engine"] = {**(data.get("engine") or {}), "adapt": args.adapt}
    if args.laps is not None:
        data["laps"] = args.laps
    if args.carry_state:
        data["carry_state"] = True
    if args.conditions:
        data["conditions"] = [c.strip() for c in args.conditions.split(",") if c.strip()]
    return ExperimentConfig.from_mapping(data)


#: the arguments that shape one experiment, which a population file replaces
_SET_ARGS = (
    "path_name",
    "path_flag",
    "trials",
    "seed",
    "profile",
    "conditions",
    "config",
    "adapt",
    "laps",
    "carry_state",
    "sweep",
    "diagnose",
    "plot",
)


def _run_population(args: argparse.Namespace, jobs: int) -> int:
    """``--population FILE``: every set flown on ``jobs`` processes; JSON and table."""
    import yaml

    from sim.population import PopulationConfig

    given = [
        {"path_name": "PATH", "path_flag": "--path"}.get(a, "--" + a.replace("_", "-"))
        for a in _SET_ARGS
        if getattr(args, a) not in (None, False)
    ]
    if given:
        print(
            f"teleopd experiment: --population takes its sets from the file; {given[0]} is not "
            "allowed with it (allowed: --jobs, --json)",
            file=sys.stderr,
        )
        return EXIT_USAGE
    try:
        with open(args.population, encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
        if not isinstance(data, dict):
            raise ValueError(f"{args.population}: expected a mapping at the top level")
        cfg = PopulationConfig.from_mapping(dict(data.get("population", data)))
    except (ValueError, OSError, yaml.YAMLError) as exc:
        print(f"teleopd experiment: {exc}", file=sys.stderr)
        return EXIT_USAGE
    return _report(lambda: _fly_population(cfg, jobs), args.json)


def _fly_population(cfg: PopulationConfig, jobs: int) -> dict[str, Any]:
    """Fly every set of the population on ``jobs`` processes; its table on stderr, its summary."""
    from sim.population import format_population_table, run_population

    started = time.monotonic()
    population = run_population(cfg, jobs=jobs, progress=_Progress())
    elapsed = time.monotonic() - started
    summary = population.summary
    summary["setup"]["wall_s"] = elapsed
    print(format_population_table(summary), file=sys.stderr)
    print(f"wall time {elapsed:.1f} s ({len(cfg.sets)} sets, --jobs {jobs})", file=sys.stderr)
    return summary


def _report(fly: Callable[[], dict[str, Any]], want_json: bool) -> int:
    """Run ``fly`` (it flies, prints its table and returns the summary) and write the summary
    JSON with ``--json``; the exit code: interrupted 130, a runtime failure (said) 1, else 0."""
    try:
        summary = fly()
        if want_json:
            write_json(summary)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except (RuntimeError, ValueError) as exc:
        print(f"teleopd experiment: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def run(args: argparse.Namespace) -> int:
    """Run the experiment; JSON on stdout, human text on stderr."""
    from sim.parallel import check_jobs, default_jobs

    if args.population is not None:
        try:
            jobs = check_jobs(default_jobs() if args.jobs is None else args.jobs)
        except ValueError as exc:
            print(f"teleopd experiment: {exc}", file=sys.stderr)
            return EXIT_USAGE
        return _run_population(args, jobs)

    try:
        cfg = _load(args)
        cfg.trial_setup()  # feasibility: a clear message before any trial
        jobs = check_jobs(default_jobs() if args.jobs is None else args.jobs)
    except (ValueError, OSError) as exc:
        print(f"teleopd experiment: {exc}", file=sys.stderr)
        return EXIT_USAGE
    return _report(lambda: _fly_experiment(cfg, args, jobs), args.json)


def _fly_experiment(cfg: ExperimentConfig, args: argparse.Namespace, jobs: int) -> dict[str, Any]:
    """Fly the experiment on ``jobs`` processes; its table on stderr, the figures with
    ``--plot``, its summary."""
    from sim.experiment import format_table, run_experiment

    started = time.monotonic()
    experiment = run_experiment(
        cfg, sweep=args.sweep, diagnose=args.diagnose, progress=_Progress(), jobs=jobs
    )
    elapsed = time.monotonic() - started
    summary = experiment.summary
    summary["setup"]["wall_s"] = elapsed
    print(format_table(summary), file=sys.stderr)
    print(f"wall time {elapsed:.1f} s", file=sys.stderr)
    if args.plot is not None:
        from sim import plots

        args.plot.mkdir(parents=True, exist_ok=True)
        written = [
            plots.plot_jse_per_trial(summary, args.plot),
            plots.plot_time_series(experiment, args.plot),
            plots.plot_pareto(summary, args.plot),
            plots.plot_time_series_axes(experiment, args.plot),
            plots.plot_pareto_3d(summary, args.plot),
        ]
        print("figures: " + ", ".join(str(p) for p in written), file=sys.stderr)
    return summary
