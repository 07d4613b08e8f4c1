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
import dataclasses
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lab.study.folder import STICKS_FILE, StudyFolder, write_sticks

log = logging.getLogger("teleopd.study")

RATING_TICK_S = 0.02
LAND_TIMEOUT_S = 60.0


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
        """Interrupt the sitting (the operator closed the window or pressed Escape)."""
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
        from lab.mockproc import MockProcess
        from vehicle.link import VehicleLink

        self.start_view()
        mock = MockProcess(self.study.autopilot)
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
            return "interrupted" if self.interrupt.is_set() else "done"
        finally:
            watcher.cancel()
            if self.stick is not None:
                self.stick.close()
            mock.stop()
            if self.view is not None:
                self.view.stop()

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

    async def rest(self) -> None:
        """The rest between trials (none before the first of a sitting)."""
        if self.flown == 0 or self.study.rest_s <= 0:
            return
        end = time.monotonic() + self.study.rest_s
        while not self.interrupt.is_set() and (left := end - time.monotonic()) > 0:
            self.hud(banner=f"rest: {left:0.0f} s", sub_banner="", rating=None)
            await asyncio.sleep(min(0.25, left))

    async def wait_landed(self) -> None:
        """Until the vehicle is on the ground and the autopilot has disarmed it (PX4 after
        COM_DISARM_LAND, ArduCopter on touchdown). Arming the next trial inside that window
        raced the autopilot's own disarm, which then cut the next take-off short (seen: the
        fourth trial of a study never reached its hover)."""
        end = time.monotonic() + LAND_TIMEOUT_S
        while (
            self.link.telemetry.in_air or self.link.telemetry.armed
        ) and time.monotonic() < end:
            await asyncio.sleep(0.1)

    async def fly_trial(self, trial: dict[str, Any]) -> None:
        """One trial: fly it, rate it, write it."""
        from lab.flight import fly
        from lab.study.sticks import ConditionStick
        from lab.study.trial import TrialTrace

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
            trial_text=label,
            condition=shown,
            banner="taking off...",
            sub_banner="",
            rating=None,
            laps_text=f"laps 0 of {self.study.laps}",
        )
        if self.options.pilot == "sim":
            self.stick.new_pilot(self._pilot_model(cfg))
        stick = ConditionStick(self.stick, condition, cfg.engine, cfg.control.period_s)
        hovering = asyncio.Event()
        trace = TrialTrace(self.path, self.study.laps, stick, self.channel, hovering)
        assist = condition.kind == "engine"
        trial_stop = asyncio.Event()
        relay = asyncio.create_task(self._relay_interrupt(trial_stop))
        gate: list[Any] = []
        banner = asyncio.create_task(self._engage_banner(hovering, trace, trial_stop, gate))

        def hook(service: Any) -> None:
            if not assist:  # raw and filter conditions: the daemon flies the (filtered) stick raw
                service.sm.mode = dataclasses.replace(service.sm.mode, assist=False)
            # every condition waits for the inference worker (blind: the same wait for all), so
            # an assisted trial never starts on the raw fallback of a worker still loading
            ready = lambda: service.worker.ready  # noqa: E731
            stick.gate = ready
            gate.append(ready)
            if self.options.pilot == "sim":
                self.stick.press_gate = ready

        from daemon.worker import InferenceWorker

        worker = InferenceWorker(cfg.engine, cfg.worker, cfg.faults, cfg.control.period_s)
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
                service_hook=hook,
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
        self.flown += 1
        write_sticks(trial_dir / STICKS_FILE, trace.sticks)
        if self.interrupt.is_set():
            self.folder.interrupt(trial, "interrupted during the trial")
            self.say(f"{label}: interrupted, marked incomplete")
            await self.wait_landed()
            return
        figures = trace.figures(cfg.control.period_s, service.stats)
        self.hud(banner="landing", sub_banner="", laps_text=f"laps {trace.laps_done}")
        await self.wait_landed()
        ratings = await self.ask_ratings(trial) if self.study.ratings else {}
        if self.interrupt.is_set():
            self.folder.interrupt(trial, "interrupted during the ratings")
            return
        result = {
            "number": trial["number"],
            "kind": trial["kind"],
            "condition": condition.name,
            "condition_spec": condition.describe(),
            "repetition": trial["repetition"],
            "seed": trial["seed"],
            "assist": assist,
            "pilot": self.options.pilot,
            "flight_logs": sorted(p.name for p in trial_dir.glob("flight-*.csv.gz")),
            "sticks": STICKS_FILE,
            "ratings": ratings,
            **figures,
        }
        self.folder.complete(trial, result)
        self.say(
            f"{label}: done ({figures['ended_by']}, laps {figures['laps_done']}, "
            f"path rms {figures['path_rms_m']:.3f} m)"
        )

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
            self.hud(banner="preparing...", sub_banner="")
            await asyncio.sleep(0.1)
        self.hud(
            banner="ready: hold the engage button to start",
            sub_banner="(keyboard: hold space)  fly the course, start at the green line",
        )
        while trace.origin is None and not stop.is_set():
            await asyncio.sleep(0.05)
        self.hud(banner="", sub_banner="")
        while not stop.is_set():
            await asyncio.sleep(0.25)
            self.hud(laps_text=f"laps {trace.laps_done} of {self.study.laps}")

    async def ask_ratings(self, trial: dict[str, Any]) -> dict[str, int]:
        """The questions after a trial, answered with the stick or the keys."""
        from lab.study.ratings import RatingPrompt, SimulatedRater

        prompt = RatingPrompt()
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
                self.hud(banner="", sub_banner="", rating=prompt.view())
                await asyncio.sleep(RATING_TICK_S)
        finally:
            self._rating_active = False
            if rater is not None:
                self.stick.override = None
        self.hud(rating=None)
        return dict(prompt.answers)
