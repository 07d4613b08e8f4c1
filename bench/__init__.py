"""bench: user-facing benchmarks (`teleopd bench ...`), each printing JSON on stdout."""

import json
from typing import Any


def print_result(result: dict[str, Any], compact: bool) -> None:
    """Print a benchmark result as one JSON object: one line with --json, else indented."""
    print(json.dumps(result) if compact else json.dumps(result, indent=2))
