"""`teleopd check-config FILE`: validate a config file and print the resolved config (exit 2 if
bad). It checks what `teleopd run` checks before it starts: every key, and the files the config
names, the link URL's form and the stick mapping against the calibration (``daemon.preflight``).
"""

from __future__ import annotations

import argparse
import sys


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments: the file to check, and the output format."""
    parser.add_argument("file", help="YAML config file")
    parser.add_argument(
        "--json", action="store_true", help="print the resolved config as JSON instead of YAML"
    )
    parser.epilog = (
        "Exit codes: 0 valid, 2 invalid (the message names the key path, the value and "
        "what is allowed). Run it as the service's user: it reads the files the config names."
    )


def run(args: argparse.Namespace) -> int:
    """Validate ``args.file``; print the resolved config on stdout, or the error on stderr."""
    import json

    import yaml

    from daemon.config import ConfigError, load_config, resolved_mapping
    from daemon.preflight import deployment_notes, deployment_problems

    try:
        cfg = load_config(args.file)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return 2
    problems = deployment_problems(cfg)
    for problem in problems:
        print(f"teleopd: invalid config: {problem}", file=sys.stderr)
    if problems:
        return 2
    for note in deployment_notes(cfg):
        print(f"teleopd: note: {note}", file=sys.stderr)
    data = resolved_mapping(cfg)
    if args.json:
        print(json.dumps(data, indent=2, sort_keys=False))
    else:
        print(f"# resolved from {cfg.source}")
        print(yaml.safe_dump(data, sort_keys=False), end="")
    return 0
