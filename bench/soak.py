"""`teleopd bench soak --sim-seconds S --json`: simulated hours of the service's own ticks.

The soak flies ``daemon.app.Service`` itself, tick by tick (``start``, ``tick_once``,
``shutdown``; the service's ``run`` does the same on its rate keeper), against the PX4 mock's
``Px4Autopilot`` core with every message encoded to MAVLink bytes and parsed on the other side
(setpoints, commands and texts one way, telemetry the other) and physics at the mock's rate
(``bench.soak_parts``: the link and stick the service is handed). A ground station arms and
takes off; then the simulated pilot holds the stick centred, presses engage, and the service
waits for the vehicle to settle and starts offboard as it would in the field; the service's
flight log opens and the measured flight begins once the autopilot reports offboard. The pilot
then wanders and holds altitude. MAVSDK and sockets are left out: they cannot run on a
simulated clock (the fault scenarios cover them in real time).

Two clocks, and what runs on each:

- the simulated clock (``SimulatedClock``, advanced one control period per tick, so an hour
  takes minutes): the vehicle, the pilot, and the service itself (its ticks' times, the state
  machine and the engage settle, the link's ages, the worker's supervision, the
  ground-station texts). A tick takes no simulated time, so the log's ``tick_compute_ms``
  and ``lag_ms`` read 0;
- the wall clock: what the soak measures. The inference worker runs inline and stamps each
  job's submission and answer on ``CLOCK_MONOTONIC`` itself (``daemon.worker``), so the
  service's deadline judgement is the job's real compute time: a learner that slows down
  shows up as misses. Each tick's compute time is the real time of ``tick_once`` (the whole
  tick: stick, events, selection, setpoint, inference, log row); the inference's CPU time is
  thread time. The stall watchdog's thread watches real time too, but only the time spent
  inside the service's ticks (``TickClock``): the ticks come faster than real time and each
  one kicks it, so it stays quiet unless one tick holds the loop for ``control.stall_ms``;
  the soak's own work between ticks (the vehicle's physics, the reference probe, a bucket's
  census of live objects) is not the service's and does not count. A trip is said on stderr
  and shows in the figures (the state leaves ASSIST).

The soak reads none of the service's per-tick traces (``Stats.tick_start_s``, ``lag_ms`` and
``sent``: bounded buffers, up to ``Stats.trace_limit`` entries, that the latency benchmarks
read), so it keeps none: at about 320 bytes a tick in offboard they would be most of the RSS
slope, and that slope is here to find what is not bounded.

Measured: RSS over time (growth, and its slope per simulated hour after warm-up), deadline
misses per 10 000 ticks in consecutive buckets and their trend, the flight log's size on
disk against its rotation bound, and whether every tick's record was written (none lost).
Per bucket (``buckets``, see ``bench.soak_buckets``) also the learner's workload (front-model
receptive fields), the ASSIST share, and the box's load measured by a fixed reference workload,
so that a trend can be told apart as the soak's own or the machine's. Every figure comes from
the service's own flight-log rows (``Service.listeners``) and its worker. Prints one JSON
object on stdout; progress on stderr. ``soak(...)`` is the same run as a function.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bench import current_rss_mb, machine_info, print_result
from bench.soak_buckets import BucketMeter, ReferenceProbe

if TYPE_CHECKING:
    from daemon.app import Service
    from daemon.config import DaemonConfig

TARGET_RSS_GROWTH_MB_PER_HOUR = 5.0
#: A "flat" miss rate: the late half may exceed the early half by at most this (per 10 000 ticks)
#: plus 50 % (the box is shared, so some scheduling noise is expected).
FLAT_SLACK_PER_10K = 20.0
WARMUP_S = 60.0
#: The soak's own cost (inference CPU over the reference probe's) counts as flat while its late
#: half stays within 25 % of its early half.
OWN_COST_SLACK = 1.25
#: simulated seconds the pilot's engage may take, from the first tick (the settle wait, the
#: offboard start and the autopilot's 1 Hz heartbeat saying so)
ENGAGE_LIMIT_S = 30.0


#: `teleopd bench soak` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "long flight on a simulated clock: RSS, deadline misses, log size"


def configure(parser: argparse.ArgumentParser) -> None:
    """Options: simulated duration, config, log rotation, seed, output."""
    parser.add_argument(
        "--sim-seconds", type=float, default=3600.0, help="simulated flight time (s)"
    )
    parser.add_argument("--config", default=None, help="daemon config (default: configs/sim.yaml)")
    parser.add_argument(
        "--log-dir", default=None, help="flight-log directory (default: a temporary one)"
    )
    parser.add_argument(
        "--log-max-file-mb", type=float, default=1.0, help="rotate log parts past this size"
    )
    parser.add_argument(
        "--log-max-files", type=int, default=4, help="keep at most this many log parts"
    )
    parser.add_argument("--seed", type=int, default=0, help="pilot and engine seed")
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")


def _slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope dy/dx (0 for fewer than two points)."""
    n = len(xs)
    if n < 2:
        return 0.0
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    return 0.0 if sxx == 0 else sum((x - mx) * (y - my) for x, y in zip(xs, ys, strict=True)) / sxx


