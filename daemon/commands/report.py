"""`teleopd report FLIGHTLOG [-o report.html]`: one self-contained HTML page of a flight.

FLIGHTLOG is any part of a flight (``flight-<stamp>-NNN.csv.gz``); every part of that flight
is read, and a torn last block (a power cut) is skipped. The page embeds its figures and
fetches nothing (``daemon/report.py`` says what it shows). Prints the summary to stderr.

Exit codes: 0 written, 1 the log cannot be read or holds no rows, 2 bad usage.
"""

from __future__ import annotations

import argparse
import sys


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments: the flight log and the output page."""
    parser.add_argument("flightlog", metavar="FLIGHTLOG", help="a flight log part (.csv.gz)")
    parser.add_argument(
        "-o",
        "--output",
        default=None,
        help="the page to write (default: FLIGHTLOG with .html instead of .csv.gz)",
    )
    parser.epilog = "Exit codes: 0 written, 1 unreadable or empty log, 2 bad usage."


def run(args: argparse.Namespace) -> int:
    """Write the report page."""
    import time
    import zlib
    from pathlib import Path

    from daemon.report import write_report

    source = Path(args.flightlog)
    output = (
        Path(args.output)
        if args.output
        else source.with_name(source.name.removesuffix(".gz").removesuffix(".csv") + ".html")
    )
    t0 = time.perf_counter()
    try:
        summary = write_report(source, output)
    except (OSError, ValueError, UnicodeDecodeError, zlib.error) as exc:
        print(f"teleopd report: {exc}", file=sys.stderr)
        return 1
    states = ", ".join(f"{s} {d:.0f} s" for s, d in summary.time_in_state_s.items())
    print(
        f"teleopd report: {output} ({summary.duration_s:.0f} s flight, {summary.parts} part(s), "
        f"{summary.deadline_misses} misses, {summary.worker_restarts} restarts; {states}; "
        f"{time.perf_counter() - t0:.1f} s)",
        file=sys.stderr,
    )
    return 0
