"""bench: user-facing benchmarks (`teleopd bench ...`), each printing JSON on stdout.

Also what several benchmarks report alike: the process's resident memory, and the machine a
figure was measured on.
"""

import json
import os
import platform
from typing import Any


def print_result(result: dict[str, Any], compact: bool) -> None:
    """Print a benchmark result as one JSON object: one line with --json, else indented."""
    print(json.dumps(result) if compact else json.dumps(result, indent=2))


def current_rss_mb() -> float:
    """This process's resident set size in MB (Linux /proc; 0 where unavailable)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return 0.0


def machine_info(**extra: Any) -> dict[str, Any]:
    """The machine a benchmark ran on (platform, architecture, CPUs, Python), plus ``extra``."""
    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        **extra,
    }
