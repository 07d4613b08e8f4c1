"""`teleopd sim`: the embedded default, end to end: mock autopilot + simulated pilot + the daemon
over loopback.

The mock autopilot (``vehicle.mock.MockAutopilot``, in its own process) or an external
autopilot (``--external URL``, e.g. PX4 or ArduCopter SITL) is flown by the real daemon
(``daemon.app.Service``) through the real MAVSDK link. The sim waits for a position
estimate, arms, takes off, has the pilot press engage (offboard starts), flies the
pilot's path for ``--duration`` seconds, disengages and lands. The pilot is the
simulated one (``sim.pilot``) or, with ``--joystick``, a real stick (engage with its
button, or ``--auto-engage``). A live status line goes to stderr; the closing summary
(ticks, setpoints sent, deadline misses, path error, JSE, and how well the vehicle held the
selected speed, height and yaw rate) too, and ``--json`` prints it as the last stdout line:
``{"ticks", "setpoints_sent", "deadline_misses", "path_rms_m", "jse", "speed_ratio",
"height_std_m", "yaw_rate_gain", "yaw_rate_delay_ms"}`` (the last four from the offboard pilot
ticks, ``sim.flight_metrics``; null when a flight gives no value, e.g. no turn).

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
    control = cfg.control
    if args.auto_engage:
        control = dataclasses.replace(control, auto_engage=True)
    setpoints = thrust_meaning_for(sim.autopilot, cfg.setpoints)
    return dataclasses.replace(cfg, sim=sim, control=control, setpoints=setpoints)


#: ArduCopter SITL's drag per kg at the sim's speeds (vehicle.dynamics.arducopter_sitl:
#: 0.175 + 0.051 |v| at about 0.5-1 m/s)
ARDUCOPTER_SITL_DRAG_FF_1_S = 0.22


def thrust_meaning_for(autopilot: str, setpoints: Any) -> Any:
    """``setpoints`` with what depends on ``autopilot``, the mock and an external one alike.

    The thrust meaning: PX4 reads the thrust field as normalised collective thrust, ArduCopter
    (GUID_OPTIONS 0) as a climb-rate demand, 0.5 holding the height. The drag feed-forward:
    left at its default (the PX4 SIH airframe's), it becomes ArduCopter SITL's for ardupilot.
    """
    from vehicle.setpoints import SetpointConfig

    if autopilot == "ardupilot":
        changes: dict[str, Any] = {}
        if setpoints.thrust_mode != "climb_rate":
            changes.update(thrust_mode="climb_rate", hover_thrust=0.5)
        if setpoints.drag_ff_1_s == SetpointConfig().drag_ff_1_s:
            changes["drag_ff_1_s"] = ARDUCOPTER_SITL_DRAG_FF_1_S
        return dataclasses.replace(setpoints, **changes) if changes else setpoints
    if autopilot == "px4" and setpoints.thrust_mode != "collective":
        return dataclasses.replace(setpoints, thrust_mode="collective")
    return setpoints


def start_mock(autopilot: str) -> Any:
    """Start the mock autopilot in its own process on a free loopback endpoint."""
    from daemon.mockproc import MockProcess

    return MockProcess(autopilot)


@dataclasses.dataclass
class FlightTrace:
    """What the summary needs, collected from the service's per-tick rows during offboard."""

    path: Any
    origin: Any = None
    positions_ne_m: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    yaw_stick: list[float] = dataclasses.field(default_factory=list)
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
        self.yaw_stick.append(float(row["stick_yaw"]))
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
        import math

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


def summary(stats: Any, trace: FlightTrace, period_s: float) -> dict[str, Any]:
    """The closing summary: ticks, setpoints sent, deadline misses, path RMS error, JSE."""
    import numpy as np

    from intent.metrics import path_rms_m, steering_entropy

    jse = (
        steering_entropy(np.asarray(trace.yaw_stick), period_s)
        if len(trace.yaw_stick) > 10
        else 0.0
    )
    return {
        "ticks": stats.ticks,
        "setpoints_sent": stats.setpoints_sent,
        "deadline_misses": stats.deadline_misses,
        "path_rms_m": round(path_rms_m(trace.distances_m()), 4),
        "jse": round(float(jse), 4),
        **trace.tracking_figures(period_s),
    }


def not_ready_reason(cfg: Any, row: dict[str, Any], link: Any) -> str | None:
    """Why the daemon did not become READY (link up, armed, stick usable), in words."""
    from daemon.firstrun import never_centred_message, no_joystick_message

    if not row:
        return None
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
    from daemon.firstrun import arm_or_explain
    from daemon.statemachine import OFFBOARD_STATES, State

    stop = stop or asyncio.Event()
    service = Service(cfg, link, stick, status_dir=status_dir, worker=worker)
    last_row: dict[str, Any] = {}
    service.listeners.append(last_row.update)  # for saying why READY does not come
    if trace is not None:
        service.listeners.append(trace.listener)
    if service_hook is not None:
        service_hook(service)
    loop_task = asyncio.create_task(service.run(stop), name="service")

    async def until(pred, timeout_s: float, what: str) -> None:
        end = time.monotonic() + timeout_s
        while not pred():
            if loop_task.done():
                loop_task.result()
                raise RuntimeError(f"service stopped while waiting for {what}")
            if stop.is_set():
                raise asyncio.CancelledError
            if time.monotonic() > end:
                raise RuntimeError(f"timed out after {timeout_s:g} s waiting for {what}")
            await asyncio.sleep(0.05)

    def line(text: str) -> None:
        if status:
            print(
                f"\r\x1b[K{text}" if sys.stderr.isatty() else text,
                file=sys.stderr,
                end="" if sys.stderr.isatty() else "\n",
                flush=True,
            )

    try:
        await link.wait_healthy(timeout_s=60.0)
        line("autopilot healthy: arming and taking off")
        await arm_or_explain(link)
        await link.takeoff(cfg.sim.takeoff_alt_m)
        alt = cfg.sim.takeoff_alt_m
        await link.wait_for(
            lambda t: (
                t.in_air and abs(t.relative_altitude_m - alt) < 0.3 and t.flight_mode != "TAKEOFF"
            ),
            timeout_s=60.0,
            what=f"hover at {alt} m",
        )
        try:
            await until(
                lambda: service.sm.mode.state is State.READY or service.sm.mode.flying_pilot,
                10.0,
                "READY",
            )
        except RuntimeError as exc:
            raise RuntimeError(not_ready_reason(cfg, last_row, link) or str(exc)) from exc
        origin = link.telemetry.state.pos_ned_m.copy()
        if hovering is not None:
            hovering.set()
        if simulated is not None:
            simulated.press("engage")
        elif not cfg.control.auto_engage:
            line("ready: hold the engage button to start offboard")
        await until(
            lambda: service.sm.mode.state in OFFBOARD_STATES and service._offboard_started,
            engage_timeout_s,
            "offboard",
        )
        if simulated is not None:
            simulated.fly_from(origin)
        if trace is not None:
            trace.origin = origin
        t_end = time.monotonic() + cfg.sim.duration_s
        next_status = 0.0
        while time.monotonic() < t_end and not stop.is_set():
            if finished is not None and finished():
                break
            if loop_task.done():
                loop_task.result()
                break
            now = time.monotonic()
            if simulated is not None and service.sm.mode.state is State.READY:
                # control was handed back (a failsafe); a pilot centres the stick and engages again
                simulated.centre()
                await asyncio.sleep(0.1)
                simulated.press("engage")
                with contextlib.suppress(RuntimeError):
                    await until(lambda: service.sm.mode.flying_pilot, 3.0, "re-engage")
                if service.sm.mode.flying_pilot:
                    simulated.resume()
                    service.stats.reengagements += 1
                    line(f"re-engaged after a failsafe ({service.stats.reengagements})")
                continue
            if now >= next_status:
                st = service.stats
                pos = link.telemetry.state.pos_ned_m
                line(
                    f"t={cfg.sim.duration_s - (t_end - now):5.1f}s {st.state:<15} ticks={st.ticks} "
                    f"sent={st.setpoints_sent} "
                    f"misses={st.deadline_misses} pos=({pos[0]:+.2f},{pos[1]:+.2f},{pos[2]:+.2f})"
                )
                next_status = now + (0.5 if sys.stderr.isatty() else 5.0)
            await asyncio.sleep(0.05)
        if status and sys.stderr.isatty():
            print(file=sys.stderr)
        if trace is not None:
            trace.origin = None
        if simulated is not None:
            simulated.centre()
            await asyncio.sleep(0.1)
            if service.sm.mode.flying_pilot:
                simulated.press("engage")
                await until(lambda: not service.sm.mode.offboard, 5.0, "disengage")
        await asyncio.sleep(0.2)
        if link.telemetry.in_air and link.telemetry.connected:
            await link.land()
    finally:
        stop.set()
        await asyncio.wait_for(loop_task, 10.0)
    return service


async def _main(cfg: Any, args: argparse.Namespace) -> dict[str, Any]:
    import asyncio

    from daemon.app import install_signal_handlers, route_mavsdk_logs
    from daemon.commands.status import status_dir
    from daemon.simpilot import SimulatedPilotStick
    from sim.paths import make_path
    from sim.pilot import PilotModel, profile
    from vehicle.link import VehicleLink

    route_mavsdk_logs()
    stop = asyncio.Event()
    remove = install_signal_handlers(stop)
    mock = None
    try:
        if args.external:
            url = args.external
        else:
            mock = start_mock(cfg.sim.autopilot)
            url = mock.client_url
        cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=url))
        path = make_path(cfg.sim.path)
        trace = FlightTrace(path)
        async with VehicleLink(cfg.link) as link:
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
                pilot = PilotModel(
                    profile(cfg.sim.pilot_profile),
                    cfg.sim.seed,
                    path=path,
                    dt_s=cfg.control.period_s,
                    speed_max_m_s=cfg.engine.speed_max_m_s,
                    yaw_rate_max_rad_s=cfg.engine.yaw_rate_max_rad_s,
                    climb_rate_max_m_s=cfg.setpoints.max_climb_rate_m_s,
                )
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