class Histogram:
    """Fixed-size histogram of microsecond durations (10 us bins up to 1 s), so percentiles of an
    hour of ticks cost no growing memory (the soak must not measure its own bookkeeping)."""

    BIN_US = 10.0
    BINS = 100_000

    def __init__(self) -> None:
        self.counts = [0] * (self.BINS + 1)
        self.n = 0

    def add(self, value_us: float) -> None:
        """Count one duration (beyond 1 s goes to the last bin)."""
        self.counts[min(self.BINS, max(0, int(value_us / self.BIN_US)))] += 1
        self.n += 1

    def percentile(self, q: float) -> float:
        """Upper edge of the bin holding the q-quantile (0 when empty)."""
        if not self.n:
            return 0.0
        target, seen = q * self.n, 0
        for i, c in enumerate(self.counts):
            seen += c
            if seen >= target and c:
                return (i + 1) * self.BIN_US
        return self.BINS * self.BIN_US


def _halves(values: list[Any]) -> dict[str, float]:
    """Mean of the early and the late half of ``values`` (None counts as missing), and late/early
    (1 when either half is empty or zero)."""
    xs = [float(v) for v in values if v is not None]
    half = len(xs) // 2
    early = sum(xs[:half]) / half if half else 0.0
    late = sum(xs[half:]) / (len(xs) - half) if len(xs) > half else 0.0
    ratio = late / early if early > 0 and half else 1.0
    return {"early": round(early, 3), "late": round(late, 3), "late_over_early": round(ratio, 3)}


def _trends(buckets: list[dict[str, Any]]) -> dict[str, float]:
    """Least-squares slope per bucket of the figures that tell a leak from load or workload."""
    xs = list(range(len(buckets)))
    series = {
        "infer_cpu_p50_us": [b["infer_cpu_us"]["p50"] for b in buckets],
        "probe_cpu_us": [b["probe_cpu_us"] for b in buckets],
        "infer_cpu_p50_over_probe": [b["infer_cpu_p50_over_probe"] or 0.0 for b in buckets],
        "front_rfs_mean": [b["front_rfs_mean"] for b in buckets],
        "tick_p50_us": [b["tick_us"]["p50"] for b in buckets],
        "gc_tracked_objects": [float(b["gc_tracked_objects"]) for b in buckets],
    }
    return {name: round(_slope(xs, ys), 4) for name, ys in series.items()}


class SoakMeters:
    """What the soak measures, in fixed-size histograms and a ``BucketMeter`` (the soak must not
    measure its own bookkeeping): each tick from its flight-log row and its wall compute time,
    each inference job's CPU time and each answer (told by ``MeteredWorker``), and the flight's
    extremes."""

    def __init__(self, deadline_s: float, probe: ReferenceProbe | None) -> None:
        self.bucket = BucketMeter(deadline_s * 1e6, probe)
        self.infer_hist, self.tick_hist, self.cpu_hist = Histogram(), Histogram(), Histogram()
        self.misses = self.offboard_ticks = 0
        self.alt_min_m, self.alt_max_m = math.inf, -math.inf

    def job_cpu(self, cpu_us: float) -> None:
        """The thread-CPU time of one inline inference job."""
        self.cpu_hist.add(cpu_us)
        self.bucket.inference(cpu_us)

    def answer(self, answer: Any) -> None:
        """One worker answer: its wall compute time and its record's model figures."""
        self.infer_hist.add(answer.compute_us)
        self.bucket.answer(answer.compute_us, answer.record)

    def tick(self, row: dict[str, Any], compute_us: float, submitted: bool, held: bool) -> None:
        """One tick: the service's flight-log row, the tick's wall time, whether the worker took
        it and whether the selector's hold kept its selection."""
        from daemon.statemachine import State

        miss = bool(row["deadline_miss"])
        self.misses += miss
        self.tick_hist.add(compute_us)
        assisting = row["state"] == State.OFFBOARD_ASSIST.value
        self.bucket.tick(miss, assisting, submitted, compute_us, held)
        self.offboard_ticks += row["flight_mode"] == "OFFBOARD"
        altitude_m = -row["veh_d_m"]
        self.alt_min_m = min(self.alt_min_m, altitude_m)
        self.alt_max_m = max(self.alt_max_m, altitude_m)


