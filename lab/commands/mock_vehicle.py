"""`teleopd mock-vehicle`:
run the MAVLink mock autopilot (PX4 or ArduCopter flavour) until interrupted.

    teleopd mock-vehicle                                   # PX4, sends to udp 127.0.0.1:14540
    teleopd mock-vehicle --autopilot ardupilot             # ArduCopter, TCP server on 5760
    teleopd mock-vehicle --fault drop_to_vehicle=0.05 --fault latency_s=0.02 --fault freeze_at=20:3

Faults (``--fault NAME=VALUE``, repeatable): ``drop_to_vehicle``, ``drop_from_vehicle``
(fractions), ``latency_s``, ``jitter_s``, ``refuse_offboard`` (0/1), and scheduled events
``freeze_at=T:SECONDS``, ``reboot_at=T``, ``rc_switch_at=T`` (T seconds after start).
A status line goes to stderr every ``--status-s`` seconds. Exit 0 on SIGINT/SIGTERM or
after ``--duration``; 2 for bad arguments; 1 if the endpoint cannot be opened.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time

from daemon.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE

_FAULT_FLAGS = ("drop_to_vehicle", "drop_from_vehicle", "latency_s", "jitter_s", "refuse_offboard")
_FAULT_EVENTS = ("freeze_at", "reboot_at", "rc_switch_at")


#: `teleopd mock-vehicle` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "run the MAVLink mock autopilot (PX4 or ArduCopter flavour)"


def configure(parser: argparse.ArgumentParser) -> None:
    """Flavour, endpoint, physics rate, faults, duration."""
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument(
        "--url",
        default="",
        help="udpout://host:port (PX4 default udpout://127.0.0.1:14540), udpin://host:port, "
        "or tcpin://host:port (ArduCopter default tcpin://127.0.0.1:5760)",
    )
    parser.add_argument("--physics-hz", type=float, default=250.0)
    parser.add_argument(
        "--ekf-ready-s", type=float, default=1.0, help="seconds until the position estimate is OK"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--estimate-errors",
        choices=("none", "px4_ekf2"),
        default="none",
        help="stream the truth (none) or the truth with PX4 EKF2's estimate errors on SIH "
        "(px4_ekf2; fly it with `teleopd sim --external`)",
    )
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fault flag or scheduled event (repeatable): "
        + ", ".join(_FAULT_FLAGS + _FAULT_EVENTS),
    )
    parser.add_argument(
        "--duration", type=float, default=0.0, help="stop after this many seconds (0: run until ^C)"
    )
    parser.add_argument(
        "--status-s", type=float, default=5.0, help="status line period on stderr (0: quiet)"
    )


def parse_faults(
    items: list[str],
) -> tuple[dict[str, float | bool], list[tuple[float, str, float]]]:
    """Split --fault items into FaultConfig fields and scheduled (time, event, argument) triples."""
    flags: dict[str, float | bool] = {}
    events: list[tuple[float, str, float]] = []
    for item in items:
        name, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--fault {item!r}: expected NAME=VALUE")
        try:
            if name == "refuse_offboard":
                flags[name] = text.strip().lower() in ("1", "true", "yes", "on")
            elif name in _FAULT_FLAGS:
                flags[name] = float(text)
            elif name == "freeze_at":
                at, _, seconds = text.partition(":")
                events.append((float(at), "freeze", float(seconds or 3.0)))
            elif name in ("reboot_at", "rc_switch_at"):
                events.append((float(text), name[: -len("_at")], 0.0))
            else:
                raise ValueError(
                    f"--fault {name!r}: allowed names are {', '.join(_FAULT_FLAGS + _FAULT_EVENTS)}"
                )
        except ValueError as exc:
            if "allowed names" in str(exc):
                raise
            raise ValueError(f"--fault {item!r}: bad value ({exc})") from None
    return flags, sorted(events)


def run(args: argparse.Namespace) -> int:
    """Run the mock until interrupted (or --duration); scheduled faults fire on time."""
    from vehicle.mock import FaultConfig, MockAutopilot, MockConfig

    try:
        flags, events = parse_faults(args.fault)
        config = MockConfig(
            autopilot=args.autopilot,
            url=args.url,
            physics_hz=args.physics_hz,
            ekf_ready_s=args.ekf_ready_s,
            estimate_errors=args.estimate_errors,
            seed=args.seed,
            faults=FaultConfig(**flags),
        )
    except ValueError as exc:
        print(f"teleopd mock-vehicle: {exc}", file=sys.stderr)
        return EXIT_USAGE
    mock = MockAutopilot(config)
    try:
        mock.start()
    except OSError as exc:
        print(f"teleopd mock-vehicle: cannot open {config.url}: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    stop = threading.Event()
    previous = {
        sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)
    }
    print(
        f"teleopd mock-vehicle: {config.autopilot} on {config.url} (MAVSDK: {mock.client_url}), "
        f"physics {config.physics_hz:g} Hz",
        file=sys.stderr,
    )
    t0 = time.monotonic()
    next_status = t0 + args.status_s if args.status_s > 0 else float("inf")
    try:
        while not stop.is_set():
            now = time.monotonic()
            elapsed = now - t0
            while events and events[0][0] <= elapsed:
                _, name, arg = events.pop(0)
                print(f"teleopd mock-vehicle: fault {name} at {elapsed:.1f} s", file=sys.stderr)
                if name == "freeze":
                    mock.freeze(arg)
                elif name == "reboot":
                    mock.reboot()
                else:
                    mock.rc_switch()
            if not mock.running:
                print(f"teleopd mock-vehicle: simulation stopped: {mock.error!r}", file=sys.stderr)
                return EXIT_FAILURE
            if now >= next_status:
                s = mock.state
                cpu = mock.cpu_time_s / max(elapsed, 1e-9)
                print(
                    f"t={elapsed:6.1f}s mode={mock.flight_mode} armed={mock.armed} "
                    f"alt={-s.pos_ned_m[2]:.2f} m setpoints={mock.setpoints_received.total} "
                    f"cpu={cpu:.1%}",
                    file=sys.stderr,
                )
                next_status += args.status_s
            if args.duration > 0 and elapsed >= args.duration:
                break
            stop.wait(0.05)
    finally:
        mock.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return EXIT_OK
