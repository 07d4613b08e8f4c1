"""`python -m lab.faultrun --faults JSON --config FILE`: `teleopd run` with a lab fault plan.

The field command refuses a config with a ``faults:`` section; the lab's tests that need the
real service process under a fault (a loop stalled for 30 s while SIGINT arrives, say) start
this instead: the same ``daemon.commands.run`` (its arguments, checks and exit codes), with a
``lab.faultplan.FaultPlan`` built from ``--faults`` handed to the service as an object.
"""

from __future__ import annotations

import argparse
import json
import sys

from daemon.commands import run as run_command
from daemon.config import ConfigError
from lab.faultplan import FAULT_KEYS, FaultPlan


def main(argv: list[str] | None = None) -> int:
    """Parse ``--faults`` beside `teleopd run`'s own arguments, then run the service."""
    parser = argparse.ArgumentParser(prog="python -m lab.faultrun", description=__doc__)
    run_command.configure(parser)
    parser.add_argument(
        "--faults",
        default="{}",
        metavar="JSON",
        help=f"the fault plan as a JSON object of {', '.join(FAULT_KEYS)}",
    )
    args = parser.parse_args(argv)
    try:
        plan = FaultPlan.from_mapping(json.loads(args.faults))
    except (json.JSONDecodeError, ConfigError) as exc:
        print(f"lab.faultrun: --faults: {exc}", file=sys.stderr)
        return 2
    return run_command.run(args, faults=plan)


if __name__ == "__main__":
    sys.exit(main())
