"""`teleopd sim`: the embedded default, end to end: mock autopilot + simulated pilot + the daemon
over loopback.

The mock autopilot (``vehicle.mock.MockAutopilot``, in its own process) or an external
autopilot (``--external URL``, e.g. PX4 or ArduCopter SITL) is flown by the real daemon
(``daemon.app.Service``) through the real MAVSDK link. The sim waits for a position
estimate, arms, takes off, has the pilot press engage (offboard starts), flies the
pilot's path for ``--duration`` seconds, disengages and lands. The pilot is the
simulated one (``sim.pilot``) or, with ``--joystick``, a real stick (engage with its
button, or ``--auto-engage``). A live status line goes to stderr; the closing summary
(ticks, setpoints sent, deadline misses, path error, the JSE of the stick and of the command
flown on the stick's alpha, as the flight report gives them, so the summary shows what the
assistance did, how well the vehicle held the selected speed, height and yaw rate, and how long
the engage press waited for a settled vehicle) too, and ``--json`` prints it as the last stdout
line: ``{"ticks", "setpoints_sent", "deadline_misses", "path_rms_m", "jse_stick",
"jse_command", "speed_ratio", "height_std_m", "yaw_rate_gain", "yaw_rate_delay_ms",
"engage_wait_s"}`` (``SUMMARY_KEYS``; speed ratio to yaw-rate delay from the offboard pilot
ticks, ``sim.flight_metrics``, null when a flight gives no value, e.g. no turn; the wait from
``daemon.engage``), the same against the mock and an external autopilot.

``--autopilot`` (or ``sim.autopilot``) sets what depends on the flavour: the thrust meaning
of the setpoints is ``collective`` for PX4 and ``climb_rate`` for ArduCopter (GUID_OPTIONS 0,
the default of the mock and of a fresh SITL), with the mock or ``--external`` alike, and a
drag feed-forward left at its default (PX4 SIH's) becomes ArduCopter SITL's.

Exit codes: 0 flown, 1 runtime failure (no autopilot, refused arming, ...), 2 bad config.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import math
import os
import sys
import time
from typing import Any

DEFAULT_PX4_PORT = 14540


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of the sim."""
    parser.add_argument(
        "--config", default=None, help="config file (default: the embedded configs/sim.yaml)"
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="seconds of offboard flight (default: sim.duration_s)",
    )
    parser.add_argument(
        "--joystick",
        action="store_true",
        help="fly with a real joystick instead of the simulated pilot",
    )
    parser.add_argument(
        "--stick",
        choices=("usb", "mavlink"),
        default="usb",
        help="usb: the pilot's stick is read on this computer (default); mavlink: a simulated "
        "ground station sends it as MANUAL_CONTROL over UDP through a radio model to the "
        "autopilot, which forwards it to the daemon (joystick.source: mavlink)",
    )
    parser.add_argument(
        "--radio",
        choices=("sik", "wifi", "ideal"),
        default="sik",
        help="with --stick mavlink: the radio model (sik: 57600 baud SiK, 25 Hz, 5 %% loss in "
        "bursts, 40 ms jitter; wifi; ideal)",
    )
    parser.add_argument(
        "--gcs-url",
        default=None,
        metavar="URL",
        help="with --stick mavlink and --external: the autopilot's ground-station link, "
        "udp://127.0.0.1:PORT (PX4 SITL instance N: 18570+N) or tcp://127.0.0.1:PORT "
        "(ArduCopter SITL instance N: serial 0, 5760+10N, with the link on serial 1, 5762+10N)",
    )
    parser.add_argument(
        "--external",
        metavar="URL",
        default=None,
        help="fly an autopilot that is already running (e.g. udpin://127.0.0.1:14540) instead "
        "of the mock",
    )
    parser.add_argument(
        "--autopilot",
        choices=("px4", "ardupilot"),
        default=None,
        help="autopilot flavour (default: sim.autopilot); also sets the thrust meaning "
        "(collective for px4, climb_rate for ardupilot's GUID_OPTIONS 0) and, left at its "
        "default, the drag feed-forward",
    )
    parser.add_argument(
        "--auto-engage",
        action="store_true",
        help="engage offboard without a button once ready and centred",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the summary as JSON on the last stdout line"
    )
    parser.add_argument("--quiet", action="store_true", help="no live status line")
    parser.add_argument(
        "--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING", "ERROR")
    )
    parser.epilog = (
        "Exit codes: 0 flown, 1 runtime failure, 2 bad config or usage, 130 second SIGINT."
    )


