"""`teleopd joysticks [--calibrate]`: list the sticks SDL sees, or calibrate one into a file.

Calibration has two timed phases: move every axis to both of its limits (``--seconds``),
then let go so the sticks rest centred (``--centre-seconds``). The file records each raw
axis's min, resting centre and max (SDL's normalised units) and is read by the daemon via
``joystick.calibration_file``. Exit codes: 0 ok, 1 no such stick or bad readings, 2 usage.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments: listing format, or calibration target and timing."""
    parser.add_argument("--json", action="store_true", help="list as JSON")
    parser.add_argument(
        "--calibrate", action="store_true", help="calibrate one stick into --output"
    )
    parser.add_argument(
        "--device",
        default="0",
        help="stick to calibrate: index, exact name or SDL GUID (default 0)",
    )
    parser.add_argument(
        "--output", default="joystick-calibration.json", help="calibration file to write"
    )
    parser.add_argument(
        "--seconds", type=float, default=8.0, help="time to sweep every axis to its limits"
    )
    parser.add_argument(
        "--centre-seconds", type=float, default=2.0, help="time to rest the sticks centred"
    )
    parser.add_argument("--rate-hz", type=float, default=100.0, help="sampling rate")


def _sample(reader, seconds: float, rate_hz: float) -> list[tuple[float, ...]]:
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        axes = reader.read_raw_axes()
        if axes:
            out.append(axes)
        time.sleep(1.0 / rate_hz)
    return out


def calibrate(
    device: int | str,
    output: str,
    seconds: float,
    centre_seconds: float,
    rate_hz: float,
    on_phase: Callable[[str], None] | None = None,
) -> int:
    """Run both phases and write the calibration file; returns an exit code.

    ``on_phase("sweep")`` / ``on_phase("rest")`` is called as each phase starts (a UI or test hook).
    """
    from daemon.config import build_section
    from daemon.joystick import JoystickReader
    from daemon.shaping import AxisCalibration, save_calibration

    reader = JoystickReader(build_section("joystick", {"device": device, "mapping": "raw"}))
    if not reader.connected:
        print(f"teleopd: no joystick matches {device!r} (see `teleopd joysticks`)", file=sys.stderr)
        return 1
    dev = reader._device
    print(
        f"calibrating {dev.name} ({dev.guid}): move every axis to both limits for {seconds:g} s",
        file=sys.stderr,
    )
    if on_phase is not None:
        on_phase("sweep")
    sweep = _sample(reader, seconds, rate_hz)
    print(f"now let go: sticks resting centred for {centre_seconds:g} s", file=sys.stderr)
    if on_phase is not None:
        on_phase("rest")
    rest = _sample(reader, centre_seconds, rate_hz)
    if not sweep or not rest:
        print("teleopd: no readings from the stick", file=sys.stderr)
        return 1
    axes = {}
    n = len(rest[0])
    for i in range(n):
        values = [s[i] for s in sweep + rest]
        centre = sorted(s[i] for s in rest)[len(rest) // 2]
        lo, hi = min(values), max(values)
        if not lo < centre < hi:
            print(
                f"axis {i}: not swept to both sides of its centre (min {lo:.3f}, centre "
                f"{centre:.3f}, max {hi:.3f}); "
                "it keeps the default calibration",
                file=sys.stderr,
            )
            continue
        axes[i] = AxisCalibration(lo, centre, hi)
    save_calibration(output, dev.name, dev.guid, axes)
    print(f"wrote {output} ({len(axes)} of {n} axes)", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    """List sticks, or calibrate one."""
    if args.calibrate:
        device: int | str = int(args.device) if args.device.isdigit() else args.device
        if not (args.seconds > 0 and args.centre_seconds > 0 and args.rate_hz > 0):
            print("teleopd: --seconds, --centre-seconds and --rate-hz must be > 0", file=sys.stderr)
            return 2
        return calibrate(device, args.output, args.seconds, args.centre_seconds, args.rate_hz)
    from daemon.joystick import describe_joysticks

    sticks = describe_joysticks()
    if args.json:
        print(json.dumps(sticks))
    elif not sticks:
        print("no joysticks found", file=sys.stderr)
    else:
        for s in sticks:
            print(
                f"{s['index']}: {s['name']}  guid={s['guid']}  axes={s['axes']} "
                f"buttons={s['buttons']}"
                f"  {'gamecontroller' if s['gamecontroller'] else 'raw'}"
            )
    return 0
