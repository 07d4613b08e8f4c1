"""The single entry point: help works and every registered subcommand is present."""

import importlib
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


def _run_and_list(argv: str, prefixes: tuple[str, ...]) -> tuple[str, str, str]:
    """Run ``main(argv)`` (a Python expression) in a fresh process: its exit code, the loaded
    modules that start with one of ``prefixes`` (comma-separated) and its stderr."""
    code = (
        "import sys\n"
        "from daemon.cli import main\n"
        "from daemon.config import SIM_CONFIG_PATH\n"
        f"rc = main({argv})\n"
        f"loaded = sorted(m for m in sys.modules if m.startswith({prefixes!r}))\n"
        "print('LOADED', rc, ','.join(loaded), file=sys.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    line = next(x for x in proc.stderr.splitlines() if x.startswith("LOADED"))
    _, rc, loaded = line.split(" ", 2)
    return rc, loaded, proc.stderr


def test_a_named_command_imports_only_its_own_module():
    """`teleopd check-config` runs without importing the other commands or the benchmarks (the
    full parser would import them all first); --help still lists every command."""
    rc, loaded, _ = _run_and_list(
        "['check-config', str(SIM_CONFIG_PATH)]", ("bench", "lab", "daemon.commands.")
    )
    assert rc == "0" and loaded == "daemon.commands.check_config"


def test_a_plugged_in_command_imports_only_its_own_command_module():
    """`teleopd sim` comes from the plugin table and imports no other command nor a benchmark;
    a bad --duration still exits 2 with the sim's one line, before anything flies."""
    rc, loaded, stderr = _run_and_list(
        "['sim', '--duration', '0']", ("bench", "lab.commands.", "daemon.commands.")
    )
    assert rc == "2" and loaded == "lab.commands.sim"
    assert "teleopd: invalid config: --duration" in stderr


def test_the_plugin_table_gives_every_lab_command_and_benchmark():
    """The entry points the install registered name modules with HELP, configure and run; the
    field commands stay the service's own."""
    commands = cli.plugins(cli.COMMAND_GROUP)
    benchmarks = cli.plugins(cli.BENCHMARK_GROUP)
    assert {"sim", "mock-vehicle", "replay", "experiment", "study"} <= set(commands)
    assert {"lwpr", "queue", "engine", "daemon", "faults", "soak"} <= set(benchmarks)
    assert not set(commands) & set(cli.COMMANDS)
    for module_name in [*commands.values(), *benchmarks.values()]:
        module = importlib.import_module(module_name)
        assert isinstance(module.HELP, str) and module.HELP, module_name
        assert callable(module.configure) and callable(module.run), module_name
