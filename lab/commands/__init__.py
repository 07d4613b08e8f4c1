"""lab.commands: one module per lab subcommand of `teleopd` (the plugin table's
``teleopd.commands``).

Each has HELP, configure(parser) and run(args) -> exit code (``daemon.cli``'s exit codes).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


def write_json(summary: Any) -> None:
    """A command's summary on stdout as strict JSON (a NaN is an error, not ``NaN``), one line
    per key at one space of indent, then a newline: what ``--json`` prints."""
    json.dump(summary, sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")


def run_flight(command: str, main: Coroutine[Any, Any, T]) -> T | None:
    """Run a command's flight ``main`` on a fresh event loop and return its result; None when
    it failed at run time (a RuntimeError, an OSError or the vehicle link's ``VehicleError``),
    said on stderr as ``teleopd COMMAND: reason``: the command then exits 1. Anything else
    propagates (a bug, not a flight that failed)."""
    import asyncio

    try:
        return asyncio.run(main)
    except (RuntimeError, OSError) as exc:
        print(f"teleopd {command}: {exc}", file=sys.stderr)
        return None
    except Exception as exc:
        from vehicle.link import VehicleError  # imported (mavsdk) only once a flight failed

        if isinstance(exc, VehicleError):
            print(f"teleopd {command}: {exc.reason}", file=sys.stderr)
            return None
        raise