def resolve_config(args: argparse.Namespace) -> Any:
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
        from daemon.simgcs import parse_ground_url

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
    return dataclasses.replace(cfg, sim=sim, control=control, setpoints=setpoints, link=link)


#: ArduCopter SITL's drag per kg at the sim's speeds (vehicle.dynamics.arducopter_sitl:
#: 0.175 + 0.051 |v| at about 0.5-1 m/s)
ARDUCOPTER_SITL_DRAG_FF_1_S = 0.22
#: ArduCopter's speed and side-slip P (1/s): its estimate is clean, so the 2/s that PX4's estimate
#: errors call for (issue 23) only made the ArduPilot mock's side-slip cleaner than SITL's
ARDUCOPTER_SPEED_P_1_S = 1.0


def thrust_meaning_for(autopilot: str, setpoints: Any) -> Any:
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


def start_mock(autopilot: str, gcs: bool = False) -> Any:
    """Start the mock autopilot in its own process on a free loopback endpoint (``gcs``: with a
    ground-station port it forwards to the companion link)."""
    from daemon.mockproc import MockProcess

    return MockProcess(autopilot, gcs=gcs)


@dataclasses.dataclass
class FlightTrace:
    """What the summary needs, collected from the service's per-tick rows during offboard."""

    path: Any
    origin: Any = None
    positions_ne_m: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    yaw_stick: list[float] = dataclasses.field(default_factory=list)
    #: the yaw the tick flew, in stick units (the selection, or the stick where it flew raw)
    yaw_command: list[float] = dataclasses.field(default_factory=list)
    #: per offboard pilot tick: vn, ve, down, yaw, selected speed, selected yaw rate
    tracking: list[tuple[float, float, float, float, float, float]] = dataclasses.field(
        default_factory=list
    )

    def listener(self, row: dict[str, Any]) -> None:
        """Service listener (runs inside the tick, so it only appends): position and yaw stick in
        offboard."""
        if self.origin is None or not str(row["state"]).startswith("OFFBOARD"):
            return
        self.positions_ne_m.append(
            (row["veh_n_m"] - self.origin[0], row["veh_e_m"] - self.origin[1])
        )
        stick_yaw = float(row["stick_yaw"])
        selected_yaw = float(row.get("sel_yaw", float("nan")))
        self.yaw_stick.append(stick_yaw)
        self.yaw_command.append(selected_yaw if math.isfinite(selected_yaw) else stick_yaw)
        if row.get("sp_kind") == "pilot" and "act_speed_m_s" in row:
            self.tracking.append(
                (
                    row["veh_vn_m_s"],
                    row["veh_ve_m_s"],
                    row["veh_d_m"],
                    row["veh_yaw_rad"],
                    row["act_speed_m_s"],
                    row["act_yaw_rate_rad_s"],
                )
            )

    def tracking_figures(self, period_s: float) -> dict[str, float | None]:
        """Speed ratio, height std, yaw-rate gain and delay of the offboard pilot ticks."""
        import numpy as np

        from sim.flight_metrics import tracking_figures

        keys = ("speed_ratio", "height_std_m", "yaw_rate_gain", "yaw_rate_delay_ms")
        if len(self.tracking) < 20:
            return dict.fromkeys(keys)
        a = np.array(self.tracking, dtype=float)
        figures = tracking_figures(a[:, 0:2], a[:, 2], a[:, 3], a[:, 4], a[:, 5], period_s)
        digits = {"yaw_rate_delay_ms": 0}
        return {
            k: (round(v, digits.get(k, 4)) if math.isfinite(v) else None)
            for k, v in figures.items()
        }

    def distances_m(self) -> Any:
        """Distance to the path of every recorded position."""
        import numpy as np

        if not self.positions_ne_m:
            return np.zeros(0)
        return np.array([float(self.path.distance_to(np.array(p))) for p in self.positions_ne_m])


