"""`teleopd bench ground_stick --json`: the stick at the ground station, end to end on the mock.

A simulated ground station sends the simulated pilot's stick as MANUAL_CONTROL through a radio
model (``--radio wifi|sik|ideal``) to the mock's ground-station port; the mock forwards it to
the companion link; the real daemon flies from it (``teleopd sim --stick mavlink``). Reports:

- ``gcs_to_setpoint_ms`` (p50/p99/max): for each MANUAL_CONTROL the daemon flew, from the
  ground station's send to the mock receiving the first SET_ATTITUDE_TARGET computed from it
  (the tick that first read it), split into ``companion_arrival_ms`` (send to the reader: the
  radio model, the mock's forwarding, MAVSDK) and ``arrival_to_setpoint_ms`` (the wait for the
  next tick, the tick, MAVSDK, the wire); ``target_ms`` = 2 loop periods + the radio model's
  own worst latency (``radio_model_worst_ms``: latency + jitter + a reordering's extra period
  weighted by its probability), and ``within_target`` (the p99 against it).
- ``bad_setpoints`` (received non-finite or outside the envelope), ``input_losses`` and
  ``input_loss_exits`` (stick lost in offboard: hover; too long: offboard stopped), the
  reader's counters (stale ticks and episodes, lost episodes, drops) and the radio's.
- the flight's summary (path RMS, JSE, tracking figures), ``offboard_assist_fraction`` of the
  offboard ticks, and the load average before and after.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import os
import sys
import time
from typing import Any

from bench import print_result

#: `teleopd bench ground_stick` in one line, for the command line's help (this module joins
#: the command line through the plugin table: pyproject's entry points)
HELP = "the stick at a simulated ground station: ground station to setpoint, radio model"


def configure(parser: argparse.ArgumentParser) -> None:
    """Options: radio model, duration, output."""
    parser.add_argument("--radio", choices=("wifi", "sik", "ideal"), default="wifi")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of offboard flight")
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--seed", type=int, default=None, help="sim.seed (pilot and radio)")
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _values_key(values: Any) -> tuple[int, ...]:
    return tuple(int(round(v * 1e4)) for v in values)


def _percentiles(values: list[float]) -> dict[str, float | None]:
    import numpy as np

    if not values:
        return {"n": 0, "p50": None, "p99": None, "max": None}
    a = np.asarray(values)
    return {
        "n": int(a.size),
        "p50": round(float(np.percentile(a, 50)), 2),
        "p99": round(float(np.percentile(a, 99)), 2),
        "max": round(float(a.max()), 2),
    }


class FirstUse:
    """Per tick (a service listener): the first tick that flew each accepted message."""

    def __init__(self, reader: Any, service: Any) -> None:
        self.reader = reader
        self.service = service
        self._last: Any = None
        #: (message, its arrival, the setpoint values this tick sent, the tick's time)
        self.uses: list[tuple[Any, float, tuple[float, ...], float]] = []

    def __call__(self, row: dict[str, Any]) -> None:
        msg = self.reader._latest
        if msg is None or msg is self._last:
            return
        self._last = msg
        if row.get("sp_kind") != "pilot" or not self.service.stats.sent:
            return
        tick_s, values = self.service.stats.sent[-1]
        self.uses.append((msg, self.reader._latest_arrival_s, values, tick_s))


def latencies(uses: list, sends: list, received: list) -> tuple[list[float], list[float]]:
    """(send -> setpoint at the mock, send -> arrival) in ms for each first use found."""
    import bisect

    sends_by_values: dict[tuple, list[float]] = {}
    for send_s, values in sends:
        sends_by_values.setdefault(tuple(values), []).append(send_s)
    received_by_key: dict[tuple, list[float]] = {}
    for r in received:
        key = _values_key((r.roll_rate_rad_s, r.pitch_rate_rad_s, r.yaw_rate_rad_s, r.thrust))
        received_by_key.setdefault(key, []).append(r.recv_time_s)
    total, radio = [], []
    for msg, arrival_s, values, tick_s in uses:
        times = sends_by_values.get((msg.x, msg.y, msg.z, msg.r, msg.buttons))
        if not times:
            continue
        i = bisect.bisect_right(times, arrival_s) - 1  # the latest send of it before it arrived
        if i < 0:
            continue
        send_s = times[i]
        got = received_by_key.get(_values_key(values), [])
        first = next((t for t in got if t >= tick_s), None)
        if first is None or first - send_s > 1.0:
            continue
        total.append((first - send_s) * 1e3)
        radio.append((arrival_s - send_s) * 1e3)
    return total, radio


async def _bench(cfg: Any, radio: str) -> dict[str, Any]:
    from daemon.app import route_mavsdk_logs
    from lab.commands.sim_ground import fly_ground_stick, ground_summary
    from lab.faultrig import in_envelope
    from lab.flight import start_mock
    from lab.flight_trace import FlightTrace
    from lab.simgcs import GroundLink
    from sim.paths import make_path
    from vehicle.link import VehicleLink

    route_mavsdk_logs()
    mock = start_mock(cfg.sim.autopilot, gcs=True)
    holder: dict[str, Any] = {}
    states: dict[str, int] = {}

    def reader_hook(reader: Any) -> None:
        holder["reader"] = reader

    def service_hook(service: Any) -> None:
        first_use = FirstUse(holder["reader"], service)
        holder["first_use"] = first_use
        service.listeners.append(first_use)

        def count_state(row: dict[str, Any]) -> None:
            if str(row["state"]).startswith("OFFBOARD"):
                states[row["state"]] = states.get(row["state"], 0) + 1

        service.listeners.append(count_state)

    try:
        cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=mock.client_url))
        trace = FlightTrace(make_path(cfg.sim.path))
        async with VehicleLink(cfg.link) as link:
            flight = await fly_ground_stick(
                cfg,
                link,
                GroundLink(mock.gcs_port),
                trace,
                radio=radio,
                status=False,
                service_hook=service_hook,
                reader_hook=reader_hook,
            )
        received = mock.setpoints_received()
    finally:
        mock.stop()
    summary = ground_summary(flight, trace, cfg.control.period_s)
    total, radio_ms = latencies(holder["first_use"].uses, flight.gcs.sends, received)
    radio_stats = _percentiles(radio_ms)
    after_arrival = _percentiles([t - r for t, r in zip(total, radio_ms, strict=True)])
    period_ms = cfg.control.period_s * 1e3
    model = flight.radio
    radio_own_ms = (model.latency_s + model.jitter_s + model.reorder * model.period_s) * 1e3
    target_ms = round(2 * period_ms + radio_own_ms, 2)
    total_stats = _percentiles(total)
    offboard = sum(states.values())
    return {
        "gcs_to_setpoint_ms": total_stats,
        "companion_arrival_ms": radio_stats,
        "arrival_to_setpoint_ms": after_arrival,
        "radio_model_worst_ms": round(radio_own_ms, 2),
        "target_ms": target_ms,
        "within_target": None if not total else bool(total_stats["p99"] <= target_ms),
        "bad_setpoints": sum(not in_envelope(r, cfg.setpoints) for r in received),
        "setpoints_received": len(received),
        "watchdog_trips": flight.service.stats.watchdog_trips,
        "lagging_ticks": flight.service.stats.lagging_ticks,
        "offboard_ticks": offboard,
        "offboard_assist_fraction": round(states.get("OFFBOARD_ASSIST", 0) / offboard, 4)
        if offboard
        else None,
        **summary,
    }


def run(args: argparse.Namespace) -> int:
    """Fly, measure, print the JSON."""
    from lab.flight import resolve_config

    ns = argparse.Namespace(
        config=None,
        duration=args.duration,
        autopilot=args.autopilot,
        auto_engage=False,
        external=None,
    )
    cfg = resolve_config(ns)
    if args.seed is not None:
        cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, seed=args.seed))
    load_before = os.getloadavg()
    t0 = time.monotonic()
    result = asyncio.run(_bench(cfg, args.radio))
    result = {
        "benchmark": "ground_stick",
        "radio": args.radio,
        "duration_s": args.duration,
        "autopilot": args.autopilot,
        "seed": cfg.sim.seed,
        **result,
        "wall_s": round(time.monotonic() - t0, 1),
        "loadavg_before": [round(x, 2) for x in load_before],
        "loadavg_after": [round(x, 2) for x in os.getloadavg()],
    }
    print_result(result, args.json)
    if not args.json:
        print("bench ground_stick: done", file=sys.stderr)
    return 0
