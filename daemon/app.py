"""The teleopd service: startup, a fixed-rate control loop, shutdown, supervised by an asyncio
TaskGroup.

``Service(cfg, link, stick).run(stop)`` owns one flight: it starts the inference
worker, the flight log and the stall watchdog (``start``), then ticks (``tick_once``) at
``control.rate_hz`` on its clock until ``stop``, then shuts down (``shutdown``); a caller that
keeps its own schedule runs those three phases itself (`teleopd bench soak`, on a simulated
clock). One tick:

    stick.poll -> state-machine events -> worker answers -> control_step (select over the
    prepared set or raw) -> link.send -> worker.submit -> flight-log row -> watchdog kick

Edge actions (start/stop offboard, arm) run as their own tasks so that the setpoint
stream never waits for an autopilot acknowledgement. A "release" (link lost, autopilot
rebooted, autopilot or pilot left offboard, stall watchdog acted) also ends MAVSDK's own
20 Hz re-sending of the last setpoint (``link.release_offboard``, commanding no mode), as
soon as no start/stop or stall action is inside MAVSDK's offboard plugin.
``stop`` is an ``asyncio.Event`` set by SIGTERM/SIGINT (``install_signal_handlers``; a
second SIGINT exits at once with 130). Shutdown commands hover, stops offboard, flushes
and fsyncs the log within ``SHUTDOWN_BUDGET_S``. ``stats`` holds the counters the CLI
summary and the benchmark read.

The stick source is anything with ``poll(now_s) -> StickSample`` and ``close()``
(``daemon.joystick.JoystickReader``, or the simulated pilot of ``teleopd sim``); the link
is a ``vehicle.link.VehicleLink`` (connected by the caller or by ``run``), or anything with the
calls of it the service makes (the soak's, over the mock autopilot's core on a simulated
clock).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import math
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from daemon.config import DaemonConfig
from daemon.control import (
    KIND_NONE,
    PreparedTracker,
    control_step,
    prepared_for_tick,
    submit_flown_tick,
)
from daemon.engage import EngageSettle
from daemon.flightlog import (
    ENGINE_PREFIX,
    FlightLog,
    selection_columns,
    setpoint_columns,
    truth_columns,
)
from daemon.gcstext import GcsAnnouncer
from daemon.joystick import StickSample
from daemon.livestatus import LiveStatus
from daemon.ratekeeper import RateKeeper
from daemon.realtime import RealtimeResult, raise_other_threads, request_realtime
from daemon.sdnotify import SdNotifier
from daemon.statemachine import Event, State, StateMachine
from daemon.tickprofile import NULL_PROFILE
from daemon.watchdog import StallWatchdog
from daemon.worker import InferenceWorker
from vehicle.link import VehicleError
from vehicle.setpoints import RateSetpoint, hover_setpoint

log = logging.getLogger("teleopd")

SHUTDOWN_BUDGET_S = 1.5
OFFBOARD_MODES = frozenset({"OFFBOARD", "GUIDED", "GUIDED_NOGPS"})
# The autopilot must report offboard this soon after the start. PX4 heartbeats come at 1 Hz, so
# 3 s still confirms when two in a row are lost (a 20 % lossy link: 0.8 % of starts, 4 % at 2 s).
OFFBOARD_CONFIRM_S = 3.0
OFFBOARD_LEFT_S = 0.25  # ... and a different mode for this long means it left offboard


@dataclass
class Stats:
    """Counters and per-tick traces for the summary line, the sim summary and the benchmark."""

    ticks: int = 0
    setpoints_sent: int = 0
    send_errors: int = 0
    deadline_misses: int = 0
    assisted_ticks: int = 0
    pilot_ticks: int = 0
    hover_ticks: int = 0
    lagging_ticks: int = 0
    watchdog_trips: int = 0
    tick_errors: int = 0
    reengagements: int = 0
    input_losses: int = 0  # the stick lost in offboard (hover)
    input_loss_exits: int = 0  # ... for control.input_loss_s: offboard stopped
    #: engage presses held for a settled vehicle, and how many of those were refused at last
    engage_waits: int = 0
    engage_refusals: int = 0
    #: seconds the last served press waited for the vehicle to settle
    engage_wait_s: float = 0.0
    gcs_texts: int = 0
    log_degraded: bool = False
    realtime: str = "off"  # what the kernel granted for control.realtime_priority
    state: str = State.DISCONNECTED.value
    #: per-tick timing traces (tick starts, lags, the setpoints sent with their times) for the
    #: latency and jitter benchmarks, up to ``trace_limit`` entries each. Off (0) unless a caller
    #: that reads them raises it: a service in the field reads none, and at about 270 bytes a
    #: tick they would hold some 136 MB after a few hours at 50 Hz.
    tick_start_s: list[float] = field(default_factory=list)
    lag_ms: list[float] = field(default_factory=list)
    sent: list[tuple[float, tuple[float, float, float, float]]] = field(default_factory=list)
    trace_limit: int = 0

    def trace(self, start_s: float, lag_s: float) -> None:
        """Keep the bounded per-tick timing traces (none while ``trace_limit`` is 0)."""
        if len(self.tick_start_s) < self.trace_limit:
            self.tick_start_s.append(start_s)
            self.lag_ms.append(lag_s * 1e3)


def engine_columns(engine_cfg: Any) -> list[str]:
    """The flight-log columns of the engine's TickRecord (probed once on a fresh engine)."""
    from intent.engine import IntentEngine

    # on the numpy LWPR backend: the columns do not depend on it, and the control process then
    # never loads (or, on a cold cache, compiles) the kernels, which the worker does
    if getattr(engine_cfg, "lwpr_backend", "numpy") != "numpy":
        engine_cfg = dataclasses.replace(engine_cfg, lwpr_backend="numpy")
    engine = IntentEngine(engine_cfg, seed=0)
    zero = np.zeros(3)
    record = engine.observe_and_prepare(zero, engine.select(zero))
    return [ENGINE_PREFIX + k for k in record.as_flat_dict(compute_us=0.0)]


