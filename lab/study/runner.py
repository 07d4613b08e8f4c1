"""Fly a participant's remaining trials with the real daemon against the mock autopilot.

Per trial: the daemon config of the study with the trial's condition (an engine condition's
overrides; a raw or filter condition flies with assistance off, the filter in
``ConditionStick``), the trial's seed and its folder as the flight-log directory, flown by
``lab.flight.fly`` (the path `teleopd sim --joystick` takes: MAVSDK offboard, the
inference worker, the watchdogs, the flight log): arm, take off, the person engages, the laps
or the time limit, land. Then the ratings, the trial's files, the manifest; a rest; the next.

The window (``lab.study.view``) runs in its own process; the loop's listener only writes
the shared state. An interrupt (Ctrl-C, SIGTERM, closing the window, Escape) during a trial
lands the vehicle and marks the trial incomplete; ``--resume`` flies it again.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import gzip
import logging
import math
import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from daemon.worker import InferenceWorker
from lab.study.folder import COMPLETE, STICKS_FILE, StudyFolder, write_atomic_bytes, write_sticks

log = logging.getLogger("teleopd.study")

RATING_TICK_S = 0.02
LAND_TIMEOUT_S = 60.0
#: the terminal's landing line, and a repeated land command, at most this often
LANDING_SAY_EVERY_S = 5.0
RELAND_EVERY_S = 5.0
#: how long the window shows that the study is done before it closes (Escape closes it sooner)
DONE_SCREEN_S = 4.0
#: a trial's engine at its end (``trials.carry_state``): the next trial of its condition
ENGINE_STATE_FILE = "engine-state.pkl.gz"
ENGINE_STATE_TIMEOUT_S = 5.0


class KeepingWorker(InferenceWorker):
    """The trial's inference worker, which keeps its engine's state when the service stops it
    (``keep``), for the participant's next trial of the condition."""

    keep = False
    final_state: dict[str, Any] | None = None

    def stop(self) -> None:
        """Ask the engine for its state (blocking; the loop has stopped), then stop."""
        if self.keep and self.final_state is None:
            self.final_state = self.engine_state(ENGINE_STATE_TIMEOUT_S)
        super().stop()


@dataclass(frozen=True)
class CarriedState:
    """What a trial's engine starts from: ``state`` (None: fresh), the trial folder it was
    saved in, and whether this trial's state is kept for the next."""

    state: dict[str, Any] | None = None
    source: str | None = None
    keep: bool = False


def carried_state(
    folder: StudyFolder, trial: dict[str, Any], condition: Any, carry: bool, cfg: Any
) -> CarriedState:
    """The engine state the trial continues: that of the participant's last complete trial of
    the same condition before it (in flying order, practice included), when the study carries
    state and the condition is an engine's. A state of another engine config is refused with
    the reason."""
    if not carry or condition.kind != "engine":
        return CarriedState()
    before = [
        t
        for t in folder.trials
        if t["number"] < trial["number"]
        and t["condition"] == trial["condition"]
        and t["status"] == COMPLETE
    ]
    for earlier in reversed(before):
        path = folder.trial_dir(earlier) / ENGINE_STATE_FILE
        if path.exists():
            state = pickle.loads(gzip.decompress(path.read_bytes()))
            if state.get("config") != cfg.engine.to_mapping():
                raise RuntimeError(
                    f"{path}: the engine state was saved with another engine config than trial "
                    f"{trial['number']} flies; set trials.carry_state: false or restore the study"
                )
            return CarriedState(state, earlier["dir"], True)
    return CarriedState(keep=True)


def save_engine_state(trial_dir: Path, state: dict[str, Any] | None) -> str | None:
    """Write the trial's final engine state (``ENGINE_STATE_FILE``); its name, or None."""
    if state is None:
        return None
    write_atomic_bytes(trial_dir / ENGINE_STATE_FILE, gzip.compress(pickle.dumps(state), 6))
    return ENGINE_STATE_FILE


@dataclass(frozen=True)
class Options:
    """How this session flies: who is at the stick, what the operator sees."""

    pilot: str = "person"  # or "sim"
    show_condition: bool = False
    view: bool = True
    window_size_px: tuple[int, int] = (900, 700)
    quiet: bool = False


