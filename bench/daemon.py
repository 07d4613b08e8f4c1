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
import time
from dataclasses import dataclass

LOAD_SETUP_S = 90.0  # the load outlives the flight by at most this (connect, take-off, landing)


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
    # ---- the load rig (issue 16)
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
        "--legacy",
        default="",
        metavar="STEPS",
        help="fly the earlier way for these steps (comma-separated, or 'all'): "
        + ", ".join(LEGACY_STEPS),
    )
    parser.add_argument(
        "--compare",
        default="",
        metavar="STEPS",
        help="alternate flights with and without --legacy STEPS (comma-separated, or 'all'), "
        "--rounds times each, in this one process; prints both sides' medians",
    )
    parser.add_argument(
        "--rounds", type=int, default=3, help="flights per side with --compare (default 3)"
    )
    parser.add_argument(
        "--wire-tap",
        action="store_true",
        help="also time each setpoint on the loopback wire (root/CAP_NET_RAW): splits "
        "stick-to-setpoint into stick_to_wire_ms and wire_to_mock_ms",
    )


def _key(values) -> tuple[int, ...]:
    return tuple(int(round(v * 1e4)) for v in values)


def stick_to_setpoint_ms(sent: list, received: list) -> list[float]:
    """For each sent setpoint, ms from its stick sample to the first matching receive at the
    mock."""
    by_key: dict[tuple[int, ...], list[float]] = {}
    for r in received:
        by_key.setdefault(
            _key((r.roll_rate_rad_s, r.pitch_rate_rad_s, r.yaw_rate_rad_s, r.thrust)), []
        ).append(r.recv_time_s)
    out = []
    for t_s, values in sent:
        times = by_key.get(_key(values))
        if times:
            first = next((t for t in times if t >= t_s), None)
            if first is not None and first - t_s < 1.0:
                out.append((first - t_s) * 1e3)
    return out


def _raise_process(pid: int, priority: int) -> int:
    """SCHED_FIFO ``priority`` for every thread of process ``pid``; how many were raised."""
    import contextlib
    import os

    raised = 0
    for tid in os.listdir(f"/proc/{pid}/task"):
        with contextlib.suppress(OSError):
            os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
            raised += 1
    return raised


@dataclass(frozen=True)
class FlightOptions:
    """How one benchmark flight runs (beside the config)."""

    wire_tap: bool = False
    mock_priority: int = 0
    profile_cpu: bool = False  # --profile
    legacy: frozenset[str] = frozenset()  # --legacy: the earlier paths (``LEGACY_STEPS``)
    cpu_quota: float | None = None  # --cpu-quota: fraction of one core for control + worker


#: the steps of issue 24, each with its earlier path selectable (`--legacy`, `--compare`)
LEGACY_STEPS = ("streams", "telemetry_hops", "setpoint_call", "worker_channel")


def legacy_config(cfg, legacy: frozenset[str]):
    """``cfg`` with the legacy steps that live in the config (``streams``) applied."""
    import dataclasses

    if "streams" in legacy:
        cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, streams="mavsdk"))
    return cfg