class Service:
    """One flight of the daemon; see the module docstring."""

    def __init__(
        self,
        cfg: DaemonConfig,
        link: Any,
        stick: Any,
        *,
        notifier: SdNotifier | None = None,
        clock: Callable[[], float] = time.monotonic,
        status_dir: str | None = None,
        worker: InferenceWorker | None = None,
        faults: Any = None,
    ) -> None:
        from intent.selector import Selector

        self.cfg = cfg
        #: the lab's fault plan (``lab.faultplan.FaultPlan``), handed in by the lab's runners
        #: only; None in the field
        self.faults = faults
        self.link = link
        self.stick = stick
        self.notifier = notifier or SdNotifier(None)
        self.clock = clock
        self.sm = StateMachine()
        self.stats = Stats()
        self.selector = Selector(cfg.engine)
        self.hover = hover_setpoint(cfg.setpoints)
        self.loop_memory: Any = None  # the setpoint loops' memory (integrals, hover estimate)
        period = cfg.control.period_s
        self.deadline_s = cfg.control.deadline_ms / 1000.0
        # (a worker may come already started: `teleopd run` starts it while the link connects)
        self.worker = worker or InferenceWorker(cfg.engine, cfg.worker, period, faults=faults)
        self.tracker = PreparedTracker(self.deadline_s)
        self.flightlog: FlightLog | None = None
        self.watchdog = StallWatchdog(cfg.control.stall_ms / 1000.0, self._on_stall)
        self.t0_s = clock()
        self.realtime = RealtimeResult(requested=0, granted=False)
        self._submitted_tick = -10
        self._answer_us = 0.0
        self._input_lost_since: float | None = None
        self._offboard_started = False
        self._offboard_confirmed = False
        self._other_mode_since: float | None = None
        self._offboard_started_s = 0.0
        self._auto_engaged = False
        self.settle = EngageSettle(cfg.control)
        self._actions: set[asyncio.Task] = set()
        self._edge_busy = 0  # a start/stop offboard is in flight: MAVSDK holds its offboard lock
        self._tick_events: list[str] = []
        self._last_watchdog_feed = 0.0
        self.listeners: list[Callable[[dict[str, Any]], None]] = []
        #: per-part CPU of the tick (``daemon.tickprofile``; `bench daemon --profile` sets one)
        self.profile: Any = NULL_PROFILE
        self.stall_hover_sent_s: float | None = None
        self.stall_stopped_s: float | None = None
        self._stall_lock = threading.Lock()  # held while the watchdog thread is inside MAVSDK
        self._release_pending = False
        self.releases = 0  # MAVSDK setpoint streams ended by a release
        self.gcs = GcsAnnouncer.from_config(cfg.gcs)
        self._stall_texts_sent = 0  # by the watchdog thread (the loop was stuck)...
        self._stall_texts_logged = 0  # ...and named in the flight log
        self.live_status: LiveStatus | None = None
        if status_dir is not None:  # `teleopd status` reads it (daemon/livestatus.py)
            self.live_status = LiveStatus(status_dir, cfg.control.rate_hz, self._log_file)
            self.listeners.append(self.live_status.listener)

    def _log_file(self) -> str | None:
        """The flight-log part being written (for the live status)."""
        paths = self.flightlog.paths if self.flightlog is not None else []
        return str(paths[-1]) if paths else None

    @property
    def offboard_confirmed(self) -> bool:
        """Whether the autopilot's telemetry has shown offboard since our last start."""
        return self._offboard_started and self._offboard_confirmed

    # ------------------------------------------------------------ edges
    def _on_stall(self, silent_s: float) -> None:
        """Runs on the watchdog thread: hover, then stop offboard, without the (stalled) event loop,
        so the autopilot's own failsafe (Hold) takes over even while the loop is blocked."""
        with self._stall_lock:
            # the text first: ~30 us, while the stop below waits for the autopilot's answer
            self._send_stall_text()
            try:
                self.stall_hover_sent_s = self.link.emergency_stop(self.hover)
            except VehicleError as exc:
                log.error("stall: %s", exc.reason)
                return
            self.stall_stopped_s = self.clock()

    def _send_stall_text(self) -> None:
        """From the watchdog thread: tell the ground station now (the loop, which sends the other
        texts, is the one that is stuck). MAVSDK's C call is thread-safe and only queues."""
        text = self.gcs.stall_text()
        if text is None:
            return
        try:
            self.link.send_status_text(text.severity, text.text)
        except Exception as exc:
            log.warning("stall: ground-station text failed: %s", exc)
            return
        self.stats.gcs_texts += 1  # the loop is stuck: nobody else counts now
        self._stall_texts_sent += 1  # only this thread writes it; the tick logs the difference

    def _spawn(self, coro: Any) -> None:
        task = asyncio.get_running_loop().create_task(coro)
        self._actions.add(task)
        task.add_done_callback(self._actions.discard)

    async def _release_stream(self) -> None:
        """End MAVSDK's re-sending of our last setpoint after a release, without blocking the loop.

        Waits (polling) while a start/stop offboard or the stall watchdog's action is inside
        MAVSDK's offboard plugin; skips if control was claimed again meanwhile. A failure (dead
        link) is logged: the autopilot's own offboard-loss failsafe covers that case.
        """
        try:
            while True:
                if self.sm.mode.offboard:
                    return  # engaged again meanwhile: the new claim owns the stream
                if not self._edge_busy and self._stall_lock.acquire(blocking=False):
                    try:
                        if self.link.release_offboard():
                            break
                    finally:
                        self._stall_lock.release()
                await asyncio.sleep(0.01)
            self.releases += 1
            self._tick_events.append("setpoint_stream_released")
        except Exception as exc:
            log.warning("ending MAVSDK's setpoint stream after a release failed: %s", exc)
            self._tick_events.append(f"release_error:{type(exc).__name__}")
        finally:
            self._release_pending = False

    def _release(self) -> None:
        """Stop claiming control: no more sends from the ticks or the watchdog, and (as a task)
        no more resends from MAVSDK."""
        self.watchdog.armed = False
        self._offboard_started = False
        if not self._release_pending:
            self._release_pending = True
            self._spawn(self._release_stream())

    async def _start_offboard(self, initial: Any) -> None:
        self._edge_busy += 1
        try:
            await self.link.start_offboard(initial)
            if not self.sm.mode.offboard:
                # the claim was withdrawn while the autopilot answered: a pending release ends the
                # stream once this start has returned; otherwise (disengaged) stop offboard now
                log.info("offboard started after the claim was withdrawn: undoing it")
                self._tick_events.append("offboard_started_late")
                if not self._release_pending:
                    self._offboard_started = True  # so that the stop acts
                    self._spawn(self._stop_offboard())
                return
            self._offboard_started = True
            self._offboard_confirmed = False
            self._other_mode_since = None
            self._offboard_started_s = self.clock()
            self.watchdog.armed = True
            self._tick_events.append("offboard_started")
        except Exception as exc:  # VehicleError or MAVSDK refusal: give up the claim, log it
            log.warning("autopilot refused offboard: %s", exc)
            self._tick_events.append("offboard_refused")
            self._auto_engaged = False  # auto-engage may try again
            reason = getattr(exc, "reason", str(exc)).rsplit(": ", 1)[-1]
            self._fire(Event.OFFBOARD_LOST, gcs_reason=f"engage refused: {reason}")
        finally:
            self._edge_busy -= 1

    async def _stop_offboard(self) -> None:
        self.watchdog.armed = False
        was_started, self._offboard_started = self._offboard_started, False
        if not was_started:
            return
        self._edge_busy += 1
        try:
            await self.link.send(self.hover)
            await self.link.stop_offboard()
            self._tick_events.append("offboard_stopped")
        except Exception as exc:
            log.warning("stopping offboard failed: %s", exc)
        finally:
            self._edge_busy -= 1

    async def _toggle_arm(self) -> None:
        try:
            tel = self.link.telemetry
            if not tel.armed:
                from daemon.firstrun import arm_or_explain

                await arm_or_explain(self.link)  # the failure names the autopilot's reason
            elif not tel.in_air:
                await self.link.disarm()
        except Exception as exc:
            log.warning("arm/disarm failed: %s", exc)

    def _fire(self, event: Event, gcs_reason: str | None = None) -> None:
        """Apply one event and carry out its edge actions; ``gcs_reason`` words the ground-station
        text of the change when the event alone does not say why."""
        before_mode = self.sm.mode
        before = before_mode.state
        for action in self.sm.fire(event):
            if action == "start_offboard":
                self._spawn(self._start_offboard(self.hover))
            elif action == "stop_offboard":
                self._spawn(self._stop_offboard())
            elif action == "release":
                self._release()
        if self.sm.mode != before_mode:
            self.gcs.transition(self.clock(), before_mode, self.sm.mode, event, gcs_reason)
        after = self.sm.mode.state
        if after is not before:
            self._tick_events.append(f"{before.value}->{after.value}")
            log.info("state %s -> %s (%s)", before.value, after.value, event.value)
            self.notifier.status(self._status_line(f"{after.value}"))

    # ------------------------------------------------------------ per tick
    def _events(self, sample: StickSample, tel: Any, now_s: float) -> None:
        cfg = self.cfg.control
        mode = self.sm.mode
        link_ok = tel.connected and tel.message_age_s <= cfg.link_loss_s
        if not link_ok:
            self._fire(Event.LINK_LOST if mode.state is not State.DISCONNECTED else Event.NOT_READY)
        else:
            self._fire(Event.LINK_UP)
        ready = link_ok and tel.armed and sample.usable
        self._fire(Event.READY if ready else Event.NOT_READY)
        if self._offboard_started and self.sm.mode.offboard and link_ok:
            # the autopilot's own mode decides: once it was seen in offboard, another mode for
            # OFFBOARD_LEFT_S (a lossy link can show a stale heartbeat for a moment) means the pilot
            # (RC) or the autopilot took over; not seen within OFFBOARD_CONFIRM_S: it did not follow
            if str(tel.flight_mode).upper() in OFFBOARD_MODES:
                self._offboard_confirmed = True
                self._other_mode_since = None
            else:
                if self._other_mode_since is None:
                    self._other_mode_since = now_s
                if self._offboard_confirmed:
                    gone = now_s - self._other_mode_since >= OFFBOARD_LEFT_S
                else:
                    gone = now_s - self._offboard_started_s > OFFBOARD_CONFIRM_S
                if gone:
                    self._tick_events.append(f"autopilot_left_offboard:{tel.flight_mode}")
                    self._fire(
                        Event.OFFBOARD_LOST, gcs_reason=f"released: autopilot in {tel.flight_mode}"
                    )
        settled = self.settle.observe(tel.state, now_s)
        for ev in sample.events:
            self._tick_events.append(ev)
            self.gcs.stick_event(now_s, ev, self.sm.mode)
            if ev == "engage":
                if self.sm.mode.flying_pilot:
                    self._fire(Event.DISENGAGE)
                elif sample.usable and sample.centred and self.sm.mode.state is State.READY:
                    # entering offboard: the press waits for a settled vehicle
                    self.settle.request(now_s)
                elif sample.usable and sample.centred:
                    # resuming the pilot's stick from the daemon's own hover (a lost stick back):
                    # the vehicle is already in offboard, held by the daemon, nothing to wait for
                    self._fire(Event.ENGAGE)
            elif ev == "assist_toggle":
                self._fire(Event.ASSIST_TOGGLE)
            elif ev == "arm":
                self._spawn(self._toggle_arm())
        self._pending_engage(sample, settled, now_s)
        # auto-engage (sim): once, when the vehicle hovers in the air after its take-off
        if (
            cfg.auto_engage
            and not self._auto_engaged
            and self.sm.mode.state is State.READY
            and sample.usable
            and sample.centred
            and settled
            and tel.in_air
            and str(tel.flight_mode).upper() not in ("TAKEOFF", "LAND", "UNKNOWN")
        ):
            self._auto_engaged = True
            self._fire(Event.ENGAGE)
        mode = self.sm.mode
        if mode.flying_pilot and not sample.connected:
            self._fire(Event.INPUT_LOST)
            self._input_lost_since = now_s
            self.stats.input_losses += 1
        if not sample.connected and self._input_lost_since is None and mode.hovering:
            self._input_lost_since = now_s
        if sample.connected and sample.usable:
            self._input_lost_since = None
        if (
            self.sm.mode.hovering
            and self._input_lost_since is not None
            and now_s - self._input_lost_since >= cfg.input_loss_s
        ):
            self._fire(Event.INPUT_TIMEOUT)
            self.stats.input_loss_exits += 1

    def _pending_engage(self, sample: StickSample, settled: bool, now_s: float) -> None:
        """A pilot's engage press waits for a settled vehicle (``EngageSettle``): engage once it
        is, drop it if the stick leaves the centre or the daemon leaves READY, refuse it (said to
        the ground station) after ``engage_wait_s``. Its texts are a condition of their own
        ("settle"), so they never hold back or replace the state change's "engaged" text."""
        if not self.settle.pending:
            return
        if self.sm.mode.state is not State.READY or not (sample.usable and sample.centred):
            self.settle.cancel()
            self._tick_events.append("engage_dropped")
            return
        if settled:
            self.stats.engage_wait_s = self.settle.waited_s(now_s)
            self.settle.cancel()
            self._fire(Event.ENGAGE)
            return
        if self.settle.waited_s(now_s) > self.cfg.control.engage_wait_s:
            reason = self.settle.reason or "not settled"
            self.settle.cancel()
            self.stats.engage_refusals += 1
            self._tick_events.append("engage_refused_unsettled")
            log.warning("engage refused: the vehicle did not settle (%s)", reason)
            self.gcs.offer(now_s, "settle", "warning", f"engage refused: {reason}")
        elif not self.settle.announced:
            self.settle.announced = True
            self.stats.engage_waits += 1
            self._tick_events.append("engage_waiting_to_settle")
            self.gcs.offer(now_s, "settle", "info", f"engage waits: {self.settle.reason}")

    def _worker_step(self, now_s: float) -> None:
        for answer in self.worker.poll(now_s, self.deadline_s):
            self.tracker.offer(answer)
            self._answer_us = answer.compute_us
        for notice in self.worker.take_notices():  # the LWPR kernels: compiling, then ready
            self._tick_events.append(notice)
            compiling = notice == "kernel_compiling"
            suffix = " (LWPR kernels compiling: flying raw)" if compiling else ""
            self.notifier.status(self._status_line(f"{self.sm.mode.state.value}{suffix}"))
        for ev in self.worker.take_events():
            self._tick_events.append(ev)
            self._fire(Event.WORKER_FAULT if ev == "worker_fault" else Event.WORKER_HEALTHY)
            if ev == "worker_fault":
                self.tracker.reset()

    async def tick_once(self, tick: int, start_s: float, lag_s: float) -> None:
        """Tick number ``tick``, started at ``start_s`` on the service's clock, ``lag_s`` behind
        its schedule: what the control loop runs each period, and what a caller that keeps its
        own schedule (the soak, on a simulated clock) runs between ``start`` and ``shutdown``.

        With a safety net: an unexpected error sends hover (in offboard) and is logged. A
        failing tick neither kicks the stall watchdog nor feeds systemd, so errors that persist
        end in the stall watchdog's hover-and-stop, as a stalled loop would.
        """
        try:
            await self._tick_body(tick, start_s, lag_s)
        except Exception as exc:
            self.stats.tick_errors += 1
            if self.stats.tick_errors <= 5 or self.stats.tick_errors % 500 == 0:
                log.exception(
                    "tick %d failed (%d so far): sending hover", tick, self.stats.tick_errors
                )
            if self.sm.mode.offboard and not self._edge_busy:
                with contextlib.suppress(Exception):
                    await self.link.send(self.hover)
            self.stats.ticks += 1
            row = {
                "t_s": start_s - self.t0_s,
                "tick": tick,
                "wall_time_s": time.time(),
                "lag_ms": lag_s * 1e3,
                "state": self.sm.mode.state.value,
                "sp_kind": "hover",
                "events": "|".join(self._tick_events + [f"tick_error:{type(exc).__name__}"]),
            }
            self._tick_events = []
            if self.flightlog is not None:
                self.flightlog.append(row)

    async def _tick_body(self, tick: int, start_s: float, lag_s: float) -> None:
        prof = self.profile
        prof.begin()
        if self.faults is not None:  # the lab's fault plan (a loop stall: a blocking call)
            self.faults.on_tick(tick)
        if self.watchdog.acknowledge():
            self.stats.watchdog_trips += 1
            self._tick_events.append("watchdog_tripped")
            self._fire(Event.WATCHDOG_TRIPPED)
        now_s = self.clock()
        prof.mark("events")
        sample = self.stick.poll(now_s - self.t0_s)
        prof.mark("stick")
        tel = self.link.telemetry
        prof.mark("telemetry")
        self._events(sample, tel, now_s)
        prof.mark("events")
        self._worker_step(now_s)
        prof.mark("worker_round_trip")
        mode = self.sm.mode
        prepared, miss = prepared_for_tick(
            mode, self.tracker, tick, self._submitted_tick == tick - 1, self.worker.busy
        )
        state = tel.state
        out = control_step(
            mode,
            sample.stick,
            prepared,
            state,
            self.selector,
            self.cfg.setpoints,
            self.loop_memory,
            self.cfg.control.period_s,
        )
        self.loop_memory = out.memory
        # every hover the daemon sends (failsafe, stop, stall) uses the online hover estimate
        self.hover = hover_setpoint(self.cfg.setpoints, out.memory)
        prof.mark("control_step")
        sent = await self._send(out.setpoint, now_s)
        sent_s = self.clock()
        prof.mark("setpoint_send")
        if submit_flown_tick(self.worker, tick, mode, out, state, sent_s):
            self._submitted_tick = tick
        prof.mark("worker_round_trip")
        self._bookkeeping(mode, out, miss, start_s, lag_s, now_s)
        prof.mark("bookkeeping")
        self._log_row(
            tick, start_s, lag_s, sent_s - start_s, sample, out, miss, sent, state, tel, prepared
        )
        prof.mark("log")
        prof.end()

    async def _send(self, setpoint: RateSetpoint | None, now_s: float) -> bool:
        """Send the tick's setpoint in offboard; whether it went (a failure is counted and becomes
        a tick event). While a start/stop is in flight MAVSDK keeps re-sending the last setpoint
        itself, and a send would block on its offboard lock until the autopilot answers: the
        tick does not send."""
        if setpoint is None or not self.sm.mode.offboard or self._edge_busy:
            return False
        try:
            await self.link.send(setpoint)
        except Exception as exc:
            self.stats.send_errors += 1
            self._tick_events.append(f"send_error:{type(exc).__name__}")
            return False
        self.stats.setpoints_sent += 1
        if len(self.stats.sent) < self.stats.trace_limit:
            self.stats.sent.append((now_s, setpoint.as_tuple()))
        return True

    def _bookkeeping(
        self, mode: Any, out: Any, miss: bool, start_s: float, lag_s: float, now_s: float
    ) -> None:
        """The tick's counters, the ground-station texts, systemd's watchdog (fed from healthy
        ticks only, at most every 0.1 s) and the stall watchdog's kick."""
        st = self.stats
        st.ticks += 1
        st.deadline_misses += int(miss)
        st.assisted_ticks += int(out.assisted)
        st.pilot_ticks += int(mode.flying_pilot)
        st.hover_ticks += int(mode.hovering)
        st.state = self.sm.mode.state.value
        st.trace(start_s, lag_s)
        self.gcs.tick(now_s, mode, miss, self.worker.restarts)
        self._send_gcs_texts(now_s)
        healthy = lag_s < self.cfg.control.stall_ms / 1000.0
        if healthy and now_s - self._last_watchdog_feed >= 0.1:
            self.notifier.watchdog()
            self._last_watchdog_feed = now_s
        self.watchdog.kick()

    def _log_row(
        self, tick, start_s, lag_s, compute_s, sample, out, miss, sent, state, tel, prepared
    ) -> None:
        mode = self.sm.mode
        sp = out.setpoint if sent else None
        sel = out.selection
        # one tolist per vector: indexing an array makes a numpy scalar per value (slow, cold)
        vn, ve, vd = state.vel_ned_m_s.tolist()
        pn, pe, pd = state.pos_ned_m.tolist()
        row: dict[str, Any] = {
            "t_s": start_s - self.t0_s,
            "tick": tick,
            "wall_time_s": time.time(),
            "lag_ms": lag_s * 1e3,
            "tick_compute_ms": compute_s * 1e3,
            "state": mode.state.value,
            "assist_on": mode.assist,
            "assisted": out.assisted,
            "deadline_miss": miss,
            "worker_restarts": self.worker.restarts,
            "stick_connected": sample.connected,
            "stick_usable": sample.usable,
            "stick_speed": sample.stick[0],
            "stick_yaw": sample.stick[1],
            "stick_climb": sample.stick[2],
            "sp_kind": out.kind if sent else KIND_NONE,
            "flight_mode": tel.flight_mode,
            "armed": tel.armed,
            "link_ok": tel.connected,
            "infer_us": self._answer_us,
            "events": "|".join(self._tick_events + list(out.events)),
            "veh_roll_rad": state.roll_rad,
            "veh_pitch_rad": state.pitch_rad,
            "veh_yaw_rad": state.yaw_rad,
            "veh_n_m": pn,
            "veh_e_m": pe,
            "veh_d_m": pd,
            "veh_vn_m_s": vn,
            "veh_ve_m_s": ve,
            "veh_vd_m_s": vd,
            "veh_p_rad_s": state.roll_rate_rad_s,
            "veh_q_rad_s": state.pitch_rate_rad_s,
            "veh_r_rad_s": state.yaw_rate_rad_s,
        }
        # a simulator's truth, for the log and the lab's listeners: the setpoint has gone out
        row.update(truth_columns(getattr(self.link, "truth", None)))
        if sel is not None:
            row.update(selection_columns(sel))
        if sp is not None:
            row.update(setpoint_columns(sp), sp_events="|".join(out.events))
        if out.memory is not None and math.isfinite(out.memory.hover_thrust):
            row["hover_thrust_est"] = out.memory.hover_thrust
        self._tick_events = []
        for listener in self.listeners:
            listener(row)
        if self.flightlog is not None:
            degraded = self.flightlog.degraded
            if degraded != self.stats.log_degraded:
                self.stats.log_degraded = degraded
                self.notifier.status(
                    self._status_line(
                        f"{mode.state.value}{' (flight log degraded)' if degraded else ''}"
                    )
                )
                self._tick_events.append("log_degraded" if degraded else "log_restored")
            row["log_degraded"] = degraded
            self.flightlog.append(row)

    def _send_gcs_texts(self, now_s: float, flush: bool = False) -> None:
        """Hand the due ground-station texts to the link (a queued message each; never raises)."""
        while self._stall_texts_logged < self._stall_texts_sent:
            self._stall_texts_logged += 1
            self._tick_events.append("gcs:watchdog")
        for item in self.gcs.due(now_s, flush):
            try:
                self.link.send_status_text(item.severity, item.text)
            except Exception as exc:
                self._tick_events.append(f"gcs_text_error:{type(exc).__name__}")
                continue
            self.stats.gcs_texts += 1
            self._tick_events.append(f"gcs:{item.condition}")

    # ------------------------------------------------------------ lifecycle
    def _set_realtime(self) -> None:
        """Ask for control.realtime_priority; a refusal is warned about once and flown through."""
        self.realtime = request_realtime(self.cfg.control.realtime_priority)
        self.stats.realtime = self.realtime.summary
        if self.realtime.refused:
            log.warning("%s", self.realtime.warning)
        elif self.realtime.granted:  # MAVSDK's threads carry the loop's setpoints to the wire
            raised = raise_other_threads(self.realtime.requested)
            log.info("SCHED_FIFO %d; one below for %d threads", self.realtime.requested, raised)

    def _status_line(self, text: str) -> str:
        """A STATUS= line: the state text, and a refused real-time priority said every time."""
        if self.realtime.refused:
            return f"{text}; real-time priority refused ({self.realtime.reason})"
        return text

    async def _control_loop(self, stop: asyncio.Event) -> None:
        rk = RateKeeper(self.cfg.control.rate_hz, self.cfg.control.lag_warn_ms / 1000.0, self.clock)
        self.notifier.ready(self._status_line(f"{self.sm.mode.state.value}"))
        while not stop.is_set():
            lag_s = await rk.wait()
            await self.tick_once(rk.tick, rk.scheduled_s + lag_s, lag_s)
        self.stats.lagging_ticks = rk.lagging_ticks

    def start(self) -> None:
        """Startup: the real-time priority, the flight log, the inference worker (kept if it
        runs already), the stall watchdog (call from the loop's thread) and the live status.

        ``run`` calls it before its loop; a caller that ticks the service itself
        (``tick_once``) calls it, then ``shutdown``. A tick before it is flown (with the
        worker, if the caller started it) and told to the listeners, but it is not logged and
        the stall watchdog does not watch it yet: the soak engages so, to log exactly the
        flight it measures."""
        self._set_realtime()
        if self.cfg.log.enabled:
            self.flightlog = FlightLog(
                self.cfg.log,
                extra_columns=engine_columns(self.cfg.engine),
                notes={"realtime": self.realtime.summary},
            )
        self.worker.start()
        self.watchdog.start()
        if self.live_status is not None:
            self.live_status.start()

    async def run(self, stop: asyncio.Event) -> Stats:
        """Run until ``stop`` is set, then shut down cleanly; returns the counters."""
        self.start()
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self._control_loop(stop), name="control-loop")
        finally:
            await self.shutdown()
        return self.stats

    async def hand_back(self, timeout_s: float = 5.0) -> None:
        """End offboard from outside the tick, as the pilot's own disengage would (a flight
        that ends while the pilot is still engaged), and wait at most ``timeout_s`` for the
        autopilot to answer the stop. A land command sent after it lands; sent before it, the
        shutdown's stop (PX4 Hold, ArduCopter BRAKE) would take the landing back and leave the
        vehicle hovering."""
        if not self.sm.mode.offboard:
            return
        self._fire(Event.DISENGAGE)
        pending = list(self._actions)
        if pending:
            await asyncio.wait(pending, timeout=timeout_s)

    async def shutdown(self) -> None:
        """SHUTDOWN: hover, stop offboard, stop the worker, flush and fsync the log (bounded
        time)."""
        self.notifier.stopping()
        self._fire(Event.SHUTDOWN)
        self._send_gcs_texts(self.clock(), flush=True)
        loop = asyncio.get_running_loop()
        end_s = loop.time() + SHUTDOWN_BUDGET_S
        # an action may spawn another (a late offboard start is undone by a stop): wait for all
        while self._actions and (remaining_s := end_s - loop.time()) > 0:
            await asyncio.wait(list(self._actions), timeout=remaining_s)
        self.watchdog.stop()
        self.worker.stop()
        self.stick.close()
        if self.live_status is not None:
            self.live_status.close()
        if self.flightlog is not None:
            self.flightlog.close()


