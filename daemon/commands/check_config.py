"""`teleopd check-config FILE`: validate a config file and print the resolved config (exit 2 if
bad)."""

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
        "what is allowed)."
    )


def run(args: argparse.Namespace) -> int:
    """Validate ``args.file``; print the resolved config on stdout, or the error on stderr."""
    import json

    import yaml

    from daemon.config import ConfigError, load_config, resolved_mapping

    try:
        cfg = load_config(args.file)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return 2
    data = resolved_mapping(cfg)
    if args.json:
        print(json.dumps(data, indent=2, sort_keys=False))
    else:
        print(f"# resolved from {cfg.source}")
        print(yaml.safe_dump(data, sort_keys=False), end="")
    return 0
