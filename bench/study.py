"""`teleopd bench study --json`: what the study's window costs the control loop, its frame rate,
and how long the study report takes.

``--view`` (default part): the daemon flies the mock with the simulated pilot (as `bench
daemon`), ``--flights`` offboard flights of ``--duration`` s, alternating with the study window
open (its own process, the loop's listener publishing the vehicle state to it, the drawing
under whatever SDL video driver is set: software rendering) and without it, in one run, so the
box's load swings hit both alike. Per flight: the tick-period jitter (|period - nominal|, ms)
median and p99 over the offboard ticks, deadline misses, ticks; with the window, its frame rate
(the window's own count over each second, median and minimum). Then the p99 difference.

``--report``: a study folder of ``--trials`` one-lap trials per condition (raw, adaptive, lpf)
is written (the trials flown closed loop on the simulated clock by ``sim.runner``, each written
as the daemon's flight log, sticks.csv and trial.json, so the report reads what it reads from a
flown study; flying 30 trials on the wall clock takes a quarter of an hour) and
``teleopd study report`` on it is timed.

The JSON has the load averages before and after each part.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: `teleopd bench study` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "the study window's cost to the control loop (--view, alternating) and the report's time"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of the benchmark."""
    parser.add_argument("--duration", type=float, default=20.0, help="seconds per flight")
    parser.add_argument("--flights", type=int, default=4, help="flights, alternating (even)")
    parser.add_argument("--report", action="store_true", help="time the study report instead")
    parser.add_argument("--trials", type=int, default=10, help="--report: trials per condition")
    parser.add_argument("--json", action="store_true", help="print JSON (always printed)")


def _cpu_s() -> float:
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


async def _flight(cfg: Any, view: bool) -> dict[str, Any]:
    import dataclasses

    import numpy as np

    from daemon.app import jitter_ms, percentile
    from lab.flight import fly, start_mock
    from lab.flight_trace import FlightTrace
    from lab.simpilot import SimulatedPilotStick
    from lab.study.channel import ViewChannel
    from lab.study.trial import TrialTrace
    from lab.study.view import ViewProcess
    from sim.paths import make_path
    from sim.pilot import PilotModel, profile
    from vehicle.link import VehicleLink

    mock = start_mock(cfg.sim.autopilot)
    channel = ViewChannel()
    window = ViewProcess(channel, (900, 700), "bench") if view else None
    if window is not None:
        channel.send("course", path=cfg.sim.path, params={}, gates=4)
    fps: list[float] = []
    try:
        cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=mock.client_url))
        path = make_path(cfg.sim.path)
        async with VehicleLink(cfg.link) as link:
            pilot = PilotModel(
                profile(cfg.sim.pilot_profile), cfg.sim.seed, path=path,
                dt_s=cfg.control.period_s, speed_max_m_s=cfg.engine.speed_max_m_s,
                yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
            )  # fmt: skip
            stick = SimulatedPilotStick(pilot, lambda: link.telemetry)
            stick.last_raw = (0.0, 0.0, 0.0)
            hovering = asyncio.Event()
            # the same listener either way: with no window it publishes to nobody
            trace = (
                TrialTrace(path, 1000, _RawOf(stick), channel, hovering)
                if view
                else FlightTrace(path)
            )

            async def sample_fps() -> None:
                while True:
                    await asyncio.sleep(1.0)
                    if trace.origin is not None and channel.fps.value > 0:
                        fps.append(channel.fps.value)

            sampler = asyncio.create_task(sample_fps())
            try:
                service = await fly(
                    cfg, link, stick, simulated=stick, trace=trace, status=False,
                    hovering=hovering,
                )  # fmt: skip
            finally:
                sampler.cancel()
        st = service.stats
        starts = np.asarray(st.tick_start_s)
        # the offboard ticks: from the first pilot tick on, as many as the flight had
        jit = jitter_ms(list(starts[-max(st.pilot_ticks, 2) :]), cfg.control.period_s)
        return {
            "view": view,
            "ticks": st.ticks,
            "pilot_ticks": st.pilot_ticks,
            "deadline_misses": st.deadline_misses,
            "jitter_median_ms": round(percentile(jit, 50), 3),
            "jitter_p99_ms": round(percentile(jit, 99), 3),
            "fps_median": round(float(np.median(fps)), 1) if fps else None,
            "fps_min": round(float(np.min(fps)), 1) if fps else None,
            "frames": int(channel.frames.value),
        }
    finally:
        if window is not None:
            window.stop()
        mock.stop()


class _RawOf:
    """The simulated pilot's stick as ``TrialTrace`` reads a condition stick's raw value."""

    def __init__(self, stick: Any) -> None:
        self.stick = stick

    @property
    def last_raw(self) -> tuple[float, float, float]:
        return self.stick.last_stick