class SoakFlight:
    """``daemon.app.Service`` flown tick by tick against the simulated vehicle and pilot.

    ``take_off_and_engage`` has a ground station take off and the pilot engage; ``tick`` flies
    one measured tick of the service's own ``tick_once``; ``finish`` shuts the service down
    (hover, stop offboard, stop the worker, close the log) and returns what the flight did up
    to then. The clocks: the module docstring.
    """

    def __init__(self, cfg: DaemonConfig, seed: int, probe: bool) -> None:
        from bench.soak_parts import (
            MeteredWorker,
            SimulatedClock,
            SimulatedLink,
            SimulatedPilot,
            SimulatedVehicle,
            TickClock,
        )
        from lab.simpilot import SimulatedPilotStick

        # the pilot engages (the engage button, through the stick), not the service on its own
        self.cfg = dataclasses.replace(
            cfg, control=dataclasses.replace(cfg.control, auto_engage=False)
        )
        self.period_s = cfg.control.period_s
        self.clock = SimulatedClock()
        self.tick_clock = TickClock()
        self.vehicle = SimulatedVehicle(seed)
        self.link = SimulatedLink(self.vehicle, cfg.setpoints)
        self.pilot = SimulatedPilot(seed)
        self.stick = SimulatedPilotStick(self.pilot, lambda: self.link.telemetry)
        worker_cfg = dataclasses.replace(cfg.worker, mode="inline", seed=seed)
        self.worker = MeteredWorker(cfg.engine, worker_cfg, self.period_s)
        reference = ReferenceProbe(cfg.engine, seed) if probe else None
        self.meters = SoakMeters(cfg.control.deadline_ms / 1000.0, reference)
        self.service: Service | None = None
        self.row: dict[str, Any] = {}
        self.tick_number = 0  # the service's next tick
        self.first_tick = 0  # ... the measured flight's first
        self.t0_s = 0.0  # simulated time the service's first tick is scheduled from
        self.start_s = 0.0  # ... and the measured flight's start

    async def take_off_and_engage(self) -> None:
        """Start the worker (as `teleopd run` does, before the link), take off, engage as the
        pilot would; then start the service (its flight log opens) and the measurements."""
        from bench.soak_parts import take_off
        from daemon.app import Service

        self.worker.start()
        take_off(self.vehicle, self.clock, self.period_s, self.pilot.altitude_m)
        self.t0_s = self.clock.now_s
        self.service = Service(
            self.cfg, self.link, self.stick, clock=self.clock, worker=self.worker
        )
        self.service.listeners.append(self._keep_row)
        self.service.watchdog.clock = self.tick_clock  # (before its start)
        await self._engage()
        self.stick.fly_from(self.link.telemetry.state.pos_ned_m)
        self.link.start_counting()
        self.vehicle.start_counting()
        self.worker.meter = self.meters
        self.first_tick, self.start_s = self.tick_number, self.clock.now_s
        self.service.start()

    def _keep_row(self, row: dict[str, Any]) -> None:
        """The service's listener: its tick's flight-log row, read once the tick returns."""
        self.row = row

    async def _engage(self) -> None:
        """Tick the service with the stick centred; press engage once it is READY; on until the
        autopilot reports offboard (the service waits for the vehicle to settle first)."""
        from daemon.statemachine import State

        service, pressed = self.service, False
        limit = int(ENGAGE_LIMIT_S / self.period_s)
        while not service.offboard_confirmed:
            await self._step()
            if not pressed and service.sm.mode.state is State.READY:
                self.stick.press("engage")
                pressed = True
            if self.tick_number >= limit:
                raise RuntimeError(
                    f"the service did not engage in {ENGAGE_LIMIT_S:.0f} s (state "
                    f"{service.sm.mode.state.value}, autopilot {self.vehicle.flight_mode})"
                )

    async def _step(self) -> float:
        """One tick of the service one period on; returns its wall time (µs)."""
        tick = self.tick_number
        self.clock.now_s = self.t0_s + (tick + 1) * self.period_s
        self.link.flush()
        self.vehicle.advance(self.clock.now_s)
        with self.tick_clock.running():
            start = time.perf_counter()
            await self.service.tick_once(tick, self.clock.now_s, 0.0)
            compute_us = (time.perf_counter() - start) * 1e6
            await asyncio.sleep(0)  # its edge actions (start/stop offboard) run, as between slots
        self.tick_number += 1
        return compute_us

    async def tick(self) -> float:
        """Fly one measured tick; returns the simulated seconds since the measured start."""
        tick = self.tick_number
        compute_us = await self._step()
        worker = self.worker
        held = worker.handed_tick == tick and worker.handed_held
        self.meters.tick(self.row, compute_us, worker.taken_tick == tick, held)
        return self.clock.now_s - self.start_s

    async def finish(self, n_ticks: int) -> dict[str, Any]:
        """The flight's setpoint and vehicle figures up to now; then the service's shutdown."""
        figures = _flight_reports(self, n_ticks)
        await self.service.shutdown()
        trips = self.service.watchdog.trips
        if trips:
            print(
                f"soak: the stall watchdog tripped {trips} time(s): a tick held the loop for "
                f"{self.cfg.control.stall_ms:.0f} ms of real time",
                file=sys.stderr,
            )
        return figures


