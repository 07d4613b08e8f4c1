"""The sim's flight library: one flight of the real daemon against an autopilot, and what it needs.

``fly(cfg, link, stick, ...)`` runs the real service (``daemon.app.Service``) over the real
MAVSDK link: it waits for a healthy autopilot, arms, takes off, waits for READY, has the pilot
engage (the simulated one presses; a real one is asked to), flies ``cfg.sim.duration_s`` in
offboard (re-engaging after a failsafe), disengages and lands, and returns the service.
``resolve_config`` applies the sim's command-line overrides to a config, ``thrust_meaning_for``
what depends on the autopilot's flavour, ``make_pilot`` builds the simulated pilot of
``cfg.sim`` and ``start_mock`` the mock autopilot in its own process.

``teleopd sim`` (``lab.commands.sim``), the ground-stick flight (``lab.commands.sim_ground``),
the study and the benchmarks fly through here; the summary is ``lab.flight_trace``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import socket
import sys
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from daemon.app import Service
    from daemon.config import DaemonConfig
    from daemon.worker import InferenceWorker
    from lab.faultplan import FaultPlan
    from lab.flight_trace import FlightTrace
    from sim.paths import Path
    from sim.pilot import PilotModel
    from vehicle.link import VehicleLink
    from vehicle.mock.process import MockProcess
    from vehicle.setpoints import SetpointConfig


#: how many ticks of the service's timing traces a lab flight keeps (``daemon.app.Stats``: off in
#: the field; the latency, jitter and fault benchmarks read them): about 2.8 h at 50 Hz
TIMING_TRACE_TICKS = 500_000


class SimulatedHand(Protocol):
    """What ``fly`` asks of a simulated pilot's hand (``lab.simpilot.SimulatedPilotStick``, the
    study's virtual pilot): press engage, centre the stick, fly the course from an origin."""

    def press(self, action: str) -> None:
        """Press a button (``"engage"``) at the next poll."""

    def centre(self) -> None:
        """Hands back to centre."""

    def resume(self) -> None:
        """Fly the course again after a centring."""

    def fly_from(self, origin_ned_m: np.ndarray) -> None:
        """Start flying the course from ``origin_ned_m``."""


def check_sim_section(sim: Any) -> None:
    """Check the config's ``sim`` names against the registries that own them (the daemon, which
    flies no course, takes them as names): ``sim.pilot``'s profiles and ``sim.paths``' courses.
    Raises ConfigError in the one format of every table."""
    from daemon.config import ConfigError
    from sim.paths import PATH_NAMES
    from sim.pilot import PROFILE_NAMES
    from spec import Spec, SpecError

    owners = {"pilot_profile": PROFILE_NAMES, "path": PATH_NAMES}
    try:
        for name, choices in owners.items():
            Spec("choice", choices=choices).check(f"sim.{name}", getattr(sim, name))
    except SpecError as exc:
        raise ConfigError(str(exc)) from None


class PilotView:
    """What a simulated pilot sees of the vehicle: the simulator's ground truth (``link.truth``,
    ``vehicle.truth``) wherever the link has one placed on the estimator's origin, the estimate
    (``link.telemetry``) where it has none. A person watches the vehicle, not its estimate; the
    daemon flies on the estimate alone. Called like the telemetry callable it replaces: the
    returned object has the ``state`` the pilot steers by. Counts which one each call gave.
    """

    def __init__(self, link: Any) -> None:
        self.link = link
        self.truth_polls = 0
        self.estimate_polls = 0

    def __call__(self) -> Any:
        truth = getattr(self.link, "truth", None)
        if truth is not None and truth.position_known:
            self.truth_polls += 1
            return truth
        self.estimate_polls += 1
        return self.link.telemetry


def true_position_ned_m(link: Any) -> np.ndarray | None:
    """The simulator's true NED position now (None without a placed truth)."""
    truth = getattr(link, "truth", None)
    if truth is None or not truth.position_known:
        return None
    return truth.state.pos_ned_m.copy()


