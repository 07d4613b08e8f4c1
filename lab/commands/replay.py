"""``teleopd replay LOG [LOG ...]``: open-loop replay of recorded stick input, every condition.

    teleopd replay flight.csv.gz --json [--column roll] [--column-for 'GLOB=pitch']
                   [--plot DIR] [--config FILE]
                   [--conditions raw,lpf,adaptive] [--max-seconds S] [--sweep]

``LOG`` is a CSV or gzip CSV with ``t_s`` and stick columns in [-1, 1] (the
daemon's flight log reads unchanged). The chosen column (default ``stick_yaw``,
else ``yaw``) feeds the adapted dimension. With one LOG the JSON on stdout is
``{"conditions": {...}, ...}`` (see ``sim.replay``); with several it is
``{"logs": [...], "aggregate": {...}}`` (means over the logs, ``sim.replay.aggregate``).
``--sweep`` also replays the LPF, 1€ and alpha-beta grids of the experiment and judges
every condition against their union. Exit 2 on a bad file, column or config.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path as FsPath

from daemon.cli import EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE
from lab.commands import write_json

#: `teleopd replay` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "replay recorded stick input through every condition"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the replay's arguments."""
    parser.add_argument("logs", nargs="+", type=FsPath, metavar="LOG", help="CSV or CSV.gz log(s)")
    parser.add_argument(
        "--column",
        default=None,
        help="stick column fed to the adapted dimension (default stick_yaw, else yaw)",
    )
    parser.add_argument(
        "--column-for",
        action="append",
        default=[],
        metavar="GLOB=COLUMN",
        help="a log whose file name matches GLOB replays COLUMN instead (repeatable)",
    )
    parser.add_argument(
        "--conditions", default=None, help="comma-separated condition names (default: all built-in)"
    )
    parser.add_argument(
        "--config",
        type=FsPath,
        default=None,
        help="experiment YAML: its engine section and condition_defs are used",
    )
    parser.add_argument("--max-seconds", type=float, default=None, help="replay only the first S s")
    parser.add_argument("--seed", type=int, default=0, help="engine seed")
    parser.add_argument(
        "--sweep", action="store_true", help="also replay the LPF, 1€ and alpha-beta sweeps"
    )
    parser.add_argument("--json", action="store_true", help="print the JSON summary on stdout")
    parser.add_argument(
        "--plot", type=FsPath, default=None, metavar="DIR", help="write PNG figures"
    )


def _setup(args: argparse.Namespace):
    import yaml

    from intent.config import EngineConfig
    from sim.conditions import DEFAULT_ORDER, resolve_conditions

    data = {}
    if args.config is not None:
        with open(args.config, encoding="utf-8") as fh:
            data = yaml.safe_load(fh) or {}
        data = dict(data.get("experiment", data))
    engine = EngineConfig.from_mapping(data.get("engine") or {})
    defs = data.get("condition_defs") or {}
    if args.conditions:
        names = [c.strip() for c in args.conditions.split(",") if c.strip()]
    else:
        names = list(data.get("conditions") or DEFAULT_ORDER)
    return engine, resolve_conditions(names, defs)


def _column_overrides(specs: list[str]) -> list[tuple[str, str]]:
    """``GLOB=COLUMN`` pairs of ``--column-for``; ValueError naming a malformed one."""
    out = []
    for spec in specs:
        glob, sep, column = spec.partition("=")
        if not sep or not glob or not column:
            raise ValueError(f"--column-for={spec!r} is not allowed: expected GLOB=COLUMN")
        out.append((glob, column))
    return out


def _column(log: FsPath, default: str | None, overrides: list[tuple[str, str]]) -> str | None:
    """The column to replay for ``log``: the first matching override, else ``default``."""
    from fnmatch import fnmatch

    for glob, column in overrides:
        if fnmatch(log.name, glob):
            return column
    return default


def _table(summary: dict) -> str:
    lines = [
        f"{summary['log']}  column {summary['column']}, {summary['duration_s']:.1f} s, "
        f"{summary['ticks']} ticks, JSE of the input {summary['jse_input']:.3f}",
        f"  {'condition':<18} {'JSE':>6} {'RMS dev':>8} {'max dev':>8} {'changed':>8}",
    ]
    for name, c in summary["conditions"].items():
        lines.append(
            f"  {name:<18} {c['jse']:6.3f} {c['rms_deviation']:8.4f} "
            f"{c['max_deviation']:8.4f} {c['changed_fraction']:8.3f}"
        )
    return "\n".join(lines)


def _aggregate_table(agg: dict) -> str:
    lines = [
        f"mean over {agg['logs']} logs",
        f"  {'condition':<18} {'JSE':>6} {'RMS dev':>8} {'< raw':>6} {'dominated by':>13}",
    ]
    for name, c in agg["conditions"].items():
        dom = len(c["dominated_by"]) if "dominated_by" in c else "-"
        lines.append(
            f"  {name:<18} {c['mean_jse']:6.3f} {c['mean_rms_deviation']:8.4f} "
            f"{c['jse_below_raw']:>6} {dom:>13}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Replay each log; JSON on stdout, a table per log on stderr."""
    from sim.experiment import DEFAULT_SWEEP
    from sim.replay import aggregate, replay_log

    try:
        engine, conditions = _setup(args)
        overrides = _column_overrides(args.column_for)
        if args.max_seconds is not None and not args.max_seconds > 0:
            raise ValueError(f"--max-seconds={args.max_seconds!r} must be > 0")
    except (ValueError, OSError) as exc:
        print(f"teleopd replay: {exc}", file=sys.stderr)
        return EXIT_USAGE
    summaries = []
    try:
        for log in args.logs:

            def progress(name: str, log: FsPath = log) -> None:
                print(f"  replaying {log.name}: {name}", file=sys.stderr, flush=True)

            try:
                replay = replay_log(
                    log,
                    conditions,
                    engine,
                    column=_column(log, args.column, overrides),
                    seed=args.seed,
                    max_seconds=args.max_seconds,
                    progress=progress,
                    sweep=DEFAULT_SWEEP if args.sweep else None,
                )
            except (ValueError, OSError) as exc:
                print(f"teleopd replay: {log}: {exc}", file=sys.stderr)
                return EXIT_USAGE
            print(_table(replay.summary), file=sys.stderr)
            if args.plot is not None:
                from sim import plots

                args.plot.mkdir(parents=True, exist_ok=True)
                stem = log.name.split(".")[0]
                print(f"  figure: {plots.plot_replay(replay, args.plot, stem)}", file=sys.stderr)
            summaries.append(replay.summary)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except RuntimeError as exc:
        print(f"teleopd replay: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    if len(summaries) > 1:
        print(_aggregate_table(aggregate(summaries)), file=sys.stderr)
    if args.json:
        out = summaries[0] if len(summaries) == 1 else {"logs": summaries}
        if len(summaries) > 1:
            out["aggregate"] = aggregate(summaries)
        write_json(out)
    return EXIT_OK