#: the closing summary's keys, in order (the same against the mock and an external autopilot)
SUMMARY_KEYS = (
    "ticks",
    "setpoints_sent",
    "deadline_misses",
    "path_rms_m",
    "jse_stick",
    "jse_command",
    "speed_ratio",
    "height_std_m",
    "yaw_rate_gain",
    "yaw_rate_delay_ms",
    "engage_wait_s",
)


def summary(stats: Any, trace: FlightTrace, period_s: float) -> dict[str, Any]:
    """The closing summary: ticks, setpoints sent, deadline misses, path RMS error, the stick's
    and the command's JSE (on the stick's alpha)."""
    import numpy as np

    from intent.metrics import path_rms_m, stick_and_command_jse

    jse_stick, jse_command = (
        stick_and_command_jse(np.asarray(trace.yaw_stick), np.asarray(trace.yaw_command), period_s)
        if len(trace.yaw_stick) > 10
        else (0.0, 0.0)
    )
    return {
        "ticks": stats.ticks,
        "setpoints_sent": stats.setpoints_sent,
        "deadline_misses": stats.deadline_misses,
        "path_rms_m": round(path_rms_m(trace.distances_m()), 4),
        "jse_stick": round(float(jse_stick), 4),
        "jse_command": round(float(jse_command), 4),
        **trace.tracking_figures(period_s),
        "engage_wait_s": round(stats.engage_wait_s, 2),
    }


def not_ready_reason(cfg: Any, row: dict[str, Any], link: Any) -> str | None:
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
        self, cfg: Any, link: Any, service: Any, stop: Any, status: bool, remote_pilot: bool
    ) -> None:
        import asyncio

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

    async def until(self, pred: Any, timeout_s: float, what: str) -> None:
        """Wait (polling every 50 ms) for ``pred()``; RuntimeError naming ``what`` on timeout or
        if the service stopped."""
        import asyncio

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

    async def engage(self, simulated: Any, timeout_s: float = 120.0) -> None:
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

    async def reengage(self, simulated: Any) -> None:
        """Control was handed back (a failsafe): the simulated pilot centres and engages again."""
        import asyncio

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

    async def fly_offboard(self, simulated: Any, finished: Any = None) -> None:
        """``sim.duration_s`` of offboard flight (re-engaging after a failsafe), status lines;
        it ends early once ``finished()`` (a callable, optional) returns True."""
        import asyncio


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

    async def disengage_and_land(self, simulated: Any) -> None:
        """The simulated pilot centres and disengages; then the vehicle lands."""
        import asyncio

        sm = self.service.sm
        if simulated is not None:
            simulated.centre()
            await asyncio.sleep(0.1)
            if sm.mode.flying_pilot:
                simulated.press("engage")
                await self.until(lambda: not sm.mode.offboard, 5.0, "disengage")
        await asyncio.sleep(0.2)
        if self.link.telemetry.in_air and self.link.telemetry.connected:
            await self.link.land()

    async def finish(self) -> None:
        """Stop the service and wait for its loop to end."""
        import asyncio

        self.stop.set()
        await asyncio.wait_for(self.loop_task, 10.0)


async def fly(
    cfg: Any,
    link: Any,
    stick: Any,
    *,
    simulated: Any = None,
    trace: FlightTrace | None = None,
    stop: Any = None,
    status: bool = True,
    service_hook: Any = None,
    hovering: Any = None,
    status_dir: str | None = None,
    finished: Any = None,
    engage_timeout_s: float = 120.0,
    worker: Any = None,
) -> Any:
    """Arm, take off, engage, fly ``cfg.sim.duration_s`` in offboard, disengage, land; returns the
    Service.

    ``hovering`` (an ``asyncio.Event``) is set once the vehicle hovers at take-off altitude and
    the daemon is READY: the moment a pilot may engage. ``finished`` (a callable) ends the
    offboard flight early once it returns True (`teleopd study`: the laps are flown), and
    ``engage_timeout_s`` is how long a pilot may take to engage; ``worker``, an inference
    worker already started (it loads its kernels while the vehicle takes off).
    """
    import asyncio

    from daemon.app import Service

    stop = stop or asyncio.Event()
    service = Service(cfg, link, stick, status_dir=status_dir, worker=worker)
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
        # the course starts where offboard did (the vehicle may have drifted before it settled)
        origin = link.telemetry.state.pos_ned_m.copy()
        if simulated is not None:
            simulated.fly_from(origin)
        if trace is not None:
            trace.origin = origin
        await flight.fly_offboard(simulated, finished)
        if trace is not None:
            trace.origin = None
        await flight.disengage_and_land(simulated)
    finally:
        await flight.finish()
    return service


