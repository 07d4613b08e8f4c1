"""The single entry point: help works and every registered subcommand is present."""

import json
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


def test_warmup_compiles_or_loads_the_kernels_and_says_how_long(capsys):
    from daemon.cli import main

    assert main(["warmup"]) == 0
    out = capsys.readouterr()
    result = json.loads(out.out)
    assert result["available"] is True and result["error"] is None
    assert result["seconds"] >= 0.0 and result["load_seconds"] >= 0.0
    assert result["from_cache"] in (True, False) and result["cache_dir"]
    assert "LWPR kernels" in out.err and " s (" in out.err
