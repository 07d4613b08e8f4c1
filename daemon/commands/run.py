"""`teleopd run --config FILE`: the service against a real vehicle (field or SITL), under systemd
or not.

Validates the config first (exit 2, nothing connects), opens the joystick and the MAVSDK
link, then runs the control loop until SIGTERM/SIGINT (exit 0) or a runtime failure
(exit 1, so systemd's Restart=on-failure restarts it). A second SIGINT exits with 130.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments: the config file and the log level."""
    parser.add_argument(
        "--config", required=True, help="YAML config file (see configs/default.yaml)"
    )
    parser.add_argument(
        "--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR")
    )
    parser.epilog = (
        "Exit codes: 0 stopped by a signal, 1 runtime failure, 2 bad config, 130 second SIGINT."
    )


async def serve(cfg: Any, environ: dict[str, str], faults: Any = None) -> int:
    """Connect, fly until stopped, close; ``faults``: the lab's fault plan (``lab.faultrun``
    hands one in; `teleopd run` never does)."""
    import asyncio

    from daemon.app import Service, install_signal_handlers, route_mavsdk_logs
    from daemon.commands.status import status_dir
    from daemon.joystick import JoystickReader
    from daemon.sdnotify import SdNotifier
    from daemon.worker import InferenceWorker
    from vehicle.link import VehicleError, VehicleLink

    route_mavsdk_logs()
    stop = asyncio.Event()
    remove = install_signal_handlers(stop)
    notifier = SdNotifier.from_environ(environ)
    notifier.status("connecting to the autopilot")
    # the worker loads its kernels (about a second from numba's cache) while the link connects
    worker = InferenceWorker(cfg.engine, cfg.worker, cfg.control.period_s, faults=faults)
    worker.start()
    link = VehicleLink(cfg.link)
    try:
        await link.connect()
    except VehicleError as exc:
        from daemon.firstrun import link_failure_message

        worker.stop()
        message = link_failure_message(cfg.link.url, exc.reason, cfg.link.connect_timeout_s)
        print(f"teleopd: {message}", file=sys.stderr)
        return 1
    try:
        if cfg.joystick.source == "mavlink":
            from daemon.ground_stick import ground_stick_on

            stick = ground_stick_on(link, cfg.joystick, cfg.control.centre_tolerance)
            print(
                f"teleopd: stick from the ground station {stick.name.split()[-1]} "
                "(MANUAL_CONTROL forwarded by the autopilot)",
                file=sys.stderr,
            )
        else:
            stick = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
        # the service waits for a USB stick (hot-plug), but says what it sees
        if cfg.joystick.source == "usb" and not stick.connected:
            from daemon.firstrun import no_joystick_message
            from daemon.joystick import describe_joysticks

            message = no_joystick_message(cfg.joystick.device, describe_joysticks())
            print(f"teleopd: {message}; waiting for it", file=sys.stderr)
        service = Service(
            cfg,
            link,
            stick,
            notifier=notifier,
            status_dir=status_dir(environ),
            worker=worker,
            faults=faults,
        )
        stats = await service.run(stop)
        print(
            f"teleopd: stopped after {stats.ticks} ticks, {stats.setpoints_sent} setpoints, "
            f"{stats.deadline_misses} deadline misses",
            file=sys.stderr,
        )
        return 0
    finally:
        remove()
        worker.stop()  # (the service stopped it already unless it never ran)
        await link.close()
        notifier.close()


def run(args: argparse.Namespace, faults: Any = None) -> int:
    """Load the config (exit 2 on error), then serve until stopped (``faults``: see ``serve``)."""
    import asyncio
    import logging
    import os

    from daemon.config import ConfigError, load_config
    from daemon.preflight import deployment_problems

    try:
        cfg = load_config(args.config)
    except ConfigError as exc:
        print(f"teleopd: invalid config: {exc}", file=sys.stderr)
        return 2
    problems = deployment_problems(cfg)  # what check-config checks, before anything starts
    for problem in problems:
        print(f"teleopd: invalid config: {problem}", file=sys.stderr)
    if problems:
        return 2
    logging.basicConfig(
        level=args.log_level, format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    try:
        return asyncio.run(serve(cfg, dict(os.environ), faults))
    except ValueError as exc:  # e.g. a bad calibration file
        print(f"teleopd: {exc}", file=sys.stderr)
        return 2