async def _main(cfg: Any, args: argparse.Namespace) -> dict[str, Any]:
    import asyncio

    from daemon.app import install_signal_handlers, route_mavsdk_logs
    from daemon.commands.status import status_dir
    from daemon.simpilot import SimulatedPilotStick
    from sim.paths import make_path
    from vehicle.link import VehicleLink

    route_mavsdk_logs()
    stop = asyncio.Event()
    remove = install_signal_handlers(stop)
    mock = None
    try:
        ground = args.stick == "mavlink"
        gcs_link = None
        if args.external is not None:  # resolve_config has set (and checked) the link's URL
            if ground:
                from daemon.simgcs import GroundLink

                if args.gcs_url is None:
                    raise RuntimeError(
                        "--stick mavlink with --external needs --gcs-url (PX4 SITL instance N: "
                        "udp://127.0.0.1:18570+N; ArduCopter: tcp://127.0.0.1:5760+10N)"
                    )
                # before the link: ArduCopter SITL boots only once its serial 0 has a client
                gcs_link = GroundLink(args.gcs_url)
        else:
            mock = start_mock(cfg.sim.autopilot, gcs=ground)
            cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=mock.client_url))
            if ground:
                from daemon.simgcs import GroundLink

                gcs_link = GroundLink(mock.gcs_port)
        path = make_path(cfg.sim.path)
        trace = FlightTrace(path)
        async with VehicleLink(cfg.link) as link:
            if ground:
                from daemon.commands.sim_ground import fly_ground_stick, ground_summary

                flight = await fly_ground_stick(
                    cfg,
                    link,
                    gcs_link,
                    trace,
                    radio=args.radio,
                    use_joystick=args.joystick,
                    stop=stop,
                    status=not args.quiet,
                    status_dir=status_dir(dict(os.environ)),
                )
                return ground_summary(flight, trace, cfg.control.period_s)
            if args.joystick:
                from daemon.joystick import JoystickReader

                stick = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
                if not stick.connected:  # say so now, not after the take-off's timeouts
                    from daemon.firstrun import no_joystick_message
                    from daemon.joystick import describe_joysticks

                    raise RuntimeError(
                        no_joystick_message(cfg.joystick.device, describe_joysticks())
                    )
                simulated = None
            else:
                pilot = make_pilot(cfg, path)
                simulated = stick = SimulatedPilotStick(pilot, lambda: link.telemetry)
            service = await fly(
                cfg,
                link,
                stick,
                simulated=simulated,
                trace=trace,
                stop=stop,
                status=not args.quiet,
                status_dir=status_dir(dict(os.environ)),
            )
        return summary(service.stats, trace, cfg.control.period_s)
    finally:
        remove()
        if mock is not None:
            mock.stop()


def make_pilot(cfg: Any, path: Any) -> Any:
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


def run(args: argparse.Namespace) -> int:
    """Fly the sim; print the summary (and JSON with --json)."""
    import asyncio
    import logging

    from daemon.config import ConfigError

    try:
        cfg = resolve_config(args)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return 2
    logging.basicConfig(
        level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    logging.getLogger("teleopd").setLevel(args.log_level)
    try:
        result = asyncio.run(_main(cfg, args))
    except (RuntimeError, OSError) as exc:
        print(f"teleopd sim: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:
        from vehicle.link import VehicleError

        if isinstance(exc, VehicleError):
            print(f"teleopd sim: {exc.reason}", file=sys.stderr)
            return 1
        raise
    width = max(len(k) for k in result)
    print("teleopd sim summary", file=sys.stderr)
    for key, value in result.items():
        print(f"  {key:<{width}}  {value}", file=sys.stderr)
    if args.json:
        print(json.dumps(result))
    return 0
