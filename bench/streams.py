"""`teleopd bench streams`: the messages a second the autopilot sends the daemon's link, with
``link.streams: mavsdk`` (the earlier requests) and ``link.streams: daemon``, and what the
autopilot sends once each link has closed (``daemon`` restores the defaults).

Against ``--external URL`` (a SITL or the vehicle: the daemon must not be running on it) or, by
default, the mock autopilot in its own process. A side is: a ``VehicleLink`` connects (and
makes its stream requests), ``--settle`` seconds pass, then every message from the autopilot's
system id is counted for ``--window`` seconds through MAVSDK's MAVLink-direct plugin (all
names). "Listening" sides count the same way on a bare MAVSDK connection that requests nothing:
what the autopilot streams on its own at that moment. The order is: listen, mavsdk, listen,
daemon, listen, ``--rounds`` times. One JSON object on stdout, progress on stderr.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import sys
from typing import Any

#: `teleopd bench streams` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "messages a second the autopilot sends the link, per link.streams, and after close"


def configure(parser: argparse.ArgumentParser) -> None:
    """Where the autopilot is and how long to count."""
    parser.add_argument(
        "--external", default=None, metavar="URL", help="autopilot link (default: the mock)"
    )
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--window", type=float, default=10.0, help="seconds counted per side")
    parser.add_argument("--settle", type=float, default=2.0, help="seconds before counting")
    parser.add_argument("--rounds", type=int, default=1, help="repeats of the sequence")
    parser.add_argument("--json", action="store_true", help="(always JSON; kept for symmetry)")


async def _count(direct_plugin: Any, sysid: int, window_s: float) -> dict[str, float]:
    counts: collections.Counter = collections.Counter()

    def on_message(msg: Any, _user_data: Any = None) -> None:
        if msg.system_id == sysid:
            counts[msg.message_name] += 1

    handle = direct_plugin.subscribe_message("", on_message)
    await asyncio.sleep(window_s)
    direct_plugin.unsubscribe_message(handle)
    return {k: round(v / window_s, 2) for k, v in counts.most_common()}


async def _listen(url: str, window_s: float, settle_s: float) -> dict[str, float]:
    """What the autopilot sends a connection that asks for nothing."""
    from mavsdk.asyncio import Mavsdk
    from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

    from vehicle.link import _onboard_computer_configuration

    mavsdk = Mavsdk(_onboard_computer_configuration())
    try:
        await mavsdk.add_any_connection(url)
        system = await mavsdk.first_autopilot(timeout_s=30.0)
        if system is None:
            raise RuntimeError(f"no autopilot on {url}")
        sysid = await system.get_system_id()
        direct = MavlinkDirectAsync(system)
        await asyncio.sleep(settle_s)
        counts = await _count(direct._plugin, sysid, window_s)
        direct._plugin.destroy()
        return counts
    finally:
        mavsdk.destroy()


async def _linked(url: str, streams: str, window_s: float, settle_s: float) -> dict[str, Any]:
    """What the autopilot sends a ``VehicleLink`` with ``link.streams: streams``."""
    from vehicle.link import LinkConfig, VehicleLink

    link = VehicleLink(LinkConfig(url=url, streams=streams, connect_timeout_s=30.0))
    await link.connect()
    try:
        await asyncio.sleep(settle_s)
        counts = await _count(link._direct._plugin, link._system_id, window_s)
    finally:
        await link.close()
    return {"by_message": counts, "refused": list(link.rate_request_failures)}


def _side(name: str, counts: dict[str, float], extra: dict | None = None) -> dict[str, Any]:
    total = round(sum(counts.values()), 1)
    print(f"bench streams: {name}: {total} messages/s", file=sys.stderr)
    return {"side": name, "messages_per_s": total, "by_message": counts, **(extra or {})}


async def _sequence(url: str, window_s: float, settle_s: float, rounds: int) -> list[dict]:
    sides = []
    for _ in range(rounds):
        sides.append(_side("listening", await _listen(url, window_s, settle_s)))
        for streams in ("mavsdk", "daemon"):
            got = await _linked(url, streams, window_s, settle_s)
            sides.append(
                _side(f"streams: {streams}", got["by_message"], {"refused": got["refused"]})
            )
            sides.append(
                _side(f"listening after streams: {streams}", await _listen(url, window_s, settle_s))
            )
    return sides


def run(args: argparse.Namespace) -> int:
    """Count and print one JSON object."""
    from daemon.app import route_mavsdk_logs

    for flag, value, lo, hi in (
        ("--window", args.window, 1.0, 600.0),
        ("--settle", args.settle, 0.0, 60.0),
        ("--rounds", args.rounds, 1, 20),
    ):
        if not lo <= value <= hi:
            print(
                f"teleopd: {flag} {value!r} is not allowed: expected {lo:g}..{hi:g}",
                file=sys.stderr,
            )
            return 2
    route_mavsdk_logs()
    mock = None
    url = args.external
    if url is None:
        from lab.flight import start_mock

        mock = start_mock(args.autopilot)
        url = mock.client_url
    try:
        sides = asyncio.run(_sequence(url, args.window, args.settle, args.rounds))
    finally:
        if mock is not None:
            mock.stop()
    by_side: dict[str, list[float]] = collections.defaultdict(list)
    for s in sides:
        by_side[s["side"]].append(s["messages_per_s"])
    print(
        json.dumps(
            {
                "autopilot": "mock " + args.autopilot if mock is not None else url,
                "messages_per_s": dict(by_side),
                "loadavg": [round(x, 2) for x in os.getloadavg()],
                "sides": sides,
            }
        )
    )
    return 0
