"""The single `teleopd` entry point: the field commands, and the commands that plug in.

The field commands (run, status, check-config, joysticks, warmup, report: what a drone runs)
are ``daemon.commands.<name>``. The lab's commands (``teleopd sim``, experiments, the study...)
and the benchmarks (``teleopd bench NAME``) join through the plugin table: the entry points
``teleopd.commands`` and ``teleopd.benchmarks`` of pyproject.toml, which the install registers.
The service names none of them, so nothing of the lab or the benchmarks reaches the field path.

Each subcommand module exposes ``configure(parser)`` and ``run(args) -> int`` (a plugin also
``HELP``, its one line), and keeps heavy imports (mavsdk, pygame, matplotlib) inside ``run`` so
that ``teleopd --help`` stays fast.

Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad config (nothing
was started), 130 interrupted by a second SIGINT.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
from collections.abc import Iterator, Sequence
from types import ModuleType

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

#: the field commands: name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("daemon.commands.run", "run the service against a vehicle (field or SITL)"),
    "check-config": (
        "daemon.commands.check_config",
        "validate a config file and print the resolved config",
    ),
    "joysticks": ("daemon.commands.joysticks", "list joysticks, or calibrate one (--calibrate)"),
    "warmup": (
        "daemon.commands.warmup",
        "compile the LWPR kernels into numba's cache (install step; prints the time)",
    ),
    "status": ("daemon.commands.status", "what the running service is doing (--json, --watch)"),
    "report": ("daemon.commands.report", "a flight log as one self-contained HTML page"),
}

#: the plugin table's entry-point groups (pyproject.toml): more commands, and the benchmarks
COMMAND_GROUP = "teleopd.commands"
BENCHMARK_GROUP = "teleopd.benchmarks"


def plugins(group: str) -> dict[str, str]:
    """The installed plugins of an entry-point ``group``: name -> module, in the table's order."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=group)}


def _load(module_name: str) -> ModuleType | None:
    """The module, or None when it is not installed (a command left out of this install)."""
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            return None
        raise


def _add(sub: argparse._SubParsersAction, name: str, module: ModuleType, help_text: str) -> None:
    p = sub.add_parser(name, help=help_text, description=help_text)
    module.configure(p)
    p.set_defaults(_run=module.run)


def build_parser() -> argparse.ArgumentParser:
    """Build the full parser: the field commands, then every installed plugin; subcommands whose
    module is absent are left out."""
    parser = argparse.ArgumentParser(
        prog="teleopd",
        description="Assisted teleoperation daemon for multicopters.",
        epilog="Exit codes: 0 ok, 1 runtime failure, 2 bad usage or config, 130 interrupted.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        module = _load(module_name)
        if module is not None:
            _add(sub, name, module, help_text)
    for name, module_name in plugins(COMMAND_GROUP).items():
        module = _load(module_name) if name not in COMMANDS else None
        if module is not None:
            _add(sub, name, module, module.HELP)
    bench = sub.add_parser(
        "bench", help="benchmarks that print JSON", description="Benchmarks that print JSON."
    )
    bench_sub = bench.add_subparsers(dest="benchmark", metavar="BENCHMARK", required=True)
    for name, module_name in plugins(BENCHMARK_GROUP).items():
        module = _load(module_name)
        if module is not None:
            _add(bench_sub, name, module, module.HELP)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments and run one subcommand; returns its exit code.

    A named command (or ``bench NAME``) imports only its own module: building the full parser
    imports every command and benchmark (scipy, the fault rig...), which cost `teleopd run`
    and every experiment about half a second before they started. ``--help`` and unknown
    names go through the full parser.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    module_name, prog, rest = _named(argv)
    if module_name is not None:
        code = _run_one(module_name, prog, rest)
        if code is not None:
            return code
    parser = build_parser()
    args = parser.parse_args(argv)
    with _missing_package_says_one_line(" ".join(argv[:2]) if argv[:1] == ["bench"] else argv[0]):
        return int(args._run(args) or EXIT_OK)
    return EXIT_FAILURE


def _named(argv: list[str]) -> tuple[str | None, str, list[str]]:
    """The module of the subcommand ``argv`` names (None: none, or an option like --help), its
    program name and its own arguments; the plugin table is read only past the field commands."""
    if not argv or argv[0].startswith("-"):
        return None, "teleopd", argv
    if argv[0] in COMMANDS:
        return COMMANDS[argv[0]][0], f"teleopd {argv[0]}", argv[1:]
    if argv[0] == "bench":
        if len(argv) > 1 and not argv[1].startswith("-"):
            module_name = plugins(BENCHMARK_GROUP).get(argv[1])
            return module_name, f"teleopd bench {argv[1]}", argv[2:]
        return None, "teleopd bench", argv[1:]
    return plugins(COMMAND_GROUP).get(argv[0]), f"teleopd {argv[0]}", argv[1:]


def _run_one(module_name: str, prog: str, argv: list[str]) -> int | None:
    """One subcommand with only its own module imported (None: its module is absent)."""
    module = _load(module_name)
    if module is None:
        return None
    help_text = getattr(module, "HELP", None) or next(
        (h for m, h in COMMANDS.values() if m == module_name), None
    )
    parser = argparse.ArgumentParser(prog=prog, description=help_text)
    module.configure(parser)
    args = parser.parse_args(argv)
    with _missing_package_says_one_line(prog.removeprefix("teleopd ")):
        return int(module.run(args) or EXIT_OK)
    return EXIT_FAILURE


#: teleopd's own packages below the plugins (the plugins' own are read from their table): a
#: missing one of these is a broken install, not a missing part
_OWN_PACKAGES = ("intent", "vehicle", "daemon", "sim")
#: import name -> the name pip installs it by, where they differ
_PIP_NAMES = {"yaml": "PyYAML"}


def _own_packages() -> set[str]:
    """teleopd's own top-level packages: the floors below the plugins and the plugins' own."""
    plugged = {**plugins(COMMAND_GROUP), **plugins(BENCHMARK_GROUP)}.values()
    return {*_OWN_PACKAGES, *(m.partition(".")[0] for m in plugged)}


@contextlib.contextmanager
def _missing_package_says_one_line(command: str) -> Iterator[None]:
    """A third-party package a command needs but the install lacks: one line that names it and
    the install command, exit 1 (the ``with`` body's return is skipped), never a traceback."""
    try:
        yield
    except ModuleNotFoundError as exc:
        package = (exc.name or "").partition(".")[0]
        if not package or package in _own_packages():
            raise
        print(
            f"teleopd {command}: needs the Python package {package!r}, which is not installed "
            f"here; install it into this environment with `pip install -c constraints.txt "
            f"{_PIP_NAMES.get(package, package)}` (from the teleopd checkout)",
            file=sys.stderr,
        )


if __name__ == "__main__":
    sys.exit(main())
