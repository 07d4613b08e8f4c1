"""One flight of `teleopd bench daemon`: the daemon in sim mode against the mock, measured.

``_bench(cfg, duration_s, options)`` flies it and returns the figures (tick jitter, deadline
misses, stick-to-setpoint latency, CPU); ``FlightOptions`` says what it runs beside and with
(the load rig, the real-time priority, the legacy steps of ``--compare``, the wire tap). The
command (``bench.daemon``) and the comparison of steps (``bench.daemon_compare``) both fly
through here, so neither imports the other.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

LOAD_SETUP_S = 90.0  # the load outlives the flight by at most this (connect, take-off, landing)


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