def base_config(study: Any) -> Any:
    """The daemon config the study flies (before each trial's condition)."""
    from daemon.config import SIM_CONFIG_PATH, load_config
    from lab.flight import thrust_meaning_for

    cfg = load_config(study.daemon_config or SIM_CONFIG_PATH)
    sim = dataclasses.replace(
        cfg.sim,
        autopilot=study.autopilot,
        takeoff_alt_m=study.takeoff_alt_m,
        duration_s=study.time_limit_s,
        path=study.course,
    )
    control = dataclasses.replace(cfg.control, auto_engage=False)
    setpoints = thrust_meaning_for(study.autopilot, cfg.setpoints)
    return dataclasses.replace(cfg, sim=sim, control=control, setpoints=setpoints)


def trial_config(base: Any, condition: Any, trial: dict[str, Any], log_dir: Path) -> Any:
    """The daemon config of one trial: its engine, seed and flight-log folder."""
    return dataclasses.replace(
        base,
        engine=condition.engine_config(base.engine),
        worker=dataclasses.replace(base.worker, seed=int(trial["seed"]) % (2**31 - 1)),
        log=dataclasses.replace(base.log, dir=str(log_dir), enabled=True),
        sim=dataclasses.replace(base.sim, seed=int(trial["seed"]) % (2**31 - 1)),
    )