def resolve_config(args: argparse.Namespace) -> DaemonConfig:
    """The config for this sim run (the file, with the command-line overrides applied)."""
    from daemon.config import SIM_CONFIG_PATH, load_config

    cfg = load_config(args.config or SIM_CONFIG_PATH)
    sim = cfg.sim
    if args.duration is not None:
        if not args.duration > 0:
            from daemon.config import ConfigError

            raise ConfigError(
                f"--duration: value {args.duration!r} is not allowed; expected seconds > 0"
            )
        sim = dataclasses.replace(sim, duration_s=float(args.duration))
    if args.autopilot:
        sim = dataclasses.replace(sim, autopilot=args.autopilot)
    gcs_url = getattr(args, "gcs_url", None)
    if gcs_url is not None:
        from daemon.config import ConfigError
        from lab.simgcs import parse_ground_url

        try:
            parse_ground_url(gcs_url)
        except ValueError as exc:
            raise ConfigError(f"--gcs-url: {exc}") from None
    control = cfg.control
    if args.auto_engage:
        control = dataclasses.replace(control, auto_engage=True)
    setpoints = thrust_meaning_for(sim.autopilot, cfg.setpoints)
    link = cfg.link
    if args.external is not None:
        from daemon.config import ConfigError

        try:
            link = dataclasses.replace(cfg.link, url=args.external)
        except ValueError as exc:  # LinkConfig names the schemes MAVSDK takes
            raise ConfigError(f"--external: {exc}") from None
    check_sim_section(sim)
    return dataclasses.replace(cfg, sim=sim, control=control, setpoints=setpoints, link=link)


#: ArduCopter SITL's drag per kg at the sim's speeds (vehicle.dynamics.arducopter_sitl:
#: 0.175 + 0.051 |v| at about 0.5-1 m/s)
ARDUCOPTER_SITL_DRAG_FF_1_S = 0.22
#: ArduCopter's speed and side-slip P (1/s): its estimate is clean, so the 2/s that PX4's estimate
#: errors call for only made the ArduPilot mock's side-slip cleaner than SITL's
ARDUCOPTER_SPEED_P_1_S = 1.0


def thrust_meaning_for(autopilot: str, setpoints: SetpointConfig) -> SetpointConfig:
    """``setpoints`` with what depends on ``autopilot``, the mock and an external one alike.

    The thrust meaning: PX4 reads the thrust field as normalised collective thrust, ArduCopter
    (GUID_OPTIONS 0) as a climb-rate demand, 0.5 holding the height. The drag feed-forward and
    the speed and side-slip P, left at their defaults (the PX4 SIH airframe's), become ArduCopter
    SITL's for ardupilot.
    """
    from vehicle.setpoints import SetpointConfig

    if autopilot == "ardupilot":
        changes: dict[str, Any] = {}
        if setpoints.thrust_mode != "climb_rate":
            changes.update(thrust_mode="climb_rate", hover_thrust=0.5)
        if setpoints.drag_ff_1_s == SetpointConfig().drag_ff_1_s:
            changes["drag_ff_1_s"] = ARDUCOPTER_SITL_DRAG_FF_1_S
        for key in ("speed_p_gain_1_s", "lateral_speed_p_gain_1_s"):
            if getattr(setpoints, key) == getattr(SetpointConfig(), key):
                changes[key] = ARDUCOPTER_SPEED_P_1_S
        return dataclasses.replace(setpoints, **changes) if changes else setpoints
    if autopilot == "px4" and setpoints.thrust_mode != "collective":
        return dataclasses.replace(setpoints, thrust_mode="collective")
    return setpoints


def start_mock(autopilot: str, gcs: bool = False, estimate_errors: str = "none") -> MockProcess:
    """Start the mock autopilot in its own process on a free loopback endpoint (``gcs``: with a
    ground-station port it forwards to the companion link).

    In-process, the mock's 250 Hz physics thread would share the daemon's interpreter lock and
    show up as tick jitter that a real autopilot would never cause.
    """
    from vehicle.mock.config import MockConfig
    from vehicle.mock.process import MockProcess

    config = MockConfig(
        autopilot=autopilot,
        url=_free_mock_url(autopilot),
        ekf_ready_s=0.5,
        gcs_port=0 if gcs else None,
        estimate_errors=estimate_errors,
    )
    return MockProcess(config).start()


