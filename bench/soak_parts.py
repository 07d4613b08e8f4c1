"""The parts the soak hands ``daemon.app.Service``: a vehicle and its link, a pilot, the clocks,
and a metered worker. The vehicle, the link, the pilot and the service run on the simulated
clock; the worker's judgement and measurements, and the stall watchdog, on real time.

``SimulatedVehicle`` is the PX4 mock's ``Px4Autopilot`` core reached only through encoded
MAVLink bytes (setpoints and commands one way, telemetry the other), its physics stepped at
the mock's rate up to the time the soak gives it. ``SimulatedLink`` offers the service the
calls of ``vehicle.link.VehicleLink`` it makes (telemetry, ``send``, start / stop / release
offboard, the stall watchdog's emergency stop, ground-station texts) over that vehicle, as
MAVSDK would put them on the wire; MAVSDK itself and sockets are left out: they cannot run on
a simulated clock (the fault scenarios cover them in real time). ``SimulatedPilot`` wanders
(smooth yaw and speed) and holds an altitude; ``lab.simpilot.SimulatedPilotStick`` makes it a
stick source. ``SimulatedClock`` is the one clock of the vehicle, the pilot and the service;
``TickClock`` the stall watchdog's (real time inside the service's ticks). ``MeteredWorker``
is the service's inference worker in inline mode, telling the soak what it measures of each
job on the wall clock.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any, Protocol

import numpy as np

from daemon.worker import Answer, InferenceWorker
from intent.context import VehicleContext
from lab.faultrig import in_envelope
from vehicle.flight_modes import (
    IN_AIR_STATES,
    heartbeat_armed,
    heartbeat_mode,
    landed_state_name,
)
from vehicle.link import LinkTelemetry
from vehicle.setpoints import RateSetpoint, SetpointConfig
from vehicle.severity import STATUS_TEXT_SEVERITIES
from vehicle.state import VehicleState

GCS_SYSTEM, GCS_COMPONENT = 245, 190
IGNORE_ATTITUDE = 128


class SimulatedClock:
    """Seconds of simulated time, advanced by the soak only (called like ``time.monotonic``)."""

    def __init__(self, now_s: float = 0.0) -> None:
        self.now_s = now_s

    def __call__(self) -> float:
        return self.now_s


class TickClock:
    """Real seconds spent inside the service's ticks: the stall watchdog's clock in the soak.

    The watchdog thread judges the loop on real time, and the soak's loop does more than the
    service's between two ticks (the vehicle's physics, the reference probe, a bucket's census
    of live objects: a gc pass that took up to 130 ms of the 200 ms stall limit on a busy
    box). On this clock only the service's own ticks take time, so the watchdog still trips on
    a tick that holds the loop for ``control.stall_ms``, never on the soak's bookkeeping.
    """

    def __init__(self) -> None:
        self._spent_s = 0.0
        self._entered_s: float | None = None

    def __call__(self) -> float:
        entered_s = self._entered_s
        inside_s = time.monotonic() - entered_s if entered_s is not None else 0.0
        return self._spent_s + inside_s

    @contextlib.contextmanager
    def running(self) -> Iterator[None]:
        """The clock runs for the body's duration (one tick of the service)."""
        self._entered_s = time.monotonic()
        try:
            yield
        finally:
            self._spent_s += time.monotonic() - self._entered_s
            self._entered_s = None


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
        self.flight_mode = "UNKNOWN"
        self.armed = False
        self.landed_state = "UNKNOWN"
        self.last_message_s = -math.inf
        self.last_heartbeat_s = -math.inf
        self.messages_in = 0
        self.start_counting()

    def start_counting(self) -> None:
        """Count the setpoints received, and the longest gap between them, from now on."""
        self.setpoints_received = 0
        self.last_receipt_s: float | None = None
        self.max_receipt_gap_s = 0.0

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

    def send_setpoint(self, sp: RateSetpoint) -> None:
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

    def send_text(self, severity: str, text: str) -> None:
        """STATUSTEXT to the autopilot (``severity``: a name of ``STATUS_TEXT_SEVERITIES``)."""
        mav_severity = len(STATUS_TEXT_SEVERITIES) - 1 - STATUS_TEXT_SEVERITIES.index(severity)
        self._deliver(self.gcs.statustext_encode(mav_severity, text.encode()[:50]))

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
        for packet in self.core.outbox:
            for msg in self.to_gcs.parse_buffer(packet) or ():
                self._receive(msg)
        self.core.outbox.clear()

    def _receive(self, msg: Any) -> None:
        """One message from the autopilot into the telemetry the link reports."""
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self.messages_in += 1
        self.last_message_s = self.now_s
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
            self.last_heartbeat_s = self.now_s
            self.armed = heartbeat_armed(msg.base_mode)
            mode = heartbeat_mode(msg.autopilot, msg.base_mode, msg.custom_mode)
            self.flight_mode = mode if mode is not None else self.flight_mode
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = landed_state_name(msg.landed_state)

    def state(self) -> VehicleState:
        """The latest telemetry as a VehicleState (what the link would report)."""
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