def bench_view(duration_s: float, flights: int) -> dict[str, Any]:
    """Alternate flights with and without the window; the figures per flight and the p99
    difference of the medians over each kind."""
    import dataclasses

    import numpy as np

    from daemon.app import route_mavsdk_logs
    from daemon.config import SIM_CONFIG_PATH, load_config

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    cfg = load_config(SIM_CONFIG_PATH)
    cfg = dataclasses.replace(
        cfg,
        sim=dataclasses.replace(cfg.sim, duration_s=duration_s),
        log=dataclasses.replace(cfg.log, dir=tempfile.mkdtemp(prefix="teleopd-bench-study-")),
    )
    route_mavsdk_logs()
    before = _load()
    rows = []
    for k in range(flights):
        rows.append(asyncio.run(_flight(cfg, view=k % 2 == 1)))
        print(json.dumps(rows[-1]), file=sys.stderr)
    on = [r for r in rows if r["view"]]
    off = [r for r in rows if not r["view"]]
    p99_on = float(np.median([r["jitter_p99_ms"] for r in on])) if on else None
    p99_off = float(np.median([r["jitter_p99_ms"] for r in off])) if off else None
    return {
        "benchmark": "study --view",
        "duration_s": duration_s,
        "flights": rows,
        "jitter_p99_ms_with_view": p99_on,
        "jitter_p99_ms_without": p99_off,
        "jitter_p99_delta_ms": None if p99_on is None or p99_off is None else p99_on - p99_off,
        "misses_with_view": sum(r["deadline_misses"] for r in on),
        "misses_without": sum(r["deadline_misses"] for r in off),
        "fps_median": float(np.median([r["fps_median"] for r in on if r["fps_median"]]))
        if any(r["fps_median"] for r in on)
        else None,
        "sdl_videodriver": os.environ.get("SDL_VIDEODRIVER"),
        "load_before": before,
        "load_after": _load(),
        "cpus": os.cpu_count(),
    }


# ------------------------------------------------------------------ the report's size
def write_study_folder(root: Path, trials_per_condition: int) -> Path:
    """A participant folder of one-lap lemniscate trials of raw, adaptive and lpf, flown on the
    simulated clock (``sim.runner``) and written as a flown study writes them."""
    import yaml

    from daemon.config import LogConfig
    from daemon.flightlog import FlightLog
    from intent.config import EngineConfig
    from lab.study.folder import StudyFolder, write_sticks
    from lab.study.order import trial_plan
    from lab.study.studyfile import study_from_mapping
    from sim.pilot import profile
    from sim.runner import TrialSetup, run_trial

    text = (
        "study: {name: bench, seed: 1}\ncourse: {path: lemniscate, laps: 1}\n"
        f"conditions: [raw, adaptive, lpf]\ntrials: {{per_condition: {trials_per_condition}, "
        "practice: 0}\n"
    )
    study = study_from_mapping(yaml.safe_load(text))
    plan = trial_plan(study, 0)
    folder = StudyFolder.create(root / "P01", text, plan, {"participant": "P01", "pilot": "sim"})
    setup = TrialSetup(path=study.path(), pilot=profile("expert"), engine=EngineConfig())
    conditions = {c.name: c for c in study.resolved_conditions()}
    for entry in folder.trials:
        result = run_trial(setup, conditions[entry["condition"]], int(entry["seed"]))
        trial_dir = folder.begin(entry)
        log = FlightLog(
            LogConfig(True, str(trial_dir), 64.0, 50, 50),
            extra_columns=("eng_belief_mean_yaw", "eng_belief_lo_yaw", "eng_belief_hi_yaw"),
        )
        sticks = []
        state = "OFFBOARD_ASSIST" if entry["condition"] == "adaptive" else "OFFBOARD_RAW"
        for k in range(result.stick.shape[0]):
            t_s = k * result.dt_s
            log.append(
                {
                    "t_s": t_s, "tick": k, "state": state,
                    "stick_speed": result.stick[k, 0], "stick_yaw": result.stick[k, 1],
                    "stick_climb": result.stick[k, 2], "sel_speed": result.selected[k, 0],
                    "sel_yaw": result.selected[k, 1], "sel_climb": result.selected[k, 2],
                    "veh_n_m": result.pos_ned_m[k, 0], "veh_e_m": result.pos_ned_m[k, 1],
                    "veh_d_m": result.pos_ned_m[k, 2],
                    "eng_belief_mean_yaw": result.belief_mean[k],
                    "eng_belief_lo_yaw": result.belief_lower[k],
                    "eng_belief_hi_yaw": result.belief_upper[k],
                }
            )  # fmt: skip
            sticks.append((t_s, k, *result.stick[k]))
        log.close()
        write_sticks(trial_dir / "sticks.csv", sticks)
        lap = result.lap_s
        folder.complete(
            entry,
            {
                "condition": entry["condition"],
                "seed": entry["seed"],
                "course_origin_ne_m": [0.0, 0.0],
                "lap_time_s": lap if lap == lap and lap != float("inf") else None,
                "laps_done": int(lap != float("inf")),
                "ratings": {"smooth": 4, "in_control": 4},
            },
        )
    return folder.root


def bench_report(trials_per_condition: int) -> dict[str, Any]:
    """Write the folder, then time the report on it."""
    from lab.study.report import build_report

    with tempfile.TemporaryDirectory(prefix="teleopd-bench-report-") as tmp:
        t0 = time.perf_counter()
        root = write_study_folder(Path(tmp), trials_per_condition)
        written_s = time.perf_counter() - t0
        before = _load()
        cpu0 = _cpu_s()
        t1 = time.perf_counter()
        summary, note = build_report([root], Path(tmp) / "report.html")
        build_s = time.perf_counter() - t1
        cpu_s = _cpu_s() - cpu0
        ticks = sum(1 for _ in Path(tmp).rglob("sticks.csv"))
        return {
            "benchmark": "study --report",
            "conditions": 3,
            "trials_per_condition": trials_per_condition,
            "trials": len(summary["trials"]),
            "trial_folders": ticks,
            "folder_written_s": round(written_s, 2),
            "report_build_s": round(build_s, 2),
            "report_cpu_s": round(cpu_s, 2),  # this process and its replay workers
            "note": note,
            "load_before": before,
            "load_after": _load(),
            "cpus": os.cpu_count(),
        }


def run(args: argparse.Namespace) -> int:
    """Run one part and print its JSON."""
    if args.report:
        result = bench_report(args.trials)
    else:
        result = bench_view(args.duration, args.flights)
    print(json.dumps(result))
    return 0