def install_signal_handlers(stop: asyncio.Event) -> Callable[[], None]:
    """SIGTERM/SIGINT set ``stop``; a second SIGINT exits immediately with 130, even while the
    event loop is stuck. Returns an uninstaller.

    SIGINT gets a plain Python handler, not the loop's: the loop only dispatches its handlers
    when it runs, so a stuck loop (the case a forced exit is for) would never see the second
    one; a Python handler runs in the main thread between bytecodes and interrupts a sleep.
    """
    loop = asyncio.get_running_loop()
    interrupts = 0

    def on_term() -> None:
        stop.set()

    def on_int(_signum: int, _frame: Any) -> None:
        nonlocal interrupts
        interrupts += 1
        if interrupts > 1:
            os._exit(130)
        loop.call_soon_threadsafe(stop.set)

    loop.add_signal_handler(signal.SIGTERM, on_term)
    previous = signal.signal(signal.SIGINT, on_int)

    def remove() -> None:
        loop.remove_signal_handler(signal.SIGTERM)
        signal.signal(signal.SIGINT, previous)

    return remove


def percentile(values: list[float], q: float) -> float:
    """Percentile of a list (0 for an empty list)."""
    return float(np.percentile(values, q)) if values else 0.0


def jitter_ms(starts_s: list[float], period_s: float) -> list[float]:
    """|actual period - nominal period| per tick, in ms."""
    d = np.diff(np.asarray(starts_s, dtype=float))
    return list(np.abs(d - period_s) * 1e3) if d.size else []


