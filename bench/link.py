"""`teleopd bench link`:
setpoint transport latency from the MAVSDK link to the mock, delivery and mock CPU.

The PX4-flavoured mock (250 Hz physics, PX4's default telemetry streams) runs in a thread
of this process on a loopback UDP port; a `VehicleLink` connects, arms, takes off, starts
offboard and sends attitude-rate setpoints at ``--rate-hz`` for ``--duration`` seconds.
Each setpoint carries its index (in the yaw rate and the thrust's last digits), so the
mock's receive record pairs it with its send time: latency = mock receive time minus the
time just before ``send`` was awaited (both CLOCK_MONOTONIC). MAVSDK's own 20 Hz re-sends
are duplicates and are not counted. ``mock_cpu_fraction`` is the mock thread's CPU time
over the wall time of the measured window (of one core).

Prints one JSON object on stdout: {"latency_ms": {"p50", "p99", "max"},
"delivered_fraction", "mock_cpu_fraction", ...}; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import platform
import socket
import sys
import time
from typing import Any

from bench import print_result

TARGET_P99_MS = 5.0
TARGET_DELIVERED = 0.999
TARGET_MOCK_CPU = 0.15
_INDEX_BASE = 1000


#: `teleopd bench link` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "setpoint transport latency from the MAVSDK link to the mock"


def configure(parser: argparse.ArgumentParser) -> None:
    """Duration, send rate, physics rate, injected faults."""
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument(
        "--duration", type=float, default=60.0, help="measured seconds (default 60)"
    )
    parser.add_argument("--rate-hz", type=float, default=50.0, help="setpoint rate (default 50)")
    parser.add_argument("--physics-hz", type=float, default=250.0, help="mock physics rate")
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument(
        "--drop", type=float, default=0.0, help="fraction dropped towards the vehicle"
    )
    parser.add_argument("--latency-ms", type=float, default=0.0, help="injected one-way latency")
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="run the mock as a thread of this process (default: own process)",
    )


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _encode(index: int, hover: float) -> tuple[float, float]:
    """(yaw_rate_rad_s, thrust) that carry index; both survive MAVLink's float32."""
    yaw = (index % _INDEX_BASE) * 1e-5
    thrust = hover + (index // _INDEX_BASE) * 1e-4
    return yaw, thrust


def _decode(yaw_rate_rad_s: float, thrust: float, hover: float) -> int:
    """The index `_encode` put into a setpoint (robust to float32 and deg/rad round trips)."""
    low = int(round(yaw_rate_rad_s / 1e-5))
    high = int(round((thrust - hover) / 1e-4))
    return high * _INDEX_BASE + low


class MockOutOfProcess:
    """The mock in its own process (as a real autopilot is): no GIL shared with the link."""

    def __init__(self, config) -> None:
        from vehicle.mock.process import MockProcess

        self._mock = MockProcess(config)

    def start(self) -> tuple[str, float]:
        self._mock.start()
        return self._mock.client_url, self._mock.hover_thrust

    def begin(self) -> None:
        self._mock.clear_setpoints()
        self._cpu0 = self._mock.get("cpu_time_s")

    def collect(self) -> tuple[list, float, int]:
        rec = [(s.recv_time_s, s.yaw_rate_rad_s, s.thrust) for s in self._mock.setpoints_received()]
        return rec, self._mock.get("cpu_time_s") - self._cpu0, self._mock.get("overruns")

    def stop(self) -> None:
        self._mock.stop()


class MockInProcess:
    """The mock as a thread of this process (shares the GIL with the link: a worse tail)."""

    def __init__(self, config) -> None:
        from vehicle.mock import MockAutopilot

        self._mock = MockAutopilot(config)

    def start(self) -> tuple[str, float]:
        self._mock.start()
        return self._mock.client_url, self._mock.core.hover_thrust

    def begin(self) -> None:
        self._mock.setpoints_received.clear()
        self._cpu0 = self._mock.cpu_time_s

    def collect(self) -> tuple[list, float, int]:
        rec = [
            (s.recv_time_s, s.yaw_rate_rad_s, s.thrust)
            for s in self._mock.setpoints_received.snapshot()
        ]
        return rec, self._mock.cpu_time_s - self._cpu0, self._mock.overruns

    def stop(self) -> None:
        self._mock.stop()


def _percentile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return math.nan
    k = min(len(sorted_values) - 1, max(0, math.ceil(q * len(sorted_values)) - 1))
    return sorted_values[k]


async def _measure(args: argparse.Namespace) -> dict[str, Any]:
    from vehicle.link import LinkConfig, VehicleLink
    from vehicle.mock import FaultConfig, MockConfig
    from vehicle.state import RateSetpoint

    if args.autopilot == "px4":
        url = f"udpout://127.0.0.1:{_free_udp_port()}"
    else:
        url = "tcpin://127.0.0.1:0"
    config = MockConfig(
        autopilot=args.autopilot,
        url=url,
        physics_hz=args.physics_hz,
        ekf_ready_s=0.5,
        faults=FaultConfig(drop_to_vehicle=args.drop, latency_s=args.latency_ms / 1000.0),
    )
    host = MockOutOfProcess(config) if not args.in_process else MockInProcess(config)
    client_url, hover = host.start()
    try:
        async with VehicleLink(LinkConfig(url=client_url)) as link:
            await link.wait_healthy(timeout_s=20.0)
            await link.arm()
            await link.takeoff(2.0)
            await link.wait_for(
                lambda t: t.in_air and t.relative_altitude_m > 1.7, 20.0, "airborne"
            )
            if args.autopilot == "ardupilot":
                hover = 0.5  # climb-rate meaning: 0.5 holds
            await link.start_offboard(RateSetpoint(0.0, 0.0, 0.0, hover))
            print(
                f"bench link: offboard, sending at {args.rate_hz:g} Hz for {args.duration:g} s",
                file=sys.stderr,
            )
            period = 1.0 / args.rate_hz
            n = int(round(args.duration * args.rate_hz))
            sent_at: list[float] = []
            call_ms: list[float] = []
            host.begin()
            wall0 = time.monotonic()
            next_t = time.monotonic()
            for i in range(n):
                yaw, thrust = _encode(i, hover)
                sp = RateSetpoint(0.0, 0.0, yaw, thrust)
                t_send = time.monotonic()
                sent_at.append(t_send)
                await link.send(sp)
                call_ms.append((time.monotonic() - t_send) * 1000.0)
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    await asyncio.sleep(delay)
                else:
                    next_t = time.monotonic()
            await asyncio.sleep(0.3)
            wall = time.monotonic() - wall0
            received, cpu, overruns = host.collect()
            with_stop = True
            try:
                await link.stop_offboard()
            except Exception:
                with_stop = False
    finally:
        host.stop()

    first_recv: dict[int, float] = {}
    for recv_time_s, yaw, thrust in received:
        i = _decode(yaw, thrust, hover)
        if 0 <= i < n and i not in first_recv:
            first_recv[i] = recv_time_s
    latencies = sorted((first_recv[i] - sent_at[i]) * 1000.0 for i in first_recv)
    delivered = len(first_recv) / n if n else math.nan
    p99 = _percentile(latencies, 0.99)
    return {
        "benchmark": "link",
        "autopilot": args.autopilot,
        "duration_s": args.duration,
        "rate_hz": args.rate_hz,
        "physics_hz": args.physics_hz,
        "sent": n,
        "delivered": len(first_recv),
        "received_messages": len(received),
        "latency_ms": {
            "p50": round(_percentile(latencies, 0.50), 4),
            "p99": round(p99, 4),
            "max": round(latencies[-1], 4) if latencies else math.nan,
            "mean": round(sum(latencies) / len(latencies), 4) if latencies else math.nan,
        },
        "send_call_ms": {
            "p50": round(_percentile(sorted(call_ms), 0.50), 4),
            "p99": round(_percentile(sorted(call_ms), 0.99), 4),
            "max": round(max(call_ms), 4) if call_ms else math.nan,
        },
        "delivered_fraction": round(delivered, 6),
        "mock_cpu_fraction": round(cpu / wall, 4) if wall > 0 else math.nan,
        "mock_physics_overruns": overruns,
        "offboard_stopped": with_stop,
        "mock_in_process": bool(args.in_process),
        "injected": {"drop_to_vehicle": args.drop, "latency_ms": args.latency_ms},
        "targets": {
            "latency_p99_ms": TARGET_P99_MS,
            "delivered_fraction": TARGET_DELIVERED,
            "mock_cpu_fraction": TARGET_MOCK_CPU,
            "met": bool(
                p99 <= TARGET_P99_MS
                and delivered >= TARGET_DELIVERED
                and cpu / max(wall, 1e-9) <= TARGET_MOCK_CPU
            ),
        },
        "machine": {
            "cpus": os.cpu_count(),
            "machine": platform.machine(),
            "python": platform.python_version(),
            "load_average_1min": round(os.getloadavg()[0], 2),
        },
    }


def run(args: argparse.Namespace) -> int:
    """Run the benchmark; exit 0 when it completed (targets are reported, not enforced)."""
    if not (args.duration > 0 and 1.0 <= args.rate_hz <= 500.0):
        print("bench link: --duration must be > 0 and --rate-hz in [1, 500]", file=sys.stderr)
        return 2
    try:
        result = asyncio.run(_measure(args))
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a failed run is a runtime failure with its reason
        print(f"bench link: failed: {exc}", file=sys.stderr)
        return 1
    lat = result["latency_ms"]
    print(
        f"bench link: p50 {lat['p50']} ms, p99 {lat['p99']} ms, max {lat['max']} ms, "
        f"delivered {result['delivered_fraction']:.4%}, "
        f"mock CPU {result['mock_cpu_fraction']:.1%} of a core",
        file=sys.stderr,
    )
    print_result(result, compact=args.json)
    return 0