def _free_mock_url(autopilot: str) -> str:
    """A free loopback endpoint for the mock: PX4 sends to a UDP port, ArduCopter listens on TCP."""
    if autopilot == "px4":
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            return f"udpout://127.0.0.1:{s.getsockname()[1]}"
    return "tcpin://127.0.0.1:0"


def make_pilot(cfg: DaemonConfig, path: Path) -> PilotModel:
    """The simulated pilot of ``cfg.sim`` on ``path``."""
    from sim.pilot import PilotModel, profile

    return PilotModel(
        profile(cfg.sim.pilot_profile),
        cfg.sim.seed,
        path=path,
        dt_s=cfg.control.period_s,
        speed_max_m_s=cfg.engine.speed_max_m_s,
        yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
        climb_rate_max_m_s=cfg.setpoints.max_climb_rate_m_s,
    )


def not_ready_reason(cfg: DaemonConfig, row: dict[str, Any], link: VehicleLink) -> str | None:
    """Why the daemon did not become READY (link up, armed, stick usable), in words."""
    from daemon.firstrun import never_centred_message, no_joystick_message

    if not row:
        return None
    if not row.get("stick_connected") and cfg.joystick.source == "mavlink":
        return (
            f"no MANUAL_CONTROL from the ground station {cfg.joystick.gcs_system_id}/"
            f"{cfg.joystick.gcs_component_id} reached the companion link: does the autopilot "
            "forward the ground station's link (PX4: MAV_<n>_FORWARD on both instances) and does "
            "the ground station send its heartbeat?"
        )
    if not row.get("stick_connected"):
        from daemon.joystick import describe_joysticks

        return no_joystick_message(cfg.joystick.device, describe_joysticks())
    if not row.get("stick_usable"):
        stick = (row["stick_speed"], row["stick_yaw"], row["stick_climb"])
        return never_centred_message(stick, cfg.control.centre_tolerance)
    if not row.get("armed"):
        said = link.telemetry.status_text
        return "the vehicle disarmed" + (f": the autopilot says {said!r}" if said else "")
    return None


