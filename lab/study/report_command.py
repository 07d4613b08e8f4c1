"""`teleopd study report DIR... [-o FILE] [--json FILE]`: the study report of one or many
participant folders (``lab.study.report``)."""

from __future__ import annotations

import sys
import time
import zlib
from pathlib import Path


def run_report(folders: list[str], output: str | None, json_output: str | None) -> int:
    """Write the page (default: study-report.html beside the first folder) and the JSON."""
    from daemon.config import ConfigError
    from lab.study.report import build_report

    if not folders:
        print("teleopd study report: expected one or more participant folders", file=sys.stderr)
        return 2
    missing = [f for f in folders if not (Path(f) / "manifest.json").is_file()]
    if missing:
        print(f"teleopd study report: {missing[0]} is not a study folder", file=sys.stderr)
        return 2
    page = Path(output) if output else Path(folders[0]).parent / "study-report.html"
    t0 = time.perf_counter()
    try:
        summary, note = build_report(folders, page, json_output)
    except (OSError, ValueError, ConfigError, zlib.error) as exc:
        print(f"teleopd study report: {exc}", file=sys.stderr)
        return 1
    if note:
        print(f"teleopd study report: {note}", file=sys.stderr)
    n = len(summary["trials"])
    print(
        f"teleopd study report: {page} ({len(summary['participants'])} participant(s), {n} "
        f"trials, {time.perf_counter() - t0:.1f} s)",
        file=sys.stderr,
    )
    return 0