class SimulatedLink:
    """The calls of ``vehicle.link.VehicleLink`` that ``daemon.app.Service`` makes, over a
    ``SimulatedVehicle``: what MAVSDK would put on the wire, encoded to MAVLink bytes.

    Every setpoint handed over is judged against the envelope (``bad_setpoints``). The stall
    watchdog calls ``emergency_stop`` and ``send_status_text`` from its own thread: those are
    queued (as MAVSDK's thread-safe calls queue) and go out on the soak's thread, the one that
    made the link, at the next ``flush``.
    """

    def __init__(self, vehicle: SimulatedVehicle, setpoint_cfg: SetpointConfig) -> None:
        self.vehicle = vehicle
        self.setpoint_cfg = setpoint_cfg
        self.emergency_stops = 0
        self._telemetry: tuple[tuple[int, float], LinkTelemetry] | None = None
        #: what another thread handed over, each to be done on the soak's thread at ``flush``
        self._queued: list[Callable[[], None]] = []
        self._queue_lock = threading.Lock()
        self._owner_thread = threading.get_ident()
        self.start_counting()

    def start_counting(self) -> None:
        """Count the setpoints sent, and those outside the envelope, from now on."""
        self.sent = 0
        self.bad_setpoints = 0

    @property
    def telemetry(self) -> LinkTelemetry:
        """The latest telemetry as one snapshot, aged on the simulated clock (rebuilt only when
        the vehicle has moved on, as the link rebuilds its state only on a new message)."""
        v = self.vehicle
        key = (v.messages_in, v.now_s)
        if self._telemetry is None or self._telemetry[0] != key:
            self._telemetry = (key, self._snapshot())
        return self._telemetry[1]

    def _snapshot(self) -> LinkTelemetry:
        v = self.vehicle
        return LinkTelemetry(
            state=v.state(),
            flight_mode=v.flight_mode,
            armed=v.armed,
            in_air=v.landed_state in IN_AIR_STATES,
            landed_state=v.landed_state,
            connected=math.isfinite(v.last_heartbeat_s),
            heartbeat_age_s=v.now_s - v.last_heartbeat_s,
            message_age_s=v.now_s - v.last_message_s,
            relative_altitude_m=v.altitude_m,
            health_ok=True,
            armable=True,
        )

    def _put(self, setpoint: RateSetpoint) -> None:
        self.bad_setpoints += not in_envelope(setpoint, self.setpoint_cfg)
        self.sent += 1
        self.vehicle.send_setpoint(setpoint)

    async def send(self, setpoint: RateSetpoint) -> None:
        """One attitude-rate setpoint to the autopilot."""
        self._put(setpoint)

    async def start_offboard(self, initial: RateSetpoint) -> None:
        """``initial`` first (PX4 refuses offboard without a recent setpoint), then OFFBOARD."""
        self._put(initial)
        self.vehicle.set_mode("OFFBOARD")

    async def stop_offboard(self) -> None:
        """Leave offboard: PX4 goes to Hold."""
        self.vehicle.set_mode("HOLD")

    def release_offboard(self) -> bool:
        """Nothing re-sends our setpoints here (MAVSDK's 20 Hz stream is left out): done."""
        return True

    def emergency_stop(self, hover: RateSetpoint) -> float:
        """From the stall watchdog's thread: hover, then Hold, queued for the soak's thread."""
        with self._queue_lock:
            self._queued.append(lambda: self._hover_then_hold(hover))
            self.emergency_stops += 1
        return self.vehicle.now_s

    def _hover_then_hold(self, hover: RateSetpoint) -> None:
        """The emergency stop on the wire: the hover setpoint, then Hold."""
        self._put(hover)
        self.vehicle.set_mode("HOLD")

    def flush(self) -> None:
        """Put what another thread queued (an emergency stop, a text) on the wire, on the
        soak's thread."""
        with self._queue_lock:
            queued, self._queued = self._queued, []
        for action in queued:
            action()

    def send_status_text(self, severity: str, text: str) -> None:
        """A STATUSTEXT for the ground station (the mock records the texts it gets)."""
        if threading.get_ident() == self._owner_thread:
            self.vehicle.send_text(severity, text)
            return
        with self._queue_lock:
            self._queued.append(lambda: self.vehicle.send_text(severity, text))


