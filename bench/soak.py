"""`teleopd bench soak --sim-seconds S --json`: simulated hours through the ticks and the mock.

The clock is simulated, so an hour takes minutes. Each tick runs the daemon's real parts in
the daemon's order (state machine, ``InferenceWorker`` inline with its deadline judgement,
``PreparedTracker``, ``control_step``, ``FlightLog`` with rotation) against the PX4 mock's
``Px4Autopilot`` core, with every message encoded to MAVLink bytes and parsed on the other
side (setpoints and commands one way, telemetry the other), and physics at the mock's rate.
A simulated pilot flies a wandering path and holds altitude. MAVSDK and sockets are left
out: they cannot run on a simulated clock (the fault scenarios cover them in real time).

Measured: RSS over time (growth, and its slope per simulated hour after warm-up), deadline
misses per 10 000 ticks in consecutive buckets (the inference compute time is real, so a
learner that slows down shows up) and their trend, the flight log's size on disk against
its rotation bound, and whether every tick's record was written (none lost). Per bucket
(``buckets``, see ``bench.soak_buckets``) also the learner's workload (front-model
receptive fields), the ASSIST share, and the box's load measured by a fixed reference workload,
so that a trend can be told apart as the soak's own or the machine's. Prints one JSON object
on stdout; progress on stderr. ``soak(...)`` is the same run as a function.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench import print_result
from bench.soak_buckets import BucketMeter, ReferenceProbe

TARGET_RSS_GROWTH_MB_PER_HOUR = 5.0
#: A "flat" miss rate: the late half may exceed the early half by at most this (per 10 000 ticks)
#: plus 50 % (the box is shared, so some scheduling noise is expected).
FLAT_SLACK_PER_10K = 20.0
WARMUP_S = 60.0
#: The soak's own cost (inference CPU over the reference probe's) counts as flat while its late
#: half stays within 25 % of its early half.
OWN_COST_SLACK = 1.25
GCS_SYSTEM, GCS_COMPONENT = 245, 190
IGNORE_ATTITUDE = 128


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


def _rss_mb() -> float:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError):
        return 0.0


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


class SimulatedVehicle:
    """The PX4 mock core on a simulated clock, reached only through encoded MAVLink bytes."""

    def __init__(self, seed: int) -> None:
        from pymavlink.dialects.v20 import ardupilotmega as mavlink

        from vehicle.mock.config import MockConfig
        from vehicle.mock.faults import FaultState
        from vehicle.mock.px4 import Px4Autopilot
        from vehicle.mock.record import SetpointRecord

        self.mavlink = mavlink
        self.config = MockConfig(
            autopilot="px4", url="udpout://127.0.0.1:9", ekf_ready_s=0.5, seed=seed
        )
        self.record = SetpointRecord(max_len=1000)
        self.now_s = 0.0
        self.core = Px4Autopilot(
            self.config, FaultState(self.config.faults, seed=seed), self.record, 0.0
        )
        self.gcs = mavlink.MAVLink(None, srcSystem=GCS_SYSTEM, srcComponent=GCS_COMPONENT)
        self.to_vehicle = mavlink.MAVLink(None, 0, 0)
        self.to_gcs = mavlink.MAVLink(None, 0, 0)
        self.to_vehicle.robust_parsing = self.to_gcs.robust_parsing = True
        self.physics_dt_s = 1.0 / self.config.physics_hz
        self._next_physics_s = 0.0
        self._next_heartbeat_s = 0.0
        self.attitude = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.position = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.flight_mode = "HOLD"
        self.setpoints_received = 0
        self.last_receipt_s: float | None = None
        self.max_receipt_gap_s = 0.0
        self.messages_in = 0

    def _deliver(self, msg: Any) -> None:
        for parsed in self.to_vehicle.parse_buffer(msg.pack(self.gcs)) or ():
            if parsed.get_type() == "BAD_DATA":
                continue
            if parsed.get_type() == "SET_ATTITUDE_TARGET":
                self.setpoints_received += 1
                if self.last_receipt_s is not None:
                    self.max_receipt_gap_s = max(
                        self.max_receipt_gap_s, self.now_s - self.last_receipt_s
                    )
                self.last_receipt_s = self.now_s
            self.core.handle(parsed, self.now_s)

    def command(self, command: int, *params: float) -> None:
        """COMMAND_LONG to the autopilot (seven params, missing ones 0)."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self._deliver(self.gcs.command_long_encode(1, 1, command, 0, *p))

    def send_setpoint(self, sp: Any) -> None:
        """SET_ATTITUDE_TARGET with body rates and thrust, as MAVSDK's set_attitude_rate does."""
        boot_ms = int(self.now_s * 1000) & 0xFFFFFFFF
        self._deliver(
            self.gcs.set_attitude_target_encode(
                boot_ms,
                1,
                1,
                IGNORE_ATTITUDE,
                [1.0, 0.0, 0.0, 0.0],
                sp.roll_rate_rad_s,
                sp.pitch_rate_rad_s,
                sp.yaw_rate_rad_s,
                sp.thrust,
            )
        )

    def set_mode(self, mode: str) -> None:
        """DO_SET_MODE with PX4's custom main/sub mode."""
        from vehicle.mock.px4 import PX4_MODES

        main, sub = PX4_MODES[mode]
        self.command(
            self.mavlink.MAV_CMD_DO_SET_MODE,
            self.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            main,
            sub,
        )

    def advance(self, to_s: float) -> None:
        """Run physics, streams and the GCS heartbeat up to ``to_s``; parse what came back."""
        while self._next_physics_s + self.physics_dt_s <= to_s + 1e-12:
            self._next_physics_s += self.physics_dt_s
            self.now_s = self._next_physics_s
            self.core.step(self.physics_dt_s, self.now_s)
        self.now_s = to_s
        if to_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = to_s + 1.0
            self._deliver(self.gcs.heartbeat_encode(6, 8, 0, 0, 4))
        self.core.emit_due(to_s)
        from vehicle.mock.px4 import _MODE_BY_NUMBERS

        for packet in self.core.outbox:
            for msg in self.to_gcs.parse_buffer(packet) or ():
                self.messages_in += 1
                kind = msg.get_type()
                if kind == "ATTITUDE":
                    self.attitude = (
                        msg.roll,
                        msg.pitch,
                        msg.yaw,
                        msg.rollspeed,
                        msg.pitchspeed,
                        msg.yawspeed,
                    )
                elif kind == "LOCAL_POSITION_NED":
                    self.position = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)
                elif kind == "HEARTBEAT":
                    main, sub = (msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF
                    self.flight_mode = _MODE_BY_NUMBERS.get(
                        (main, sub if main == 4 else 0), "UNKNOWN"
                    )
        self.core.outbox.clear()

    def state(self) -> Any:
        """The latest telemetry as a VehicleState (what the link would report)."""
        from vehicle.state import VehicleState

        r, p, y, pr, qr, yr = self.attitude
        n, e, d, vn, ve, vd = self.position
        return VehicleState.from_ned(
            roll_rad=r,
            pitch_rad=p,
            yaw_rad=y,
            roll_rate_rad_s=pr,
            pitch_rate_rad_s=qr,
            yaw_rate_rad_s=yr,
            vel_ned_m_s=(vn, ve, vd),
            pos_ned_m=(n, e, d),
            timestamp_s=self.now_s,
        )

    @property
    def altitude_m(self) -> float:
        """Height above home from telemetry (metres up)."""
        return -self.position[2]


class SimulatedPilot:
    """A pilot who wanders (smooth yaw and speed) and holds ``altitude_m`` with the climb axis."""

    def __init__(self, seed: int, altitude_m: float = 5.0) -> None:
        import numpy as np

        self.rng = np.random.default_rng(seed)
        self.altitude_m = altitude_m
        self.phases = self.rng.uniform(0, 2 * math.pi, size=4)
        self.tremor = 0.0

    def stick(self, t_s: float, altitude_m: float) -> tuple[float, float, float]:
        """(speed, yaw, climb) in stick units."""
        ph = self.phases
        self.tremor = 0.9 * self.tremor + 0.1 * float(self.rng.normal(0.0, 0.05))
        yaw = 0.6 * math.sin(0.21 * t_s + ph[0]) + 0.3 * math.sin(0.67 * t_s + ph[1]) + self.tremor
        speed = 0.5 + 0.4 * math.sin(0.05 * t_s + ph[2])
        climb = max(-1.0, min(1.0, 0.8 * (self.altitude_m - altitude_m)))
        return (speed, max(-1.0, min(1.0, yaw)), climb)


def _in_envelope(sp: Any, cfg: Any) -> bool:
    lo, hi = cfg.thrust_bounds
    return (
        sp.is_finite()
        and abs(sp.roll_rate_rad_s) <= cfg.max_roll_rate_rad_s
        and abs(sp.pitch_rate_rad_s) <= cfg.max_pitch_rate_rad_s
        and abs(sp.yaw_rate_rad_s) <= cfg.max_yaw_rate_rad_s
        and lo <= sp.thrust <= hi
    )


def _take_off(vehicle: SimulatedVehicle, period_s: float, altitude_m: float) -> float:
    """Arm, take off to ``altitude_m`` and wait for Hold; returns the simulated time."""
    mav = vehicle.mavlink
    t = 0.0
    while t < 1.0:  # estimator ready
        t += period_s
        vehicle.advance(t)
    vehicle.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    vehicle.command(
        mav.MAV_CMD_NAV_TAKEOFF,
        0,
        0,
        0,
        math.nan,
        math.nan,
        math.nan,
        altitude_m + vehicle.config.home_alt_m,
    )
    while not (
        vehicle.flight_mode == "HOLD" and abs(vehicle.altitude_m - altitude_m) < 0.3 and t > 3.0
    ):
        t += period_s
        vehicle.advance(t)
        if t > 60.0:
            raise RuntimeError(
                f"take-off did not reach {altitude_m} m (mode {vehicle.flight_mode})"
            )
    return t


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
    from daemon.control import PreparedTracker, control_step
    from daemon.flightlog import (
        ENGINE_PREFIX,
        FlightLog,
        read_flight_log,
        selection_columns,
        setpoint_columns,
    )
    from daemon.statemachine import Event, State, StateMachine
    from daemon.worker import InferenceWorker
    from intent.selector import Selector

    cfg = load_config(config_path or SIM_CONFIG_PATH)
    with tempfile.TemporaryDirectory(prefix="teleopd-soak-") as tmp:
        log_cfg = dataclasses.replace(
            cfg.log,
            enabled=True,
            dir=str(log_dir or Path(tmp) / "logs"),
            max_file_mb=log_max_file_mb,
            max_files=log_max_files,
        )
        worker_cfg = dataclasses.replace(cfg.worker, mode="inline", seed=seed)
        period_s = cfg.control.period_s
        deadline_s = cfg.control.deadline_ms / 1000.0
        n_ticks = int(round(sim_seconds / period_s))
        bucket = max(1, min(10_000, n_ticks // 6))

        vehicle = SimulatedVehicle(seed)
        pilot = SimulatedPilot(seed)
        selector = Selector(cfg.engine)
        worker = InferenceWorker(cfg.engine, worker_cfg, cfg.faults, period_s)
        worker.start()
        tracker = PreparedTracker(deadline_s)
        machine = StateMachine()
        t0 = _take_off(vehicle, period_s, pilot.altitude_m)
        machine.fire(Event.LINK_UP)
        machine.fire(Event.READY)

        # The engine's record columns come from one cold record (the daemon does the same).
        import numpy as np

        from intent.engine import IntentEngine

        cold = IntentEngine(cfg.engine, seed=seed)
        centred = np.zeros(3)
        flat = cold.observe_and_prepare(centred, cold.select(centred)).as_flat_dict()
        extra = [ENGINE_PREFIX + k for k in flat]
        del cold
        flightlog = FlightLog(log_cfg, extra_columns=extra, stamp="soak")

        rss_t, rss_mb = [], []
        infer_hist, tick_hist = Histogram(), Histogram()
        misses = 0
        cpu_hist = Histogram()
        meter = BucketMeter(deadline_s * 1e6, ReferenceProbe(cfg.engine, seed) if probe else None)
        bad_setpoints = sent = offboard_ticks = 0
        alt_min, alt_max = math.inf, -math.inf
        submitted_previous = False
        last_infer_us = 0.0
        wall0 = time.perf_counter()
        engaged = False
        loop_memory = None  # the setpoint loops keep their state from tick to tick (as the daemon)
        for tick in range(n_ticks):
            t = t0 + (tick + 1) * period_s
            vehicle.advance(t)
            start = time.perf_counter()
            for ev in worker.take_events():
                machine.fire(Event.WORKER_FAULT if ev == "worker_fault" else Event.WORKER_HEALTHY)
            for answer in worker.poll(time.monotonic(), deadline_s):
                tracker.offer(answer)
                last_infer_us = answer.compute_us
                infer_hist.add(answer.compute_us)
                meter.answer(answer.compute_us, answer.record)
            state = vehicle.state()
            stick = pilot.stick(t, vehicle.altitude_m)
            if not engaged:
                machine.fire(Event.ENGAGE)  # the pilot's button, with a usable stick
                engaged = True
            mode = machine.mode
            prepared, miss = (
                tracker.for_tick(tick, submitted_previous, worker.busy)
                if mode.assisted
                else (None, False)
            )
            misses += miss
            out = control_step(
                mode, stick, prepared, state, selector, cfg.setpoints, loop_memory, period_s
            )
            loop_memory = out.memory  # the speed/height integrals and the hover estimate
            if out.setpoint is not None:
                bad_setpoints += not _in_envelope(out.setpoint, cfg.setpoints)
                vehicle.send_setpoint(out.setpoint)
                sent += 1
                if tick == 0:
                    vehicle.set_mode(
                        "OFFBOARD"
                    )  # MAVSDK's start(): a setpoint first, then the mode
            cpu0 = time.thread_time()  # the inline worker computes inside submit
            submitted_previous = out.selection is not None and worker.submit(
                tick, out.raw, out.selection, time.monotonic()
            )
            cpu_us = (time.thread_time() - cpu0) * 1e6
            if submitted_previous:
                cpu_hist.add(cpu_us)
                meter.inference(cpu_us)
            tick_compute_us = (time.perf_counter() - start) * 1e6
            tick_hist.add(tick_compute_us)
            meter.tick(
                miss,
                mode.state == State.OFFBOARD_ASSIST,
                submitted_previous,
                tick_compute_us,
                out.selection is not None and out.selection.held,
            )
            sp = out.setpoint
            row = {
                "t_s": t,
                "tick": tick,
                "wall_time_s": time.time(),
                "lag_ms": 0.0,
                "tick_compute_ms": tick_compute_us / 1000.0,
                "state": mode.state.value,
                "assist_on": mode.assist,
                "assisted": out.assisted,
                "deadline_miss": miss,
                "worker_restarts": worker.restarts,
                "stick_connected": True,
                "stick_usable": True,
                "stick_speed": stick[0],
                "stick_yaw": stick[1],
                "stick_climb": stick[2],
                "sp_kind": out.kind,
                "infer_us": last_infer_us,
                "flight_mode": vehicle.flight_mode,
                "armed": vehicle.core.armed,
                "link_ok": True,
                "log_degraded": flightlog.degraded,
                "sp_events": "|".join(out.events),
                "veh_roll_rad": state.roll_rad,
                "veh_pitch_rad": state.pitch_rad,
                "veh_yaw_rad": state.yaw_rad,
                "veh_n_m": state.pos_ned_m[0],
                "veh_e_m": state.pos_ned_m[1],
                "veh_d_m": state.pos_ned_m[2],
            }
            if out.selection is not None:
                row.update(selection_columns(out.selection))
            if sp is not None:
                row.update(setpoint_columns(sp))
            flightlog.append(row)
            offboard_ticks += vehicle.flight_mode == "OFFBOARD"
            alt_min, alt_max = min(alt_min, vehicle.altitude_m), max(alt_max, vehicle.altitude_m)
            if tick % 500 == 0:
                rss_t.append(t - t0)
                rss_mb.append(_rss_mb())
            if (tick + 1) % bucket == 0:
                row = meter.close(t - t0, _rss_mb(), flightlog.part)
                if progress:
                    print(f"soak bucket: {json.dumps(row)}", file=sys.stderr)
            if progress and tick % 5000 == 0 and tick:
                print(
                    f"soak: {t - t0:7.0f} s simulated, {time.perf_counter() - wall0:6.0f} s wall, "
                    f"rss {rss_mb[-1]:.1f} MB, misses {misses}",
                    file=sys.stderr,
                )
        wall_s = time.perf_counter() - wall0
        rss_t.append(n_ticks * period_s)
        rss_mb.append(_rss_mb())
        worker.stop()
        flightlog.close()

        # What the log holds: every kept part readable, tick numbers contiguous up to the last tick.
        kept = sorted(Path(log_cfg.dir).glob("flight-*.csv.gz"))
        ticks_seen: list[int] = []
        for path in kept:
            _, rows = read_flight_log(path)
            ticks_seen.extend(int(r["tick"]) for r in rows)
        contiguous = (
            ticks_seen == list(range(ticks_seen[0], ticks_seen[0] + len(ticks_seen)))
            if ticks_seen
            else False
        )
        bytes_on_disk = sum(p.stat().st_size for p in kept)
        block_bound = 1e6 * log_max_file_mb + 1e5  # a part may pass the limit by its last block
        lost = n_ticks - flightlog.rows_written
        warm = [i for i, x in enumerate(rss_t) if x >= min(WARMUP_S, 0.25 * sim_seconds)]
        slope_mb_s = _slope([rss_t[i] for i in warm], [rss_mb[i] for i in warm])
        buckets = meter.buckets
        rates = [b["misses_per_10k"] for b in buckets]
        miss_halves = _halves(rates)
        early, late = miss_halves["early"], miss_halves["late"]
        flat = late <= 1.5 * early + FLAT_SLACK_PER_10K
        # The same judgement on the inference's CPU time (thread time), which preemption does
        # not inflate (the box's speed does: the probe below measures that)
        cpu_rates = [b["cpu_over_deadline_per_10k"] for b in buckets]
        cpu_halves = _halves(cpu_rates)
        cpu_flat = cpu_halves["late"] <= 1.5 * cpu_halves["early"] + FLAT_SLACK_PER_10K
        # The load-free view: the inference's CPU over the fixed probe's, late half vs early half.
        # Flat there while the raw figures rise means the box slowed, not the soak.
        own = _halves([b["infer_cpu_p50_over_probe"] for b in buckets])
        box = _halves([b["probe_cpu_us"] for b in buckets])
        own_flat = own["late_over_early"] <= OWN_COST_SLACK
        growth = rss_mb[-1] - rss_mb[warm[0]] if warm else rss_mb[-1] - rss_mb[0]
        hours = sim_seconds / 3600.0
        result = {
            "benchmark": "soak",
            "sim_seconds": sim_seconds,
            "rate_hz": cfg.control.rate_hz,
            "ticks": n_ticks,
            "wall_s": round(wall_s, 2),
            "speedup": round(sim_seconds / wall_s, 2) if wall_s > 0 else None,
            "rss_mb": {
                "start": round(rss_mb[0], 2),
                "after_warmup": round(rss_mb[warm[0]] if warm else rss_mb[0], 2),
                "end": round(rss_mb[-1], 2),
                "growth_after_warmup": round(growth, 3),
                "growth_total": round(rss_mb[-1] - rss_mb[0], 3),
                "slope_per_sim_hour": round(slope_mb_s * 3600.0, 3),
            },
            "deadline_misses": {
                "total": misses,
                "bucket_ticks": bucket,
                "per_10k_ticks": [round(r, 1) for r in rates],
                "early_half_per_10k": round(early, 1),
                "late_half_per_10k": round(late, 1),
                "trend_per_10k_per_bucket": round(_slope(list(range(len(rates))), rates), 2),
                "flat": flat,
            },
            "inference_us": {
                "p50": infer_hist.percentile(0.5),
                "p99": infer_hist.percentile(0.99),
                "p50_per_bucket": [b["infer_wall_us"]["p50"] for b in buckets],
            },
            "inference_cpu_us": {
                "p50": cpu_hist.percentile(0.5),
                "p99": cpu_hist.percentile(0.99),
                "p50_per_bucket": [b["infer_cpu_us"]["p50"] for b in buckets],
                "over_deadline_per_10k_ticks": cpu_rates,
                "flat": cpu_flat,
            },
            "load_free": {
                "infer_cpu_over_probe": own,
                "probe_cpu_us": box,
                "own_cost_flat": own_flat,
            },
            "buckets": buckets,
            "trends_per_bucket": _trends(buckets),
            "tick_us": {
                "p50": tick_hist.percentile(0.5),
                "p99": tick_hist.percentile(0.99),
            },
            "log": {
                "records": n_ticks,
                "rows_written": flightlog.rows_written,
                "rows_dropped": flightlog.rows_dropped,
                "lost_records": lost,
                "parts_created": flightlog.part,
                "parts_kept": len(kept),
                "rows_in_kept_parts": len(ticks_seen),
                "kept_contiguous_to_last_tick": bool(
                    contiguous and ticks_seen and ticks_seen[-1] == n_ticks - 1
                ),
                "bytes_on_disk": bytes_on_disk,
                "bound_bytes": int(log_max_files * block_bound),
                "bounded": bytes_on_disk <= log_max_files * block_bound
                and len(kept) <= log_max_files,
            },
            "setpoints": {
                "sent": sent,
                "received_by_mock": vehicle.setpoints_received,
                "bad_setpoints": bad_setpoints,
                "max_gap_ms": round(1000.0 * vehicle.max_receipt_gap_s, 2),
            },
            "vehicle": {
                "offboard_fraction": round(offboard_ticks / max(1, n_ticks), 4),
                "final_mode": vehicle.flight_mode,
                "armed": bool(vehicle.core.armed),
                "altitude_m": {"min": round(alt_min, 2), "max": round(alt_max, 2)},
            },
            "targets": {
                "rss_growth_mb_per_sim_hour": TARGET_RSS_GROWTH_MB_PER_HOUR,
                "rss_met": growth <= TARGET_RSS_GROWTH_MB_PER_HOUR * max(1.0, hours),
                "deadline_miss_rate_flat": flat,
                "cpu_over_deadline_rate_flat": cpu_flat,
                "own_cost_flat": own_flat,
                "no_lost_records": lost == 0 and flightlog.rows_dropped == 0,
                "log_bounded": bytes_on_disk <= log_max_files * block_bound
                and len(kept) <= log_max_files,
                "zero_bad_setpoints": bad_setpoints == 0,
            },
            "machine": {
                "platform": platform.platform(),
                "machine": platform.machine(),
                "cpu_count": os.cpu_count(),
                "python": platform.python_version(),
            },
        }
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