async def _fly(
    flight: SoakFlight, n_ticks: int, bucket: int, progress: bool
) -> tuple[list[float], list[float], float]:
    """Fly ``n_ticks``, sampling RSS every 500 ticks and closing a bucket every ``bucket``
    ticks; returns the RSS samples' simulated times and values, and the wall time."""
    rss_t, rss_mb = [], []
    meters = flight.meters
    wall0 = time.perf_counter()
    for tick in range(n_ticks):
        t = await flight.tick()
        if tick % 500 == 0:
            rss_t.append(t)
            rss_mb.append(current_rss_mb())
        if (tick + 1) % bucket == 0:
            row = meters.bucket.close(t, current_rss_mb(), flight.service.flightlog.part)
            if progress:
                print(f"soak bucket: {json.dumps(row)}", file=sys.stderr)
        if progress and tick % 5000 == 0 and tick:
            print(
                f"soak: {t:7.0f} s simulated, {time.perf_counter() - wall0:6.0f} s wall, "
                f"rss {rss_mb[-1]:.1f} MB, misses {meters.misses}",
                file=sys.stderr,
            )
    wall_s = time.perf_counter() - wall0
    rss_t.append(n_ticks * flight.period_s)
    rss_mb.append(current_rss_mb())
    return rss_t, rss_mb, wall_s


def _log_report(
    flight: SoakFlight, log_dir: str, n_ticks: int, max_file_mb: float, max_files: int
) -> dict[str, Any]:
    """What the log holds: every kept part readable, tick numbers contiguous up to the last
    tick, the bytes on disk within the rotation bound, and no record lost (the service's log
    opens with the measured flight: its ticks are ``first_tick`` on)."""
    from daemon.flightlog import read_flight_log

    log = flight.service.flightlog
    last_tick = flight.first_tick + n_ticks - 1
    kept = sorted(Path(log_dir).glob("flight-*.csv.gz"))
    ticks_seen: list[int] = []
    for path in kept:
        _, rows = read_flight_log(path)
        ticks_seen.extend(int(r["tick"]) for r in rows)
    contiguous = bool(ticks_seen) and ticks_seen == list(
        range(ticks_seen[0], ticks_seen[0] + len(ticks_seen))
    )
    bytes_on_disk = sum(p.stat().st_size for p in kept)
    block_bound = 1e6 * max_file_mb + 1e5  # a part may pass the limit by its last block
    return {
        "records": n_ticks,
        "rows_written": log.rows_written,
        "rows_dropped": log.rows_dropped,
        "lost_records": n_ticks - log.rows_written,
        "parts_created": log.part,
        "parts_kept": len(kept),
        "rows_in_kept_parts": len(ticks_seen),
        "kept_contiguous_to_last_tick": bool(contiguous and ticks_seen[-1] == last_tick),
        "bytes_on_disk": bytes_on_disk,
        "bound_bytes": int(max_files * block_bound),
        "bounded": bytes_on_disk <= max_files * block_bound and len(kept) <= max_files,
    }


