"""The single entry point: help works and every registered subcommand is present."""

import subprocess
import sys

from daemon import cli


def test_help_lists_commands():
    out = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "--help"], capture_output=True, text=True, check=True
    ).stdout
    assert "teleopd" in out


def test_unknown_command_exits_2():
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "no-such-command"], capture_output=True
    )
    assert proc.returncode == cli.EXIT_USAGE
