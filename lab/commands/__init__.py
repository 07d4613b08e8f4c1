"""lab.commands: one module per lab subcommand of `teleopd` (the plugin table's
``teleopd.commands``).

Each has HELP, configure(parser) and run(args) -> exit code (``daemon.cli``'s exit codes).
"""

from __future__ import annotations

import json
import sys
from typing import Any


def write_json(summary: Any) -> None:
    """A command's summary on stdout as strict JSON (a NaN is an error, not ``NaN``), one line
    per key at one space of indent, then a newline: what ``--json`` prints."""
    json.dump(summary, sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")
