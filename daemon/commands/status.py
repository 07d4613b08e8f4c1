"""`teleopd status [--json] [--watch]`: what the running service is doing, from its status file.

The service (``teleopd run`` under systemd, or ``teleopd sim``) writes
``status.json`` five times a second into its runtime directory (``daemon/livestatus.py``):
systemd's ``RuntimeDirectory=teleopd`` (``/run/teleopd``, mode 0750, group ``teleopd``, handed
to the service as ``$RUNTIME_DIRECTORY``); outside systemd ``$XDG_RUNTIME_DIR/teleopd`` or
``/tmp/teleopd-<uid>``. This command reads the first of those that holds a snapshot (or
``--dir``). No socket and no network port: reading needs only membership of the group.

Exit codes: 0 a service is running (its snapshot is fresh), 1 none is (no snapshot, or
one older than ``STALE_S``: the service was killed), 2 bad usage.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from collections.abc import Mapping
from typing import Any

# os.path, not pathlib, and nothing of the service: this command must start fast

STATUS_FILE = "status.json"  # daemon/livestatus.py writes it
STALE_S = 3.0
WATCH_PERIOD_S = 0.5
SYSTEM_RUNTIME_DIR = "/run/teleopd"


def _candidates(environ: Mapping[str, str]) -> list[str]:
    """Where a service's status may be, in the order it is looked for."""
    out = []
    if environ.get("RUNTIME_DIRECTORY"):
        out.append(environ["RUNTIME_DIRECTORY"].split(":")[0])
    out.append(SYSTEM_RUNTIME_DIR)
    if environ.get("XDG_RUNTIME_DIR"):
        out.append(os.path.join(environ["XDG_RUNTIME_DIR"], "teleopd"))
    out.append(f"/tmp/teleopd-{os.getuid()}")
    return out


def status_dir(environ: Mapping[str, str]) -> str:
    """Where this service writes its status: the first candidate it may write to."""
    for path in _candidates(environ):
        if os.path.isdir(path) and os.access(path, os.W_OK | os.X_OK):
            return path
        if path == SYSTEM_RUNTIME_DIR:  # systemd's to create, never ours
            continue
        if not os.path.exists(path) and os.access(os.path.dirname(path), os.W_OK | os.X_OK):
            return path
    return _candidates(environ)[-1]


def read_status(directory: str) -> dict[str, Any]:
    """The snapshot in ``directory`` plus ``age_s`` (seconds since it was written); raises
    FileNotFoundError when there is none, ValueError when it is not a snapshot."""
    path = os.path.join(directory, STATUS_FILE)
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    if not isinstance(data, dict) or "updated_unix_s" not in data:
        raise ValueError(f"{path} is not a teleopd status snapshot")
    data["age_s"] = max(0.0, time.time() - float(data["updated_unix_s"]))
    return data


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of the status command."""
    parser.add_argument("--json", action="store_true", help="print the snapshot as one JSON line")
    parser.add_argument(
        "--watch", action="store_true", help="a live view that redraws in place (Ctrl-C ends it)"
    )
    parser.add_argument(
        "--dir",
        default=None,
        help="the service's runtime directory (default: $RUNTIME_DIRECTORY, /run/teleopd, "
        "$XDG_RUNTIME_DIR/teleopd, /tmp/teleopd-<uid>)",
    )
    parser.epilog = "Exit codes: 0 a service runs, 1 no service runs, 2 bad usage."


def find_status(directory: str | None, environ: Mapping[str, str]) -> tuple[dict | None, str]:
    """(snapshot or None, what was looked at / why there is none)."""
    places = [directory] if directory else _candidates(environ)
    for place in places:
        try:
            snap = read_status(place)
        except FileNotFoundError:
            continue
        except (OSError, ValueError) as exc:
            return None, f"cannot read the status in {place}: {exc}"
        if snap["age_s"] > STALE_S:
            return None, (
                f"no teleopd service is running: the status in {place} is "
                f"{snap['age_s']:.0f} s old (pid {snap.get('pid')} stopped without cleaning up)"
            )
        return snap, place
    where = ", ".join(places)
    return None, f"no teleopd service is running (no status file in {where})"


def _yes(value: Any, yes: str, no: str) -> str:
    return yes if value else no


def render(snap: Mapping[str, Any]) -> list[str]:
    """The human-readable view of one snapshot."""
    up_s = snap["updated_unix_s"] - snap["started_unix_s"]
    assist = "assist on" if snap["assist_on"] else "assist off"
    log_file = snap.get("log_file") or "(not logging)"
    return [
        f"teleopd  {snap['state']} ({assist})   pid {snap['pid']}, up {up_s / 60:.1f} min",
        f"  ticks       #{snap['tick']} at {snap['tick_rate_hz']:.1f} Hz",
        f"  lag         {snap['lag_ms']:.2f} ms now, p99 {snap['lag_ms_p99_1min']:.2f} ms, "
        f"max {snap['lag_ms_max_1min']:.2f} ms in the last minute",
        f"  misses      {snap['deadline_misses_1min']} deadline misses in the last minute "
        f"({snap['deadline_misses_total']} in this flight)",
        f"  worker      {snap['worker_restarts_1min']} restarts in the last minute "
        f"({snap['worker_restarts_total']} in this flight); inference "
        f"{snap['infer_us'] / 1000:.2f} ms now, p50 {snap['infer_us_p50_1min'] / 1000:.2f} ms",
        f"  link        {_yes(snap['link_ok'], 'ok', 'LOST')}, autopilot in "
        f"{snap['flight_mode']}, {_yes(snap['armed'], 'armed', 'disarmed')}",
        f"  stick       {_yes(snap['stick_connected'], 'connected', 'NOT CONNECTED')}"
        f"{_yes(snap['stick_usable'], ', usable', ', not usable (centre it)')}",
        f"  flight log  {log_file}",
        f"  updated     {snap['age_s']:.1f} s ago",
    ]


def _watch(args: argparse.Namespace, environ: Mapping[str, str]) -> int:
    """Redraw the status every ``WATCH_PERIOD_S`` until Ctrl-C (exit 0).

    Ctrl-C ends it even when the shell that started it ignores SIGINT (a background job of a
    script hands its children SIGINT ignored, and Python then installs no handler)."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    tty = sys.stdout.isatty()
    try:
        while True:
            snap, why = find_status(args.dir, environ)
            lines = render(snap) if snap is not None else [why, "  (waiting for the service)"]
            if tty:  # home, draw, clear what is left of the previous frame
                text = "\x1b[H" + "".join(f"{line}\x1b[K\n" for line in lines) + "\x1b[J"
            else:
                text = "\n".join(lines) + "\n\n"
            sys.stdout.write(text)
            sys.stdout.flush()
            time.sleep(WATCH_PERIOD_S)
    except KeyboardInterrupt:
        return 0


def run(args: argparse.Namespace) -> int:
    """Print the status once (or watch it); exit 1 when no service runs."""
    environ = dict(os.environ)
    if args.watch:
        if sys.stdout.isatty():
            sys.stdout.write("\x1b[2J")
        return _watch(args, environ)
    snap, why = find_status(args.dir, environ)
    if snap is None:
        print(f"teleopd status: {why}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(snap))
    else:
        print("\n".join(render(snap)))
    return 0