def _rss_report(rss_t: list[float], rss_mb: list[float], sim_seconds: float) -> dict[str, Any]:
    """RSS at the start, after the warm-up and at the end; growth and slope after warm-up."""
    warm = [i for i, x in enumerate(rss_t) if x >= min(WARMUP_S, 0.25 * sim_seconds)]
    slope_mb_s = _slope([rss_t[i] for i in warm], [rss_mb[i] for i in warm])
    after = rss_mb[warm[0]] if warm else rss_mb[0]
    return {
        "start": round(rss_mb[0], 2),
        "after_warmup": round(after, 2),
        "end": round(rss_mb[-1], 2),
        "growth_after_warmup": round(rss_mb[-1] - after, 3),
        "growth_total": round(rss_mb[-1] - rss_mb[0], 3),
        "slope_per_sim_hour": round(slope_mb_s * 3600.0, 3),
    }


def _rate_reports(flight: SoakFlight, bucket: int) -> dict[str, Any]:
    """Deadline misses, inference wall and CPU time, and their load-free view, per bucket and
    early half against late half (a flat late half: the soak's cost does not grow)."""
    meters = flight.meters
    buckets = meters.bucket.buckets
    rates = [b["misses_per_10k"] for b in buckets]
    misses = _halves(rates)
    early, late = misses["early"], misses["late"]
    flat = late <= 1.5 * early + FLAT_SLACK_PER_10K
    # the same judgement on the inference's CPU time (thread time), which preemption does not
    # inflate (the box's speed does: the probe measures that)
    cpu_rates = [b["cpu_over_deadline_per_10k"] for b in buckets]
    cpu = _halves(cpu_rates)
    cpu_flat = cpu["late"] <= 1.5 * cpu["early"] + FLAT_SLACK_PER_10K
    # the load-free view: flat there while the raw figures rise means the box slowed, not the soak
    own = _halves([b["infer_cpu_p50_over_probe"] for b in buckets])
    box = _halves([b["probe_cpu_us"] for b in buckets])
    own_flat = own["late_over_early"] <= OWN_COST_SLACK
    infer, cpu_hist = meters.infer_hist, meters.cpu_hist
    return {
        "deadline_misses": {
            "total": meters.misses,
            "bucket_ticks": bucket,
            "per_10k_ticks": [round(r, 1) for r in rates],
            "early_half_per_10k": round(early, 1),
            "late_half_per_10k": round(late, 1),
            "trend_per_10k_per_bucket": round(_slope(list(range(len(rates))), rates), 2),
            "flat": flat,
        },
        "inference_us": {
            "p50": infer.percentile(0.5),
            "p99": infer.percentile(0.99),
            "p50_per_bucket": [b["infer_wall_us"]["p50"] for b in buckets],
        },
        "inference_cpu_us": {
            "p50": cpu_hist.percentile(0.5),
            "p99": cpu_hist.percentile(0.99),
            "p50_per_bucket": [b["infer_cpu_us"]["p50"] for b in buckets],
            "over_deadline_per_10k_ticks": cpu_rates,
            "flat": cpu_flat,
        },
        "load_free": {"infer_cpu_over_probe": own, "probe_cpu_us": box, "own_cost_flat": own_flat},
    }


def _flight_reports(flight: SoakFlight, n_ticks: int) -> dict[str, Any]:
    """The setpoints the service sent (every one it handed the link, judged against the
    envelope) and the mock received in the measured flight, and how the vehicle flew (its
    mode and arming as its telemetry says)."""
    vehicle, link, meters = flight.vehicle, flight.link, flight.meters
    return {
        "setpoints": {
            "sent": link.sent,
            "received_by_mock": vehicle.setpoints_received,
            "bad_setpoints": link.bad_setpoints,
            "max_gap_ms": round(1000.0 * vehicle.max_receipt_gap_s, 2),
        },
        "vehicle": {
            "offboard_fraction": round(meters.offboard_ticks / max(1, n_ticks), 4),
            "final_mode": vehicle.flight_mode,
            "armed": vehicle.armed,
            "altitude_m": {"min": round(meters.alt_min_m, 2), "max": round(meters.alt_max_m, 2)},
        },
    }


def _targets(result: dict[str, Any], sim_seconds: float) -> dict[str, Any]:
    """Each target and whether it was met."""
    log, hours = result["log"], sim_seconds / 3600.0
    growth = result["rss_mb"]["growth_after_warmup"]
    return {
        "rss_growth_mb_per_sim_hour": TARGET_RSS_GROWTH_MB_PER_HOUR,
        "rss_met": growth <= TARGET_RSS_GROWTH_MB_PER_HOUR * max(1.0, hours),
        "deadline_miss_rate_flat": result["deadline_misses"]["flat"],
        "cpu_over_deadline_rate_flat": result["inference_cpu_us"]["flat"],
        "own_cost_flat": result["load_free"]["own_cost_flat"],
        "no_lost_records": log["lost_records"] == 0 and log["rows_dropped"] == 0,
        "log_bounded": log["bounded"],
        "zero_bad_setpoints": result["setpoints"]["bad_setpoints"] == 0,
    }