class StudySession:
    """One sitting of one participant: the mock, the link, the stick, the window."""

    def __init__(self, study: Any, folder: StudyFolder, options: Options) -> None:
        self.study = study
        self.folder = folder
        self.options = options
        self.base = base_config(study)
        self.path = study.path()
        self.conditions = {c.name: c for c in study.resolved_conditions()}
        self.interrupt = asyncio.Event()
        self.channel: Any = None
        self.view: Any = None
        self.stick: Any = None
        self.link: Any = None
        self.flown = 0
        self._hud: dict[str, Any] = {}

    # ------------------------------------------------------------ messages
    def say(self, text: str) -> None:
        """A line for the operator's terminal (never a condition name unless asked)."""
        if not self.options.quiet:
            print(f"teleopd study: {text}", file=sys.stderr, flush=True)

    def hud(self, **payload: Any) -> None:
        """Update the window's head-up display (only what changed is sent)."""
        if self.channel is None:
            return
        changed = {k: v for k, v in payload.items() if self._hud.get(k, ...) != v}
        if changed:
            self._hud.update(changed)
            self.channel.send("hud", **changed)

    def _trial_label(self, trial: dict[str, Any]) -> str:
        counted = [t for t in self.folder.trials if t["kind"] == "trial"]
        if trial["kind"] == "practice":
            practice = [t for t in self.folder.trials if t["kind"] == "practice"]
            return f"practice {practice.index(trial) + 1} of {len(practice)}"
        return f"trial {counted.index(trial) + 1} of {len(counted)}"

    def stop_by(self, why: str) -> None:
        """Interrupt the sitting (the operator closed the window or pressed Escape); on the done
        screen it only closes the window sooner, since every trial is already saved."""
        if not self._done_showing:
            self.say(f"stopping: {why}")
        self.interrupt.set()

    # ------------------------------------------------------------ set-up
    def open_stick(self) -> Any:
        """The stick: the simulated pilot's virtual joystick, a real one, or the keyboard."""
        from daemon.joystick import JoystickReader
        from lab.study.sticks import KeyboardStick, VirtualPilotStick

        cfg = self.base
        if self.options.pilot == "sim":
            return VirtualPilotStick(
                lambda: self.link.telemetry, cfg.joystick, cfg.control.centre_tolerance
            )
        reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
        if reader.connected:
            self.say(f"flying with the joystick {reader._device.name!r}")
            return reader
        if self.channel is None:
            raise RuntimeError(
                "no joystick is plugged in and there is no window for the keyboard: plug a "
                "stick in (see `teleopd joysticks`) or drop --no-view"
            )
        self.say("no joystick: the arrow keys fly (W/S climb, space held engages)")
        return KeyboardStick(self.channel.keys, cfg.joystick.engage_hold_s)

    def start_view(self) -> None:
        """The window, in its own process (unless --no-view)."""
        from lab.study.channel import ViewChannel
        from lab.study.view import ViewProcess

        self.channel = ViewChannel()
        if not self.options.view:
            return
        self.view = ViewProcess(
            self.channel, self.options.window_size_px, f"teleopd study: {self.study.name}"
        )
        self.channel.send(
            "course",
            path=self.study.course,
            params=dict(self.study.course_params),
            gates=self.study.gates,
        )

    # ------------------------------------------------------------ the sitting
    async def run(self) -> str:
        """Fly every remaining trial; returns "done" or "interrupted"."""
        from lab.flight import start_mock
        from vehicle.link import VehicleLink

        self.start_view()
        mock = start_mock(self.study.autopilot)
        watcher = asyncio.create_task(self._watch_window())
        try:
            link_cfg = dataclasses.replace(self.base.link, url=mock.client_url)
            async with VehicleLink(link_cfg) as link:
                self.link = link
                self.stick = self.open_stick()
                for trial in self.folder.remaining():
                    if self.interrupt.is_set():
                        break
                    await self.rest()
                    if self.interrupt.is_set():
                        break
                    await self.fly_trial(trial)
            if self.interrupt.is_set():
                return "interrupted"
            await self.show_done()
            return "done"
        finally:
            watcher.cancel()
            if self.stick is not None:
                self.stick.close()
            mock.stop()
            if self.view is not None:
                self.view.stop()

    async def show_done(self) -> None:
        """The last rating answered: the window says the study is done, so that the person
        sees the end rather than a window that vanishes, and closes after ``DONE_SCREEN_S``
        (Escape or closing it ends the wait sooner)."""
        if self.view is None:
            return
        self._done_showing = True
        self.hud(
            phase="done",
            banner="the study is done: thank you",
            sub_banner="this window closes by itself",
            rating=None,
        )
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(self.interrupt.wait(), DONE_SCREEN_S)

    async def _watch_window(self) -> None:
        """Closing the window or Escape interrupts (keys during a trial mean nothing else)."""
        while True:
            await asyncio.sleep(0.1)
            if self.channel is None or self._rating_active:
                continue
            presses = self.channel.take_presses()
            if any(p in ("quit", "escape") for p in presses):
                self.stop_by(f"the window said {presses!r}")

    _rating_active = False
    _done_showing = False

    async def rest(self) -> None:
        """The rest between trials (none before the first of a sitting)."""
        if self.flown == 0 or self.study.rest_s <= 0:
            return
        end = time.monotonic() + self.study.rest_s
        while not self.interrupt.is_set() and (left := end - time.monotonic()) > 0:
            self.hud(phase="rest", banner=f"rest: {left:0.0f} s", sub_banner="", rating=None)
            await asyncio.sleep(min(0.25, left))

    def _landing_wait(self) -> str | None:
        """What the landing still waits for, in words (None: landed and disarmed)."""
        tel = self.link.telemetry
        if tel.in_air:
            return (
                f"the vehicle to touch down (altitude {tel.relative_altitude_m:.1f} m, "
                f"mode {tel.flight_mode})"
            )
        if tel.armed:
            return "the autopilot to disarm the landed vehicle"
        return None

    async def wait_landed(self) -> bool:
        """Until the vehicle is on the ground and the autopilot has disarmed it (PX4 after
        COM_DISARM_LAND, ArduCopter on touchdown); True once it is. Arming the next trial
        inside that window raced the autopilot's own disarm, which then cut the next take-off
        short (seen: the fourth trial of a study never reached its hover).

        The window and the terminal say what is waited for. A vehicle seen in the air in
        another mode than LAND (something took the landing back) is told to land again."""
        t0 = time.monotonic()
        said_s = relanded_s = -math.inf
        while (waiting := self._landing_wait()) is not None:
            now = time.monotonic()
            if now - t0 > LAND_TIMEOUT_S:
                self.say(f"landing: gave up after {LAND_TIMEOUT_S:.0f} s waiting for {waiting}")
                return False
            self.hud(phase="landing", banner="landing", sub_banner=f"waiting for {waiting}")
            if now - said_s >= LANDING_SAY_EVERY_S:
                said_s = now
                self.say(f"landing: waiting for {waiting}")
            tel = self.link.telemetry
            mode = str(tel.flight_mode).upper()
            # (in the first second the autopilot may not have switched to LAND yet)
            if tel.in_air and mode != "LAND" and now - t0 > 1.0:
                if now - relanded_s >= RELAND_EVERY_S:
                    relanded_s = now
                    self.say(f"landing: the vehicle is in {mode}, not landing: told to land")
                    with contextlib.suppress(Exception):
                        await self.link.land()
            await asyncio.sleep(0.1)
        return True

    async def fly_trial(self, trial: dict[str, Any]) -> None:
        """One trial: fly it, land, rate it, write it."""
        condition = self.conditions[trial["condition"]]
        trial_dir = self.folder.begin(trial)
        cfg = trial_config(self.base, condition, trial, trial_dir)
        label = self._trial_label(trial)
        shown = condition.name if self.options.show_condition else ""
        self.say(f"{label}" + (f" ({condition.name})" if shown else "") + ": taking off")
        if self.channel is not None:
            self.channel.send("clear_trail")
            self.channel.publish({"has_origin": 0.0, "engaged": 0.0, "lap_time_s": 0.0})
        self.hud(
            phase="taking off",
            trial_text=label,
            condition=shown,
            banner="taking off...",
            sub_banner="",
            rating=None,
            laps_text=f"laps 0 of {self.study.laps}",
        )
        carried = carried_state(self.folder, trial, condition, self.study.carry_state, cfg)
        service, trace, worker = await self._fly(trial, condition, cfg, carried)
        self.flown += 1
        write_sticks(trial_dir / STICKS_FILE, trace.sticks)
        if self.channel is not None:
            self.channel.publish({"engaged": 0.0})
        if self.interrupt.is_set():
            self.folder.interrupt(trial, "interrupted during the trial")
            self.say(f"{label}: interrupted, marked incomplete")
            await self.wait_landed()
            return
        figures = trace.figures(cfg.control.period_s, service.stats)
        self.hud(
            phase="landing", banner="landing", sub_banner="", laps_text=f"laps {trace.laps_done}"
        )
        self.say(f"{label}: flown ({figures['ended_by']}): landing")
        landed = await self.wait_landed()
        ratings = await self.ask_ratings(trial) if self.study.ratings else {}
        if self.interrupt.is_set():
            self.folder.interrupt(trial, "interrupted during the ratings")
            return
        state_file = save_engine_state(trial_dir, worker.final_state) if carried.keep else None
        result = {
            "number": trial["number"],
            "kind": trial["kind"],
            "condition": condition.name,
            "condition_spec": condition.describe(),
            "repetition": trial["repetition"],
            "seed": trial["seed"],
            "assist": condition.kind == "engine",
            "pilot": self.options.pilot,
            "flight_logs": sorted(p.name for p in trial_dir.glob("flight-*.csv.gz")),
            "sticks": STICKS_FILE,
            "ratings": ratings,
            "landed": landed,
            "engine_state_from": carried.source,
            "engine_state": state_file,
            "worker_restarts": worker.restarts,
            **figures,
        }
        self.folder.complete(trial, result)
        self.say(
            f"{label}: done ({figures['ended_by']}, laps {figures['laps_done']}, "
            f"path rms {figures['path_rms_m']:.3f} m)"
        )

    async def _fly(
        self, trial: dict[str, Any], condition: Any, cfg: Any, carried: Any
    ) -> tuple[Any, Any, Any]:
        """Take off, wait for the engage, fly the laps or the time limit, hand back and land
        (``fly``); returns the service, the trace and the worker. An exception marks the
        trial incomplete."""
        from lab.flight import fly
        from lab.study.sticks import ConditionStick
        from lab.study.trial import TrialTrace

        if self.options.pilot == "sim":
            self.stick.new_pilot(self._pilot_model(cfg))
        stick = ConditionStick(self.stick, condition, cfg.engine, cfg.control.period_s)
        hovering = asyncio.Event()
        trace = TrialTrace(self.path, self.study.laps, stick, self.channel, hovering)
        trial_stop = asyncio.Event()
        relay = asyncio.create_task(self._relay_interrupt(trial_stop))
        gate: list[Any] = []
        banner = asyncio.create_task(self._engage_banner(hovering, trace, trial_stop, gate))
        worker = KeepingWorker(
            cfg.engine, cfg.worker, cfg.control.period_s, initial_state=carried.state
        )
        worker.keep = carried.keep
        worker.start()  # it loads its kernels while the vehicle takes off
        try:
            service = await fly(
                cfg,
                self.link,
                stick,
                simulated=self.stick if self.options.pilot == "sim" else None,
                trace=trace,
                stop=trial_stop,
                status=not self.options.quiet,
                service_hook=self._hook(condition, stick, gate),
                hovering=hovering,
                finished=trace.finished,
                engage_timeout_s=3600.0,
                worker=worker,
            )
        except BaseException as exc:
            reason = "interrupted" if self.interrupt.is_set() else f"failed: {exc}"
            self.folder.interrupt(trial, reason)
            raise
        finally:
            relay.cancel()
            banner.cancel()
            worker.stop()  # (the service stopped it already unless fly failed before it ran)
            if self.options.pilot == "sim":
                self.stick.press_gate = None  # the ratings' presses wait for nothing
        return service, trace, worker

    def _hook(self, condition: Any, stick: Any, gate: list[Any]) -> Any:
        """The service hook of a trial: raw and filter conditions fly without assistance, and
        every engage waits for the inference worker."""

        def hook(service: Any) -> None:
            if condition.kind != "engine":  # the daemon flies the (filtered) stick raw
                service.sm.mode = dataclasses.replace(service.sm.mode, assist=False)
            # every condition waits for the inference worker (blind: the same wait for all), so
            # an assisted trial never starts on the raw fallback of a worker still loading
            ready = lambda: service.worker.ready  # noqa: E731
            stick.gate = ready
            gate.append(ready)
            if self.options.pilot == "sim":
                self.stick.press_gate = ready

        return hook

    def _pilot_model(self, cfg: Any) -> Any:
        from sim.pilot import PilotModel, profile

        return PilotModel(
            profile(self.study.pilot_profile),
            cfg.sim.seed,
            path=self.path,
            dt_s=cfg.control.period_s,
            speed_max_m_s=cfg.engine.speed_max_m_s,
            yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
            climb_rate_max_m_s=cfg.setpoints.max_climb_rate_m_s,
        )

    async def _relay_interrupt(self, trial_stop: asyncio.Event) -> None:
        await self.interrupt.wait()
        trial_stop.set()

    async def _engage_banner(
        self, hovering: asyncio.Event, trace: Any, stop: Any, gate: list[Any]
    ) -> None:
        await hovering.wait()
        while gate and not gate[0]() and not stop.is_set():
            self.hud(phase="preparing", banner="preparing...", sub_banner="")
            await asyncio.sleep(0.1)
        self.hud(
            phase="ready",
            banner="ready: hold the engage button to start",
            sub_banner="(keyboard: hold space)  fly the course, start at the green line",
        )
        while trace.origin is None and not stop.is_set():
            await asyncio.sleep(0.05)
        self.hud(phase="flying", banner="", sub_banner="")
        while not stop.is_set():
            await asyncio.sleep(0.25)
            self.hud(laps_text=f"laps {trace.laps_done} of {self.study.laps}")

    async def ask_ratings(self, trial: dict[str, Any]) -> dict[str, int]:
        """The questions after a trial, answered with the stick or the keys."""
        from lab.study.ratings import RatingPrompt, SimulatedRater
        from lab.study.sticks import KeyboardStick

        keyboard = isinstance(self.stick, KeyboardStick)
        prompt = RatingPrompt(input_kind="keyboard" if keyboard else "stick")
        self.say("rating: answer the questions in the window")
        rater = (
            SimulatedRater(self.stick, int(trial["seed"]) + trial["number"])
            if (self.options.pilot == "sim")
            else None
        )
        self._rating_active = True
        t0 = time.monotonic()
        try:
            if self.channel is not None:
                self.channel.take_presses()
            while not prompt.done and not self.interrupt.is_set():
                if rater is not None:
                    rater.act(prompt)
                sample = self.stick.poll(time.monotonic() - t0)
                prompt.on_stick(sample)
                if self.channel is not None:
                    for key in self.channel.take_presses():
                        if key in ("quit", "escape"):
                            self.stop_by(f"the window said {key!r}")
                        prompt.on_key(key)
                    self.channel.publish(
                        {
                            "stick_speed": sample.stick[0],
                            "stick_yaw": sample.stick[1],
                            "stick_climb": sample.stick[2],
                        }
                    )
                self.hud(phase="rating", banner="", sub_banner="", rating=prompt.view())
                await asyncio.sleep(RATING_TICK_S)
        finally:
            self._rating_active = False
            if rater is not None:
                self.stick.override = None
        self.hud(rating=None)
        return dict(prompt.answers)
