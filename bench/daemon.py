"""`teleopd bench daemon --json`: the daemon in sim mode (mock PX4, simulated pilot, default
config).

Measured over the offboard flight: tick period jitter (|actual period - nominal|), the
deadline-miss fraction of assisted ticks, end-to-end latency from the stick sample to the
mock receiving the matching SET_ATTITUDE_TARGET (setpoints matched by value), and the
daemon's CPU use as a fraction of one core (the control process plus the inference
worker process; the mock runs in its own process and is not counted). One JSON object on stdout.

The load rig (``bench/load.py``): ``--load N`` runs N CPU hogs at normal priority beside the
flight and ``--io-load`` a disk writer with an fsync per MiB, both bounded in time and stopped
with the bench; ``--realtime-priority P`` overrides ``control.realtime_priority``. The JSON
says what the flight ran under: ``load`` (hogs, writer figures, load averages before, during
and after, CPU count) and ``realtime`` (what the kernel granted), beside ``watchdog_trips``.
"""

from __future__ import annotations

import argparse
import json
import sys

from bench.daemon_flight import LOAD_SETUP_S, FlightOptions, _bench

#: `teleopd bench daemon` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "the daemon in sim mode: tick jitter, deadline misses, latency, CPU"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of the benchmark."""
    parser.add_argument(
        "--duration", type=float, default=60.0, help="seconds of offboard flight (default 60)"
    )
    parser.add_argument(
        "--config", default=None, help="config file (default: the embedded configs/sim.yaml)"
    )
    parser.add_argument(
        "--worker",
        choices=("process", "thread", "inline"),
        default=None,
        help="override worker.mode",
    )
    parser.add_argument(
        "--json", action="store_true", help="print JSON (always printed; kept for symmetry)"
    )
    # ---- the load rig
    parser.add_argument(
        "--load",
        type=int,
        default=0,
        metavar="N",
        help="run N CPU hogs at normal priority beside the flight (0..64, default 0)",
    )
    parser.add_argument(
        "--io-load",
        action="store_true",
        help="run a disk writer (1 MiB writes, each fsynced, in a temp dir) beside the flight",
    )
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=None,
        metavar="P",
        help="override control.realtime_priority (0 = off, 1..99 = SCHED_FIFO P)",
    )
    parser.add_argument(
        "--mock-priority",
        type=int,
        default=0,
        metavar="P",
        help="run the mock autopilot's process at SCHED_FIFO P (0 = normal priority, default): "
        "a real autopilot is its own computer and does not wait for this machine's CPU",
    )
    parser.add_argument(
        "--profile",
        action="store_true",
        help="also split the CPU per part of the tick (stick, telemetry, worker round trip, "
        'setpoint send, log, asyncio) and per thread, as a "profile" object',
    )
    parser.add_argument(
        "--cpu-quota",
        type=float,
        default=None,
        metavar="F",
        help="fly the control process and the worker in a cgroup with F of one core (e.g. "
        "0.25, a small companion computer's budget; root and a cgroup cpu controller needed)",
    )
    parser.add_argument(
        "--wire-tap",
        action="store_true",
        help="also time each setpoint on the loopback wire (root/CAP_NET_RAW): splits "
        "stick-to-setpoint into stick_to_wire_ms and wire_to_mock_ms",
    )


def _priority_allowed(flag: str, value: int, highest: int) -> bool:
    """Whether ``value`` is a SCHED_FIFO priority in [0, ``highest``]; if not, says so (naming
    the flag and the allowed values) on stderr."""
    if 0 <= value <= highest:
        return True
    print(
        f"teleopd: {flag}: value {value!r} is not allowed; expected an integer in [0, {highest}]",
        file=sys.stderr,
    )
    return False


def run(args: argparse.Namespace) -> int:
    """Fly the benchmark and print one JSON object."""
    import asyncio
    import dataclasses
    import logging

    from daemon.config import SIM_CONFIG_PATH, ConfigError, load_config

    try:
        cfg = load_config(args.config or SIM_CONFIG_PATH)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return 2
    if args.worker:
        cfg = dataclasses.replace(cfg, worker=dataclasses.replace(cfg.worker, mode=args.worker))
    if args.realtime_priority is not None:
        if not _priority_allowed("--realtime-priority", args.realtime_priority, 99):
            return 2
        control = dataclasses.replace(cfg.control, realtime_priority=args.realtime_priority)
        cfg = dataclasses.replace(cfg, control=control)
    if not _priority_allowed("--mock-priority", args.mock_priority, 98):
        return 2
    from bench.load import BackgroundLoad

    try:
        load = BackgroundLoad(args.load, args.io_load, max_s=args.duration + LOAD_SETUP_S)
    except ValueError as exc:
        print(f"teleopd: {exc}", file=sys.stderr)
        return 2
    try:
        if args.cpu_quota is not None:
            from bench.cpu_quota import CpuQuota

            CpuQuota(args.cpu_quota)  # checks the value before anything flies
    except ValueError as exc:
        print(f"teleopd: {exc}", file=sys.stderr)
        return 2
    if args.cpu_quota is not None:
        from bench.cpu_quota import unavailable_reason

        reason = unavailable_reason()
        if reason is not None:
            print(f"teleopd: --cpu-quota: {reason}", file=sys.stderr)
            return 3
    options = FlightOptions(args.wire_tap, args.mock_priority, args.profile, args.cpu_quota)
    from bench.cpu_quota import QuotaUnavailable

    logging.basicConfig(level=logging.ERROR)
    print(
        f"bench daemon: {args.duration:g} s of offboard flight on the mock, "
        f"worker={cfg.worker.mode}, realtime_priority={cfg.control.realtime_priority}, "
        f"load: {args.load} CPU hogs{', disk writer' if args.io_load else ''}",
        file=sys.stderr,
    )
    try:
        with load:
            result = asyncio.run(_bench(cfg, args.duration, options))
    except QuotaUnavailable as exc:
        print(f"teleopd: --cpu-quota: {exc}", file=sys.stderr)
        return 3
    result["load"] = load.report()
    print(json.dumps(result))
    return 0
