"""The single `teleopd` entry point: dispatches to one module per subcommand.

Each subcommand lives in its own module (``daemon.commands.<name>`` or, for
benchmarks, ``bench.<name>``) exposing ``configure(parser)`` and
``run(args) -> int``. Modules keep heavy imports (mavsdk, pygame, matplotlib)
inside ``run`` so that ``teleopd --help`` stays fast.

Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad config (nothing
was started), 130 interrupted by a second SIGINT.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
from collections.abc import Iterator, Sequence

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("daemon.commands.run", "run the service against a vehicle (field or SITL)"),
    "sim": (
        "daemon.commands.sim",
        "fly the mock vehicle with a simulated pilot (the embedded default)",
    ),
    "mock-vehicle": (
        "daemon.commands.mock_vehicle",
        "run the MAVLink mock autopilot (PX4 or ArduCopter flavour)",
    ),
    "replay": ("daemon.commands.replay", "replay recorded stick input through every condition"),
    "experiment": (
        "daemon.commands.experiment",
        "closed-loop experiments reproducing the paper's figures",
    ),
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
    "study": (
        "daemon.commands.study",
        "fly the paper's experiment with a person at the stick (blind trials, a window, a "
        "report)",
    ),
}

BENCHMARKS: dict[str, tuple[str, str]] = {
    "lwpr": ("bench.lwpr", "LWPR accuracy and speed on the reference library's test cases"),
    "queue": ("bench.queue", "the batched LWPR model queue, per tick"),
    "engine": (
        "bench.engine",
        "the intent engine's select and observe_and_prepare, per tick",
    ),
    "link": ("bench.link", "setpoint transport latency from the MAVSDK link to the mock"),
    "daemon": (
        "bench.daemon",
        "the daemon in sim mode: tick jitter, deadline misses, latency, CPU",
    ),
    "streams": (
        "bench.streams",
        "messages a second the autopilot sends the link, per link.streams, and after close",
    ),
    "faults": ("bench.faults", "run the fault scenarios and report detection and recovery"),
    "ground_stick": (
        "bench.ground_stick",
        "the stick at a simulated ground station: ground station to setpoint, radio model",
    ),
    "study": (
        "bench.study",
        "the study window's cost to the control loop (--view, alternating) and the report's time",
    ),
    "soak": (
        "bench.soak",
        "long flight on a simulated clock: RSS, deadline misses, log size",
    ),
    "sitl": (
        "bench.sitl",
        "teleopd sim against the mock and against PX4 and ArduCopter SITL: the summaries",
    ),
}


def _load(module_name: str):
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name == module_name:
            return None
        raise


def build_parser() -> argparse.ArgumentParser:
    """Build the full parser; subcommands whose module is absent are left out."""
    parser = argparse.ArgumentParser(
        prog="teleopd",
        description="Assisted teleoperation daemon for multicopters.",
        epilog="Exit codes: 0 ok, 1 runtime failure, 2 bad usage or config, 130 interrupted.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, help_text) in COMMANDS.items():
        module = _load(module_name)
        if module is None:
            continue
        p = sub.add_parser(name, help=help_text, description=help_text)
        module.configure(p)
        p.set_defaults(_run=module.run)
    bench = sub.add_parser(
        "bench", help="benchmarks that print JSON", description="Benchmarks that print JSON."
    )
    bench_sub = bench.add_subparsers(dest="benchmark", metavar="BENCHMARK", required=True)
    for name, (module_name, help_text) in BENCHMARKS.items():
        module = _load(module_name)
        if module is None:
            continue
        p = bench_sub.add_parser(name, help=help_text, description=help_text)
        module.configure(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments and run one subcommand; returns its exit code.

    A named command (or ``bench NAME``) imports only its own module: building the full parser
    imports every command and benchmark (scipy, the fault rig...), which cost `teleopd run`
    and every experiment about half a second before they started. ``--help`` and unknown
    names go through the full parser.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] and argv[0] in COMMANDS:
        code = _run_one(COMMANDS, argv[0], f"teleopd {argv[0]}", argv[1:])
        if code is not None:
            return code
    if argv[:1] == ["bench"] and len(argv) > 1 and argv[1] in BENCHMARKS:
        code = _run_one(BENCHMARKS, argv[1], f"teleopd bench {argv[1]}", argv[2:])
        if code is not None:
            return code
    parser = build_parser()
    args = parser.parse_args(argv)
    with _missing_package_says_one_line(" ".join(argv[:2]) if argv[:1] == ["bench"] else argv[0]):
        return int(args._run(args) or EXIT_OK)
    return EXIT_FAILURE


def _run_one(
    table: dict[str, tuple[str, str]], name: str, prog: str, argv: list[str]
) -> int | None:
    """One subcommand with only its own module imported (None: its module is absent)."""
    module_name, help_text = table[name]
    module = _load(module_name)
    if module is None:
        return None
    parser = argparse.ArgumentParser(prog=prog, description=help_text)
    module.configure(parser)
    args = parser.parse_args(argv)
    with _missing_package_says_one_line(prog.removeprefix("teleopd ")):
        return int(module.run(args) or EXIT_OK)
    return EXIT_FAILURE


#: teleopd's own packages: a missing one of these is a broken install, not a missing part
_OWN_PACKAGES = ("intent", "vehicle", "daemon", "sim", "bench")
#: import name -> the name pip installs it by, where they differ
_PIP_NAMES = {"yaml": "PyYAML"}


@contextlib.contextmanager
def _missing_package_says_one_line(command: str) -> Iterator[None]:
    """A third-party package a command needs but the install lacks: one line that names it and
    the install command, exit 1 (the ``with`` body's return is skipped), never a traceback."""
    try:
        yield
    except ModuleNotFoundError as exc:
        package = (exc.name or "").partition(".")[0]
        if not package or package in _OWN_PACKAGES:
            raise
        print(
            f"teleopd {command}: needs the Python package {package!r}, which is not installed "
            f"here; install it into this environment with `pip install -c constraints.txt "
            f"{_PIP_NAMES.get(package, package)}` (from the teleopd checkout)",
            file=sys.stderr,
        )


if __name__ == "__main__":
    sys.exit(main())
