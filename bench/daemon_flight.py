"""One flight of `teleopd bench daemon`: the daemon in sim mode against the mock, measured.

``_bench(cfg, duration_s, options)`` flies it and returns the figures (tick jitter, deadline
misses, stick-to-setpoint latency, CPU); ``FlightOptions`` says what it runs beside and with
(the mock's priority, the per-part CPU profile, the CPU quota, the wire tap). The command is
``bench.daemon``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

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
    cpu_quota: float | None = None  # --cpu-quota: fraction of one core for control + worker


class _Window:
    """The measured window of one flight: clock, CPU and counters when the offboard flight starts
    (``t0``) and ends (``t1``), with the CPU quota's throttling and the per-part profile (with
    ``--profile``) at both ends. Fed the service's per-tick rows."""

    def __init__(self, trace: Any, quota: Any, tick_profile: Any, profile_cpu: bool) -> None:
        self.trace, self.quota = trace, quota
        self.tick_profile, self.profile_cpu = tick_profile, profile_cpu
        self.service: Any = None
        self.link: Any = None
        self.cpu: dict[str, Any] = {}
        self._armed = False

    def attach(self, service: Any) -> None:
        """The service's hook: profile its tick (``--profile``) and read its rows."""
        self.service = service
        if self.profile_cpu:
            service.profile = self.tick_profile
        service.listeners.append(self.on_row)

    def snapshot(self) -> tuple:
        """Clock, CPU and counters at one instant: the measured window is t1 - t0."""
        import resource

        ru = resource.getrusage(resource.RUSAGE_SELF)
        service = self.service
        return (
            time.monotonic(),
            ru.ru_utime + ru.ru_stime,
            0.0,
            service.worker.process_cpu_s(),
            service.stats.ticks,
            service.stats.deadline_misses,
            service.stats.assisted_ticks,
            len(service.stats.sent),
        )

    def _mark(self, end: str) -> None:
        self.cpu[f"t{end}"] = self.snapshot()
        self.cpu[f"q{end}"] = self.quota.throttling() if self.quota is not None else {}
        if self.profile_cpu:
            from bench import daemon_profile

            self.cpu[f"p{end}"] = daemon_profile.take(
                self.tick_profile,
                self.service.worker.process_cpu_s(),
                self.link.callback_thread_id,
            )

    def on_row(self, row: dict) -> None:
        """Open the window when the flight trace starts (offboard), close it when it ends."""
        if self.trace.origin is not None and not self._armed:
            self._armed = True
            self._mark("0")
        if self.trace.origin is None and self._armed and "t1" not in self.cpu:
            self._mark("1")


async def _fly_measured(cfg, window: _Window) -> Any:
    """Fly ``cfg`` (its link on the mock) with the simulated pilot, ``window`` attached; returns
    the service."""
    from lab.flight import fly
    from lab.simpilot import SimulatedPilotStick
    from sim.pilot import PilotModel, profile
    from vehicle.link import VehicleLink

    async with VehicleLink(cfg.link) as link:
        window.link = link
        pilot = PilotModel(
            profile(cfg.sim.pilot_profile),
            cfg.sim.seed,
            path=window.trace.path,
            dt_s=cfg.control.period_s,
            speed_max_m_s=cfg.engine.speed_max_m_s,
            yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
        )
        stick = SimulatedPilotStick(pilot, lambda: link.telemetry)
        return await fly(
            cfg,
            link,
            stick,
            simulated=stick,
            trace=window.trace,
            status=False,
            service_hook=window.attach,
        )


def _splits(window: _Window, received: list, tap: Any, quota_report: Any) -> dict:
    """The optional parts of the result: the wire tap's latency split, the CPU quota's
    throttling over the window, the per-part CPU profile."""
    from bench import daemon_profile
    from daemon.app import percentile

    cpu = window.cpu
    t0, t1 = cpu["t0"], cpu.get("t1") or cpu["t0"]
    split: dict[str, Any] = {}
    if tap is not None:
        parts = tap.split_latency(window.service.stats.sent[t0[7] : t1[7]], received, _key)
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
        throttled = {k: round(q1[k] - q0[k], 4) for k in q1 if k in q0}
        split["cpu_quota"] = {**quota_report, "offboard_window": throttled}
    if window.profile_cpu:
        split["profile"] = daemon_profile.split(cpu["p0"], cpu.get("p1") or cpu["p0"])
    return split


def _figures(cfg, window: _Window, received: list) -> dict:
    """Jitter, deadline misses, latency and CPU over the measured window."""
    import numpy as np

    from daemon.app import jitter_ms, percentile

    t0, t1 = window.cpu["t0"], window.cpu.get("t1") or window.cpu["t0"]
    wall = t1[0] - t0[0]
    main_cpu = (t1[1] - t0[1]) - (t1[2] - t0[2])
    worker_cpu = t1[3] - t0[3]
    stats = window.service.stats
    first, last = t0[4], t1[4]
    jitter = jitter_ms(stats.tick_start_s[first:last], cfg.control.period_s)
    misses = t1[5] - t0[5]
    latency = stick_to_setpoint_ms(stats.sent[t0[7] : t1[7]], received)
    return {
        "tick_jitter_ms": {
            "p50": round(percentile(jitter, 50), 3),
            "p99": round(percentile(jitter, 99), 3),
            "max": round(max(jitter) if jitter else 0.0, 3),
        },
        "deadline_miss_fraction": round(misses / max(1, last - first), 5),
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
    }


async def _bench(cfg, duration_s: float, options: FlightOptions = FlightOptions()) -> dict:
    """One measured flight of ``duration_s`` s of offboard on the mock (in its own process, at
    ``options.mock_priority``), the control process in the CPU quota's group if one is asked."""
    import dataclasses

    from daemon.app import route_mavsdk_logs
    from daemon.tickprofile import TickProfile
    from lab.flight import start_mock
    from lab.flight_trace import FlightTrace
    from sim.paths import make_path

    route_mavsdk_logs()
    mock = start_mock(cfg.sim.autopilot)
    priority = options.mock_priority
    mock_threads_raised = _raise_process(mock.pid, priority) if priority else 0
    quota = tap = None
    try:
        if options.cpu_quota is not None:  # after the mock: it stays outside the group
            from bench.cpu_quota import CpuQuota

            quota = CpuQuota(options.cpu_quota).enter()
        cfg = dataclasses.replace(
            cfg,
            link=dataclasses.replace(cfg.link, url=mock.client_url),
            sim=dataclasses.replace(cfg.sim, duration_s=duration_s),
        )
        if options.wire_tap:
            from bench.wiretap import WireTap

            port = int(mock.client_url.rsplit(":", 1)[1])
            tap = WireTap(port, max_s=duration_s + LOAD_SETUP_S).start()
        trace = FlightTrace(make_path(cfg.sim.path))
        window = _Window(trace, quota, TickProfile(), options.profile_cpu)
        await _fly_measured(cfg, window)
        received = mock.setpoints_received()
    finally:
        quota_report = quota.report() if quota is not None else None
        if quota is not None:
            quota.close()
        mock.stop()
        if tap is not None:
            tap.stop()
    return {
        **_figures(cfg, window, received),
        "mock_priority": priority,
        "mock_threads_raised": mock_threads_raised,
        **_splits(window, received, tap, quota_report),
    }