class _Flight:
    """One sim flight's running Service and its helpers: wait for a condition, say a status line.

    ``fly`` reads as its steps (take off, wait for READY, engage, fly, disengage and land), each
    a method here.
    """

    def __init__(
        self,
        cfg: DaemonConfig,
        link: VehicleLink,
        service: Service,
        stop: asyncio.Event,
        status: bool,
        remote_pilot: bool,
    ) -> None:
        #: the simulated pilot flies behind a ground station (its stick is not the daemon's)
        self.remote_pilot = remote_pilot
        self.cfg = cfg
        self.link = link
        self.service = service
        self.stop = stop
        self.status = status
        self.last_row: dict[str, Any] = {}
        service.listeners.append(self.last_row.update)  # for saying why READY does not come
        self.loop_task = asyncio.create_task(service.run(stop), name="service")

    async def until(self, pred: Callable[[], bool], timeout_s: float, what: str) -> None:
        """Wait (polling every 50 ms) for ``pred()``; RuntimeError naming ``what`` on timeout or
        if the service stopped."""
        end = time.monotonic() + timeout_s
        while not pred():
            if self.loop_task.done():
                self.loop_task.result()
                raise RuntimeError(f"service stopped while waiting for {what}")
            if self.stop.is_set():
                raise asyncio.CancelledError
            if time.monotonic() > end:
                raise RuntimeError(f"timed out after {timeout_s:g} s waiting for {what}")
            await asyncio.sleep(0.05)

    def line(self, text: str) -> None:
        """A status line on stderr (rewritten in place on a terminal)."""
        if self.status:
            print(
                f"\r\x1b[K{text}" if sys.stderr.isatty() else text,
                file=sys.stderr,
                end="" if sys.stderr.isatty() else "\n",
                flush=True,
            )

    async def take_off(self) -> None:
        """Wait for a healthy autopilot, arm, take off and wait for the hover at altitude."""
        link, alt = self.link, self.cfg.sim.takeoff_alt_m
        await link.wait_healthy(timeout_s=60.0)
        self.line("autopilot healthy: arming and taking off")
        from daemon.firstrun import arm_or_explain

        await arm_or_explain(link)
        await link.takeoff(alt)
        await link.wait_for(
            lambda t: (
                t.in_air and abs(t.relative_altitude_m - alt) < 0.3 and t.flight_mode != "TAKEOFF"
            ),
            timeout_s=60.0,
            what=f"hover at {alt} m",
        )

    async def wait_ready(self) -> None:
        """Wait for the daemon's READY; the error says why it did not come."""
        from daemon.statemachine import State

        sm = self.service.sm
        try:
            await self.until(
                lambda: sm.mode.state is State.READY or sm.mode.flying_pilot, 10.0, "READY"
            )
        except RuntimeError as exc:
            reason = not_ready_reason(self.cfg, self.last_row, self.link)
            raise RuntimeError(reason or str(exc)) from exc

    async def engage(self, simulated: SimulatedHand | None, timeout_s: float = 120.0) -> None:
        """The pilot engages (the simulated one presses; a real one is asked to); waits (at most
        ``timeout_s``) until offboard runs. The daemon engages once the vehicle has settled
        (``daemon.engage``)."""
        from daemon.statemachine import OFFBOARD_STATES

        service = self.service
        engaged = lambda: service.sm.mode.state in OFFBOARD_STATES and service._offboard_started  # noqa: E731
        if simulated is None:
            if not self.cfg.control.auto_engage:
                self.line("ready: hold the engage button to start offboard")
            await self.until(engaged, timeout_s, "offboard")
            return
        end = time.monotonic() + timeout_s
        stats = service.stats
        while not engaged():
            refusals = stats.engage_refusals
            simulated.press("engage")
            # a press the daemon refused (the vehicle did not settle in engage_wait_s): again
            await self.until(
                lambda r=refusals: engaged() or stats.engage_refusals > r,
                end - time.monotonic(),
                "offboard",
            )

    def handed_back(self) -> bool:
        """Whether the pilot must centre and engage again: control was handed back (READY), or,
        behind a ground station, the daemon is not flying the pilot's stick while the link is up
        (a hover or a release for a lost stick, which the pilot sees on its screen; a state it
        may pass through between two polls here)."""
        from daemon.statemachine import State

        mode = self.service.sm.mode
        if mode.state is State.READY:
            return True
        return self.remote_pilot and not mode.flying_pilot and self.link.telemetry.connected

    async def reengage(self, simulated: SimulatedHand) -> None:
        """Control was handed back (a failsafe): the simulated pilot centres and engages again."""
        service = self.service
        simulated.centre()
        await asyncio.sleep(0.1)
        simulated.press("engage")
        with contextlib.suppress(RuntimeError):
            await self.until(lambda: service.sm.mode.flying_pilot, 3.0, "re-engage")
        if service.sm.mode.flying_pilot:
            simulated.resume()
            service.stats.reengagements += 1
            self.line(f"re-engaged after a failsafe ({service.stats.reengagements})")

    def status_line(self, t_end: float, now: float) -> None:
        """The live line: flight time, state, ticks, setpoints, misses, position."""
        st, duration = self.service.stats, self.cfg.sim.duration_s
        pos = self.link.telemetry.state.pos_ned_m
        self.line(
            f"t={duration - (t_end - now):5.1f}s {st.state:<15} ticks={st.ticks} "
            f"sent={st.setpoints_sent} "
            f"misses={st.deadline_misses} pos=({pos[0]:+.2f},{pos[1]:+.2f},{pos[2]:+.2f})"
        )

    async def fly_offboard(
        self, simulated: SimulatedHand | None, finished: Callable[[], bool] | None = None
    ) -> None:
        """``sim.duration_s`` of offboard flight (re-engaging after a failsafe), status lines;
        it ends early once ``finished()`` (a callable, optional) returns True."""

        t_end = time.monotonic() + self.cfg.sim.duration_s
        next_status = 0.0
        while time.monotonic() < t_end and not self.stop.is_set():
            if finished is not None and finished():
                break
            if self.loop_task.done():
                self.loop_task.result()
                break
            now = time.monotonic()
            if simulated is not None and self.handed_back():
                await self.reengage(simulated)
                continue
            if now >= next_status:
                self.status_line(t_end, now)
                next_status = now + (0.5 if sys.stderr.isatty() else 5.0)
            await asyncio.sleep(0.05)
        if self.status and sys.stderr.isatty():
            print(file=sys.stderr)

    async def disengage_and_land(self, simulated: SimulatedHand | None) -> None:
        """The simulated pilot centres and disengages (a person's flight is handed back by the
        daemon itself); then the vehicle lands.

        Offboard ends before the land command: the service's shutdown stops an offboard still
        running, and that stop (PX4 Hold, ArduCopter BRAKE) after the land command took the
        landing back, leaving the vehicle hovering in Hold, never disarmed."""
        sm = self.service.sm
        if simulated is not None:
            simulated.centre()
            await asyncio.sleep(0.1)
            if sm.mode.flying_pilot:
                simulated.press("engage")
                await self.until(lambda: not sm.mode.offboard, 5.0, "disengage")
        await self.service.hand_back()
        await asyncio.sleep(0.2)
        if self.link.telemetry.in_air and self.link.telemetry.connected:
            await self.link.land()

    async def finish(self) -> None:
        """Stop the service and wait for its loop to end."""
        self.stop.set()
        await asyncio.wait_for(self.loop_task, 10.0)