async def _bench(cfg, duration_s: float, options: FlightOptions = FlightOptions()) -> dict:
    import resource

    import numpy as np

    from bench import daemon_profile
    from daemon.app import jitter_ms, percentile, route_mavsdk_logs
    from daemon.tickprofile import TickProfile
    from lab.flight import fly, start_mock
    from lab.flight_trace import FlightTrace
    from lab.simpilot import SimulatedPilotStick
    from sim.paths import make_path
    from sim.pilot import PilotModel, profile
    from vehicle.link import VehicleLink

    tick_profile = TickProfile()
    wire_tap, mock_priority, profile_cpu = (
        options.wire_tap,
        options.mock_priority,
        options.profile_cpu,
    )
    cfg = legacy_config(cfg, options.legacy)
    route_mavsdk_logs()
    mock = start_mock(cfg.sim.autopilot)
    mock_threads_raised = _raise_process(mock.pid, mock_priority) if mock_priority else 0
    quota = tap = None
    try:
        if options.cpu_quota is not None:  # after the mock: it stays outside the group
            from bench.cpu_quota import CpuQuota

            quota = CpuQuota(options.cpu_quota).enter()
        import dataclasses

        cfg = dataclasses.replace(
            cfg,
            link=dataclasses.replace(cfg.link, url=mock.client_url),
            sim=dataclasses.replace(cfg.sim, duration_s=duration_s),
        )
        if wire_tap:
            from bench.wiretap import WireTap

            port = int(mock.client_url.rsplit(":", 1)[1])
            tap = WireTap(port, max_s=duration_s + LOAD_SETUP_S).start()
        path = make_path(cfg.sim.path)
        trace = FlightTrace(path)
        marks: dict = {}

        def hook(service):
            marks["service"] = service

        link_legacy = options.legacy & {"telemetry_hops", "setpoint_call"}
        async with VehicleLink(cfg.link, legacy=link_legacy) as link:
            pilot = PilotModel(
                profile(cfg.sim.pilot_profile),
                cfg.sim.seed,
                path=path,
                dt_s=cfg.control.period_s,
                speed_max_m_s=cfg.engine.speed_max_m_s,
                yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
            )
            stick = SimulatedPilotStick(pilot, lambda: link.telemetry)
            cpu = {}
            _state = {"armed": False}

            def snapshot(service) -> tuple:
                """Clock, CPU and counters at one instant: the measured window is t1 - t0."""
                return (
                    time.monotonic(),
                    _cpu_self(),
                    0.0,
                    service.worker.process_cpu_s(),
                    service.stats.ticks,
                    service.stats.deadline_misses,
                    service.stats.assisted_ticks,
                    len(service.stats.sent),
                )

            def on_row(row):
                service = marks["service"]
                if trace.origin is not None and not _state["armed"]:
                    _state["armed"] = True
                    cpu["t0"] = snapshot(service)
                    cpu["q0"] = quota.throttling() if quota is not None else {}
                    if profile_cpu:
                        cpu["p0"] = profile_snapshot(service)
                if trace.origin is None and _state["armed"] and "t1" not in cpu:
                    cpu["t1"] = snapshot(service)
                    cpu["q1"] = quota.throttling() if quota is not None else {}
                    if profile_cpu:
                        cpu["p1"] = profile_snapshot(service)

            def profile_snapshot(service):
                return daemon_profile.take(
                    tick_profile, service.worker.process_cpu_s(), link.callback_thread_id
                )

            def _cpu_self() -> float:
                ru = resource.getrusage(resource.RUSAGE_SELF)
                return ru.ru_utime + ru.ru_stime

            def hook2(service):
                hook(service)
                if profile_cpu:
                    service.profile = tick_profile
                service.worker.legacy_channel = "worker_channel" in options.legacy
                service.listeners.append(on_row)

            service = await fly(
                cfg, link, stick, simulated=stick, trace=trace, status=False, service_hook=hook2
            )
        received = mock.setpoints()
    finally:
        quota_report = quota.report() if quota is not None else None
        if quota is not None:
            quota.close()
        mock.stop()
        if wire_tap and tap is not None:
            tap.stop()
    t0, t1 = cpu["t0"], cpu.get("t1") or cpu["t0"]
    wall = t1[0] - t0[0]
    main_cpu = (t1[1] - t0[1]) - (t1[2] - t0[2])
    worker_cpu = t1[3] - t0[3]
    stats = service.stats
    first, last = t0[4], t1[4]
    starts = stats.tick_start_s[first:last]
    jitter = jitter_ms(starts, cfg.control.period_s)
    misses = t1[5] - t0[5]
    assisted_mode_ticks = last - first
    latency = stick_to_setpoint_ms(stats.sent[t0[7] : t1[7]], received)
    split = {}
    if tap is not None:
        parts = tap.split_latency(stats.sent[t0[7] : t1[7]], received, _key)
        split = {
            name: {
                "p50": round(percentile(v, 50), 3),
                "p99": round(percentile(v, 99), 3),
                "n": len(v),
            }
            for name, v in parts.items()
        }
        split["wire_tap_error"] = tap.error
    if quota_report is not None:
        q0, q1 = cpu.get("q0", {}), cpu.get("q1") or cpu.get("q0", {})
        window = {k: round(q1[k] - q0[k], 4) for k in q1 if k in q0}
        split["cpu_quota"] = {**quota_report, "offboard_window": window}
    if profile_cpu:
        split["profile"] = daemon_profile.split(cpu["p0"], cpu.get("p1") or cpu["p0"])
    return {
        "tick_jitter_ms": {
            "p50": round(percentile(jitter, 50), 3),
            "p99": round(percentile(jitter, 99), 3),
            "max": round(max(jitter) if jitter else 0.0, 3),
        },
        "deadline_miss_fraction": round(misses / max(1, assisted_mode_ticks), 5),
        "stick_to_setpoint_ms": {
            "p50": round(percentile(latency, 50), 3),
            "p99": round(percentile(latency, 99), 3),
        },
        "cpu_fraction": round((main_cpu + worker_cpu) / max(wall, 1e-9), 4),
        "cpu_fraction_control": round(main_cpu / max(wall, 1e-9), 4),
        "cpu_fraction_worker": round(worker_cpu / max(wall, 1e-9), 4),
        "ticks": last - first,
        "deadline_misses": misses,
        "setpoints_matched": len(latency),
        "offboard_s": round(wall, 2),
        "worker_mode": cfg.worker.mode,
        "lag_p99_ms": round(
            float(np.percentile(stats.lag_ms[first:last], 99)) if last > first else 0.0, 3
        ),
        "watchdog_trips": stats.watchdog_trips,
        "realtime_priority": cfg.control.realtime_priority,
        "realtime": stats.realtime,
        "mock_priority": mock_priority,
        "mock_threads_raised": mock_threads_raised,
        "legacy": sorted(options.legacy),
        **split,
    }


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
    from bench.daemon_compare import parse_steps

    try:
        legacy = parse_steps("--legacy", args.legacy)
        compare = parse_steps("--compare", args.compare)
        if args.cpu_quota is not None:
            from bench.cpu_quota import CpuQuota

            CpuQuota(args.cpu_quota)  # checks the value before anything flies
    except ValueError as exc:
        print(f"teleopd: {exc}", file=sys.stderr)
        return 2
    if compare and not 1 <= args.rounds <= 50:
        print(f"teleopd: --rounds {args.rounds} is not allowed: expected 1..50", file=sys.stderr)
        return 2
    if args.cpu_quota is not None:
        from bench.cpu_quota import unavailable_reason

        reason = unavailable_reason()
        if reason is not None:
            print(f"teleopd: --cpu-quota: {reason}", file=sys.stderr)
            return 3
    options = FlightOptions(
        args.wire_tap, args.mock_priority, args.profile or bool(compare), legacy, args.cpu_quota
    )
    from bench.cpu_quota import QuotaUnavailable
    from bench.daemon_compare import compare_steps

    logging.basicConfig(level=logging.ERROR)
    print(
        f"bench daemon: {args.duration:g} s of offboard flight on the mock, "
        f"worker={cfg.worker.mode}, realtime_priority={cfg.control.realtime_priority}, "
        f"load: {args.load} CPU hogs{', disk writer' if args.io_load else ''}",
        file=sys.stderr,
    )
    try:
        with load:
            if compare:
                result = compare_steps(cfg, args.duration, options, compare, args.rounds)
            else:
                result = asyncio.run(_bench(cfg, args.duration, options))
    except QuotaUnavailable as exc:
        print(f"teleopd: --cpu-quota: {exc}", file=sys.stderr)
        return 3
    result["load"] = load.report()
    print(json.dumps(result))
    return 0