class SimulatedPilot:
    """A pilot who wanders (smooth yaw and speed) and holds ``altitude_m`` with the climb axis.

    The pilot model of ``lab.simpilot.SimulatedPilotStick``: ``stick(state, t_s)`` from the
    telemetry's state and the seconds since it started flying, ``reset()`` at that start.
    """

    def __init__(self, seed: int, altitude_m: float = 5.0) -> None:
        self.rng = np.random.default_rng(seed)
        self.altitude_m = altitude_m
        self.phases = self.rng.uniform(0, 2 * math.pi, size=4)
        self.tremor = 0.0

    def reset(self) -> None:
        """A new flight: the hand's tremor starts still (the path's phases are the seed's)."""
        self.tremor = 0.0

    def stick(self, state: VehicleState, t_s: float) -> tuple[float, float, float]:
        """(speed, yaw, climb) in stick units."""
        ph = self.phases
        self.tremor = 0.9 * self.tremor + 0.1 * float(self.rng.normal(0.0, 0.05))
        yaw = 0.6 * math.sin(0.21 * t_s + ph[0]) + 0.3 * math.sin(0.67 * t_s + ph[1]) + self.tremor
        speed = 0.5 + 0.4 * math.sin(0.05 * t_s + ph[2])
        altitude_m = -float(state.pos_ned_m[2])
        climb = max(-1.0, min(1.0, 0.8 * (self.altitude_m - altitude_m)))
        return (speed, max(-1.0, min(1.0, yaw)), climb)


def take_off(
    vehicle: SimulatedVehicle, clock: SimulatedClock, period_s: float, altitude_m: float
) -> None:
    """Arm, take off to ``altitude_m`` and wait for Hold, as a ground station would, advancing
    ``clock`` and the vehicle one ``period_s`` at a time."""
    mav = vehicle.mavlink

    def step() -> None:
        clock.now_s += period_s
        vehicle.advance(clock.now_s)

    while clock.now_s < 1.0:  # estimator ready
        step()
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
        vehicle.flight_mode == "HOLD"
        and abs(vehicle.altitude_m - altitude_m) < 0.3
        and clock.now_s > 3.0
    ):
        step()
        if clock.now_s > 60.0:
            raise RuntimeError(
                f"take-off did not reach {altitude_m} m (mode {vehicle.flight_mode})"
            )


class JobMeter(Protocol):
    """What ``MeteredWorker`` tells: each job's CPU time, each answer."""

    def job_cpu(self, cpu_us: float) -> None:
        """The thread-CPU microseconds one inline job took."""

    def answer(self, answer: Answer) -> None:
        """One answer the service collected."""


class MeteredWorker(InferenceWorker):
    """The service's inference worker in inline mode, with what the soak measures of it.

    Inline, a job is computed inside ``submit`` and judged on the wall clock (see
    ``daemon.worker``), so its thread-CPU time is taken around the call; the answers the
    service collects in ``poll`` go to ``meter`` too (their wall compute time and record).
    ``handed_tick`` / ``handed_held``: the last tick handed over and whether its selection was
    held by the selector's hold rule; ``taken_tick``: the last one the worker took.
    """

    def __init__(self, engine_cfg: Any, cfg: Any, period_s: float) -> None:
        if cfg.mode != "inline":
            raise ValueError(f"worker.mode must be 'inline' for the soak, got {cfg.mode!r}")
        super().__init__(engine_cfg, cfg, period_s)
        #: where the measurements go; None until the measured flight starts
        self.meter: JobMeter | None = None
        self.handed_tick = self.taken_tick = -1
        self.handed_held = False

    def submit(
        self,
        tick: int,
        raw: np.ndarray,
        selection: Any,
        now_s: float,
        context: VehicleContext | None = None,
    ) -> bool:
        """``InferenceWorker.submit``, timed in thread-CPU when the worker takes the job."""
        self.handed_tick, self.handed_held = tick, bool(selection.held)
        cpu0_s = time.thread_time()
        taken = super().submit(tick, raw, selection, now_s, context)
        if taken:
            self.taken_tick = tick
            if self.meter is not None:
                self.meter.job_cpu((time.thread_time() - cpu0_s) * 1e6)
        return taken

    def poll(self, now_s: float, deadline_s: float) -> list[Answer]:
        """``InferenceWorker.poll``; the answers go to ``meter`` as well."""
        answers = super().poll(now_s, deadline_s)
        if self.meter is not None:
            for answer in answers:
                self.meter.answer(answer)
        return answers