async def fly(
    cfg: DaemonConfig,
    link: VehicleLink,
    stick: Any,
    *,
    simulated: SimulatedHand | None = None,
    trace: FlightTrace | None = None,
    stop: asyncio.Event | None = None,
    status: bool = True,
    service_hook: Callable[[Service], None] | None = None,
    hovering: asyncio.Event | None = None,
    status_dir: str | None = None,
    finished: Callable[[], bool] | None = None,
    engage_timeout_s: float = 120.0,
    worker: InferenceWorker | None = None,
    faults: FaultPlan | None = None,
    assist: bool = True,
) -> Service:
    """Arm, take off, engage, fly ``cfg.sim.duration_s`` in offboard, disengage, land; returns the
    Service.

    ``stick`` is any stick source the service polls (the joystick reader, the ground stick, a
    simulated pilot's hand, which is then ``simulated`` too).

    ``hovering`` (an ``asyncio.Event``) is set once the vehicle hovers at take-off altitude and
    the daemon is READY: the moment a pilot may engage. ``finished`` (a callable) ends the
    offboard flight early once it returns True (`teleopd study`: the laps are flown), and
    ``engage_timeout_s`` is how long a pilot may take to engage; ``worker``, an inference
    worker already started (it loads its kernels while the vehicle takes off); ``faults``, the
    lab's fault plan for the service (``lab.faultplan``). ``assist``
    False: the simulated pilot switches the assistance off once engaged (the raw stick flown).
    """
    from daemon.app import Service

    stop = stop or asyncio.Event()
    service = Service(cfg, link, stick, status_dir=status_dir, worker=worker, faults=faults)
    service.stats.trace_limit = TIMING_TRACE_TICKS  # the lab's benchmarks read the traces
    if trace is not None:
        service.listeners.append(trace.listener)
    if service_hook is not None:
        service_hook(service)
    remote_pilot = simulated is not None and stick is not simulated
    flight = _Flight(cfg, link, service, stop, status, remote_pilot)
    try:
        await flight.take_off()
        await flight.wait_ready()
        if hovering is not None:
            hovering.set()
        await flight.engage(simulated, engage_timeout_s)
        if not assist and simulated is not None:
            simulated.press("assist_toggle")
            await flight.until(lambda: not service.sm.mode.assist, 5.0, "assistance off")
        # the course starts where offboard did (the vehicle may have drifted before it settled),
        # for the daemon's estimate and for the simulator's truth alike
        origin = link.telemetry.state.pos_ned_m.copy()
        truth_origin = true_position_ned_m(link)
        if simulated is not None:
            sees = getattr(simulated, "telemetry", None)  # a pilot that sees the truth: its own
            simulated.fly_from(sees().state.pos_ned_m.copy() if sees is not None else origin)
        if trace is not None:
            trace.origin, trace.truth_origin = origin, truth_origin
        await flight.fly_offboard(simulated, finished)
        if trace is not None:
            trace.origin = trace.truth_origin = None
        await flight.disengage_and_land(simulated)
    finally:
        await flight.finish()
    return service