async def _soak_flight(
    cfg: DaemonConfig, n_ticks: int, bucket: int, seed: int, probe: bool, progress: bool
) -> tuple[SoakFlight, list[float], list[float], float, dict[str, Any]]:
    """Take off, engage, fly ``n_ticks`` measured ticks and shut the service down; returns
    the flight, the RSS samples, the wall time and the flight's setpoint and vehicle figures."""
    flight = SoakFlight(cfg, seed, probe)
    try:
        await flight.take_off_and_engage()
        rss_t, rss_mb, wall_s = await _fly(flight, n_ticks, bucket, progress)
    finally:
        figures = await flight.finish(n_ticks) if flight.service is not None else {}
    return flight, rss_t, rss_mb, wall_s, figures


def soak(
    sim_seconds: float,
    config_path: str | None = None,
    log_dir: str | Path | None = None,
    log_max_file_mb: float = 1.0,
    log_max_files: int = 4,
    seed: int = 0,
    progress: bool = True,
    probe: bool = True,
) -> dict[str, Any]:
    """Fly ``sim_seconds`` on a simulated clock; return the measurements (the benchmark's JSON)."""
    from daemon.config import SIM_CONFIG_PATH, load_config

    cfg = load_config(config_path or SIM_CONFIG_PATH)
    with tempfile.TemporaryDirectory(prefix="teleopd-soak-") as tmp:
        log_cfg = dataclasses.replace(
            cfg.log,
            enabled=True,
            dir=str(log_dir or Path(tmp) / "logs"),
            max_file_mb=log_max_file_mb,
            max_files=log_max_files,
        )
        n_ticks = int(round(sim_seconds / cfg.control.period_s))
        bucket = max(1, min(10_000, n_ticks // 6))
        flight, rss_t, rss_mb, wall_s, figures = asyncio.run(
            _soak_flight(dataclasses.replace(cfg, log=log_cfg), n_ticks, bucket, seed, probe,
                         progress)
        )  # fmt: skip
        log = _log_report(flight, log_cfg.dir, n_ticks, log_max_file_mb, log_max_files)
        buckets = flight.meters.bucket.buckets
        result = {
            "benchmark": "soak",
            "sim_seconds": sim_seconds,
            "rate_hz": cfg.control.rate_hz,
            "ticks": n_ticks,
            "wall_s": round(wall_s, 2),
            "speedup": round(sim_seconds / wall_s, 2) if wall_s > 0 else None,
            "rss_mb": _rss_report(rss_t, rss_mb, sim_seconds),
            **_rate_reports(flight, bucket),
            "buckets": buckets,
            "trends_per_bucket": _trends(buckets),
            "tick_us": {
                "p50": flight.meters.tick_hist.percentile(0.5),
                "p99": flight.meters.tick_hist.percentile(0.99),
            },
            "log": log,
            **figures,
        }
        result["targets"] = _targets(result, sim_seconds)
        result["machine"] = machine_info()
    return result


def run(args: argparse.Namespace) -> int:
    """Run the soak and print its JSON; exit 1 if it could not fly, 2 for a bad option."""
    if not (args.sim_seconds > 0 and math.isfinite(args.sim_seconds)):
        print("teleopd bench soak: --sim-seconds must be a positive number", file=sys.stderr)
        return 2
    from daemon.config import ConfigError

    try:
        result = soak(
            args.sim_seconds,
            args.config,
            args.log_dir,
            args.log_max_file_mb,
            args.log_max_files,
            args.seed,
        )
    except ConfigError as exc:
        print(f"teleopd bench soak: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"teleopd bench soak: {exc}", file=sys.stderr)
        return 1
    print_result(result, compact=args.json)
    t = result["targets"]
    print(
        f"soak: {result['sim_seconds']:.0f} s simulated in {result['wall_s']:.0f} s; rss growth "
        f"{result['rss_mb']['growth_after_warmup']:.2f} MB; "
        f"misses {result['deadline_misses']['total']}; "
        f"targets {'met' if all(v for k, v in t.items() if isinstance(v, bool)) else 'NOT met'}",
        file=sys.stderr,
    )
    return 0
