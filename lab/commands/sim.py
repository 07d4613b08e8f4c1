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
line: ``{"ticks", "setpoints_sent", "deadline_misses", "path_rms_m", "pilot_view",
"path_rms_estimate_m", "estimate_pos_rms_m", "estimate_height_rms_m", "estimate_vel_rms_m_s",
"estimate_yaw_rms_deg", "jse_stick", "jse_command", "speed_ratio", "height_std_m",
"yaw_rate_gain", "yaw_rate_delay_ms", "engage_wait_s"}`` (``SUMMARY_KEYS``; speed ratio to
yaw-rate delay from the offboard pilot ticks, ``sim.flight_metrics``, null when a flight gives no
value, e.g. no turn; the wait from ``daemon.engage``), the same against the mock and an external
autopilot.

What the pilot sees: the simulator's ground truth (``link.truth_rate_hz``, on in the embedded
config: PX4 SIH's HIL_STATE_QUATERNION, ArduCopter SITL's SIM_STATE, the mock's own dynamics
state; ``vehicle.truth``), as a person watches the vehicle; the daemon flies on the autopilot's
estimate alone. ``path_rms_m`` is the course error on that truth, ``path_rms_estimate_m`` on the
estimate, and ``estimate_*`` the estimate's own error (``lab.flight_trace``). ``--estimate-errors
px4_ekf2`` gives the mock PX4 EKF2's estimate errors (``vehicle.estimate``).

``--autopilot`` (or ``sim.autopilot``) sets what depends on the flavour: the thrust meaning
of the setpoints is ``collective`` for PX4 and ``climb_rate`` for ArduCopter (GUID_OPTIONS 0,
the default of the mock and of a fresh SITL), with the mock or ``--external`` alike, and a
drag feed-forward left at its default (PX4 SIH's) becomes ArduCopter SITL's.

The flight itself is the lab's flight library (``lab.flight``: ``fly``, ``resolve_config``) and
its summary ``lab.flight_trace``; this module is the command line around them.

Exit codes: 0 flown, 1 runtime failure (no autopilot, refused arming, ...), 2 bad config.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from typing import TYPE_CHECKING, Any

from daemon.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE
from lab.commands import run_flight

if TYPE_CHECKING:
    from daemon.config import DaemonConfig

#: `teleopd sim` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "fly the mock vehicle with a simulated pilot (the embedded default)"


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
    _add_stick_options(parser)
    _add_autopilot_options(parser)
    parser.add_argument(
        "--raw",
        action="store_true",
        help="the simulated pilot switches the assistance off once engaged: the raw stick flown",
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


def _add_stick_options(parser: argparse.ArgumentParser) -> None:
    """Whose stick flies: the simulated pilot's, a real local one, or one at a ground station."""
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


def _add_autopilot_options(parser: argparse.ArgumentParser) -> None:
    """Which autopilot is flown: the mock (of a flavour, with or without estimate errors) or an
    external one already running."""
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
        "--estimate-errors",
        choices=("none", "px4_ekf2"),
        default="none",
        help="the mock's estimate: the truth (none, the default) or the truth with PX4 EKF2's "
        "errors on SIH (px4_ekf2, vehicle/estimate.py); the simulated pilot sees the truth, the "
        "daemon flies on the estimate. Not with --external",
    )


def _autopilot(cfg: DaemonConfig, args: argparse.Namespace) -> tuple[DaemonConfig, Any, Any]:
    """The autopilot to fly: the external one (``resolve_config`` has set and checked its URL) or
    a mock started here; with ``--stick mavlink`` also the ground station's link to it. Returns
    the config (its link on the mock), the mock (None for an external autopilot) and the
    ground link (None without the ground stick)."""
    from lab.flight import start_mock

    ground = args.stick == "mavlink"
    errors = getattr(args, "estimate_errors", "none")
    if args.external is not None and errors != "none":
        raise RuntimeError(
            "--estimate-errors is the mock's: an external autopilot has its own estimator"
        )
    if args.external is not None:
        if not ground:
            return cfg, None, None
        from lab.simgcs import GroundLink

        if args.gcs_url is None:
            raise RuntimeError(
                "--stick mavlink with --external needs --gcs-url (PX4 SITL instance N: "
                "udp://127.0.0.1:18570+N; ArduCopter: tcp://127.0.0.1:5760+10N)"
            )
        # before the link: ArduCopter SITL boots only once its serial 0 has a client
        return cfg, None, GroundLink(args.gcs_url)
    mock = start_mock(cfg.sim.autopilot, gcs=ground, estimate_errors=errors)
    cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=mock.client_url))
    if not ground:
        return cfg, mock, None
    from lab.simgcs import GroundLink

    try:
        return cfg, mock, GroundLink(mock.gcs_port)
    except BaseException:
        mock.stop()
        raise


