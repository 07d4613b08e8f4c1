"""The CPU split of `teleopd bench daemon --profile`: where the tick's CPU goes, per part.

Two snapshots (``take``) at the start and the end of the offboard window, on the loop thread;
``split`` turns them into fractions of one core:

- the tick's own parts (``daemon.tickprofile.TICK_PARTS``), from the loop thread's CPU clock;
- ``asyncio``: the rest of the loop thread's CPU (scheduling, wake-ups, handlers that other
  threads hand to the loop, such as the telemetry callbacks of the MAVLink-direct path);
- ``telemetry_callbacks``: MAVSDK's callback thread, where the MAVLink-direct messages are
  filtered and parsed (and the Python side of MAVSDK's telemetry subscriptions runs): the thread
  the link saw its handlers run on (``VehicleLink.callback_thread_id``);
- ``mavsdk_threads``: the threads Python did not start: MAVSDK's C++ threads (receiving,
  parsing, the 20 Hz resend, timers);
- ``flightlog_writer``, ``watchdog``, ``other_threads``: the rest of the control process;
- ``ended_threads``: CPU of threads that ended within the window (the process's total minus its
  live threads'), such as the short-lived threads of blocking MAVSDK calls;
- ``worker_process``: the inference worker process.

``telemetry`` is reported as the sum of the tick's snapshot read and the callback thread,
``worker_round_trip`` as the loop's side plus the worker process, beside the parts themselves.
The parts add up to the total by construction except for the process-level reads (``/proc``),
which are independent of the per-thread ones; ``parts_sum_fraction`` beside
``total_cpu_fraction`` shows how well they agree.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

from daemon.tickprofile import TICK_PARTS, ThreadSample, process_cpu_s, thread_samples

_PYTHON_THREAD_GROUPS = {
    "teleopd-flightlog": "flightlog_writer",
    "teleopd-stall-watchdog": "watchdog",
}


@dataclass(frozen=True)
class Snapshot:
    """CPU counters at one instant of the window."""

    wall_s: float
    ticks: int
    tick_parts_ns: dict[str, int]
    loop_thread_s: float
    loop_tid: int | None
    process_s: float
    threads: list[ThreadSample]
    python_tids: frozenset[int]
    callback_tid: int | None
    worker_s: float


def take(profile: Any, worker_cpu_s: float, callback_tid: int | None) -> Snapshot:
    """Read every counter now; call on the loop thread (its own CPU clock is read)."""
    ticks, parts = profile.snapshot()
    return Snapshot(
        wall_s=time.monotonic(),
        ticks=ticks,
        tick_parts_ns=parts,
        loop_thread_s=time.thread_time(),
        loop_tid=profile.loop_thread_id,
        process_s=process_cpu_s(),
        threads=thread_samples(),
        python_tids=frozenset(t.native_id for t in threading.enumerate()),
        callback_tid=callback_tid,
        worker_s=worker_cpu_s,
    )


def _group(snap: Snapshot, tid: int, name: str) -> str:
    """The part a thread's CPU belongs to. MAVSDK's callback thread is the one the link saw
    its MAVLink-direct handlers run on; threads Python did not start are MAVSDK's C++ ones."""
    if tid == snap.callback_tid:
        return "telemetry_callbacks"
    if name in _PYTHON_THREAD_GROUPS:
        return _PYTHON_THREAD_GROUPS[name]
    if tid not in snap.python_tids:
        return "mavsdk_threads"
    return "other_threads"


def thread_deltas(t0: Snapshot, t1: Snapshot) -> dict[int, tuple[str, float]]:
    """CPU seconds each thread alive at the end used in the window (a thread born inside the
    window from zero), by thread id; the loop thread is left out."""
    before = {t.tid: t.cpu_s for t in t0.threads}
    out = {}
    for t in t1.threads:
        if t.tid == t1.loop_tid:
            continue
        out[t.tid] = (t.name, t.cpu_s - before.get(t.tid, 0.0))
    return out


def split(t0: Snapshot, t1: Snapshot) -> dict[str, Any]:
    """The profile JSON: fractions of one core per part, per thread, and per tick."""
    wall = max(t1.wall_s - t0.wall_s, 1e-9)
    ticks = max(t1.ticks - t0.ticks, 1)
    tick_parts = {p: (t1.tick_parts_ns[p] - t0.tick_parts_ns[p]) * 1e-9 for p in TICK_PARTS}
    loop_s = t1.loop_thread_s - t0.loop_thread_s
    parts: dict[str, float] = dict(tick_parts)
    parts["asyncio"] = loop_s - sum(tick_parts.values())
    deltas = thread_deltas(t0, t1)
    for group in ("telemetry_callbacks", "mavsdk_threads", "flightlog_writer", "watchdog"):
        parts[group] = 0.0
    parts["other_threads"] = 0.0
    for tid, (name, cpu_s) in deltas.items():
        parts[_group(t1, tid, name)] += cpu_s
    process_s = t1.process_s - t0.process_s
    parts["ended_threads"] = max(0.0, process_s - loop_s - sum(c for _, c in deltas.values()))
    parts["worker_process"] = t1.worker_s - t0.worker_s
    total = process_s + parts["worker_process"]
    fraction = {k: round(v / wall, 5) for k, v in parts.items()}
    per_thread: dict[str, float] = {"loop": loop_s}
    for tid, (name, cpu_s) in deltas.items():
        label = f"{_group(t1, tid, name)}:{name}:{tid}"
        per_thread[label] = cpu_s
    return {
        "window_s": round(wall, 2),
        "ticks": ticks,
        "total_cpu_fraction": round(total / wall, 5),
        "parts_sum_fraction": round(sum(parts.values()) / wall, 5),
        "control_process_cpu_fraction": round(process_s / wall, 5),
        "parts_cpu_fraction": fraction,
        "issue_parts_cpu_fraction": {
            "stick": fraction["stick"],
            "telemetry": round(fraction["telemetry"] + fraction["telemetry_callbacks"], 5),
            "worker_round_trip": round(
                fraction["worker_round_trip"] + fraction["worker_process"], 5
            ),
            "setpoint_send": fraction["setpoint_send"],
            "log": round(fraction["log"] + fraction["flightlog_writer"], 5),
            "asyncio": fraction["asyncio"],
        },
        "tick_parts_us_per_tick": {p: round(v / ticks * 1e6, 2) for p, v in tick_parts.items()},
        "per_thread_cpu_fraction": {
            k: round(v / wall, 5) for k, v in sorted(per_thread.items(), key=lambda kv: -kv[1])
        },
    }