def finite(x: float) -> float:
    """Replace a non-finite float by 0 (for summaries)."""
    return x if math.isfinite(x) else 0.0


# MAVSDK errors that say nothing the link does not report better: as an onboard computer MAVSDK
# heartbeats from the start, and on a TCP link that is still connecting the first send fails
#: MAVSDK lines that are not news: a send to a link that is going away, and its UDP receive
#: thread finding the socket closed under it when the link closes (against PX4 SITL, which keeps
#: sending, every `teleopd sim --external` ended with it, where the mock's ended quietly)
_MAVSDK_NOISE = frozenset(
    {"Sending message failed", "Error from async_receive_from: Bad file descriptor"}
)


def route_mavsdk_logs(min_level: int = logging.WARNING) -> None:
    """Send MAVSDK's own log lines to Python logging ("teleopd.mavsdk") instead of stdout; drop
    chatter."""
    from mavsdk import LogLevel, log_subscribe

    mavlog = logging.getLogger("teleopd.mavsdk")
    levels = {
        LogLevel.DEBUG: logging.DEBUG,
        LogLevel.INFO: logging.INFO,
        LogLevel.WARN: logging.WARNING,
        LogLevel.ERROR: logging.ERROR,
    }

    def handler(level: Any, message: str, file: str | None, line: int) -> bool:
        py_level = levels.get(level, logging.INFO)
        if message in _MAVSDK_NOISE:
            py_level = logging.DEBUG
        if py_level >= min_level:
            mavlog.log(py_level, "%s", message)
        return True

    log_subscribe(handler)