def _stick(cfg: DaemonConfig, args: argparse.Namespace, link: Any, path: Any) -> tuple[Any, Any]:
    """The stick the service polls and the simulated pilot's hand (None with ``--joystick``: a
    real local stick, which must be plugged in now, not found missing after the take-off)."""
    if not args.joystick:
        from lab.flight import PilotView, make_pilot
        from lab.simpilot import SimulatedPilotStick

        # the pilot sees the vehicle (the simulator's truth where there is one), not its estimate
        stick = SimulatedPilotStick(make_pilot(cfg, path), PilotView(link))
        return stick, stick
    from daemon.joystick import JoystickReader

    stick = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
    if not stick.connected:
        from daemon.firstrun import no_joystick_message
        from daemon.joystick import describe_joysticks

        raise RuntimeError(no_joystick_message(cfg.joystick.device, describe_joysticks()))
    return stick, None


async def _main(cfg: DaemonConfig, args: argparse.Namespace) -> dict[str, Any]:
    """Start the mock (or reach the external autopilot), fly, and return the summary."""
    import asyncio

    from daemon.app import install_signal_handlers, route_mavsdk_logs
    from daemon.commands.status import status_dir
    from lab.flight import fly
    from lab.flight_trace import FlightTrace, summary
    from sim.paths import make_path
    from vehicle.link import VehicleLink

    route_mavsdk_logs()
    stop = asyncio.Event()
    remove = install_signal_handlers(stop)
    mock = None
    try:
        cfg, mock, gcs_link = _autopilot(cfg, args)
        path = make_path(cfg.sim.path)
        trace = FlightTrace(path)
        async with VehicleLink(cfg.link) as link:
            if gcs_link is not None:
                from lab.commands.sim_ground import fly_ground_stick, ground_summary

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
            stick, simulated = _stick(cfg, args, link, path)
            service = await fly(
                cfg,
                link,
                stick,
                simulated=simulated,
                trace=trace,
                stop=stop,
                status=not args.quiet,
                status_dir=status_dir(dict(os.environ)),
                assist=not getattr(args, "raw", False),
            )
        return summary(service.stats, trace, cfg.control.period_s)
    finally:
        remove()
        if mock is not None:
            mock.stop()


def run(args: argparse.Namespace) -> int:
    """Fly the sim; print the summary (and JSON with --json)."""
    import logging

    from daemon.config import ConfigError
    from lab.flight import resolve_config

    try:
        cfg = resolve_config(args)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return EXIT_USAGE
    logging.basicConfig(
        level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    logging.getLogger("teleopd").setLevel(args.log_level)
    result = run_flight("sim", _main(cfg, args))
    if result is None:
        return EXIT_FAILURE
    width = max(len(k) for k in result)
    print("teleopd sim summary", file=sys.stderr)
    for key, value in result.items():
        print(f"  {key:<{width}}  {value}", file=sys.stderr)
    if args.json:
        print(json.dumps(result))
    return EXIT_OK
