"""Where the control loop's CPU goes, per part of the tick, for `teleopd bench daemon --profile`.

No sampling profiler: the loop thread's own CPU clock (``time.thread_time_ns``, the kernel's
per-thread accounting, about 0.3 µs a read) is read at each boundary between the parts of a
tick, and the difference is charged to the part that just ran. Everything the loop thread
does outside the ticks (asyncio's scheduling, its self-pipe wake-ups, callbacks handed over
with ``call_soon_threadsafe``) is the loop thread's CPU minus the ticks' parts. The other
threads of the process (MAVSDK's, the flight-log writer, the watchdog) and the inference worker
process are read from ``/proc`` (``ThreadCpu``), so a user can run it on the companion computer
itself with nothing installed beyond the daemon.

``Service`` holds a ``TickProfile`` (``NULL_PROFILE`` when not profiling: its ``mark`` does
nothing) and calls ``mark(part)`` after each part of the tick.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass

#: the parts of one tick, in the order the tick runs them
TICK_PARTS = (
    "stick",  # stick.poll: the joystick (or the simulated pilot)
    "telemetry",  # link.telemetry: the snapshot of the vehicle state
    "events",  # watchdog acknowledgement and state-machine events
    "worker_round_trip",  # worker.poll (answers in) and worker.submit (the job out)
    "control_step",  # selection, arc -> setpoint, clamp
    "setpoint_send",  # link.send: MAVSDK's set_attitude_rate
    "bookkeeping",  # counters, ground-station texts, watchdog kick, systemd feed
    "log",  # the flight-log row and the listeners
)


class TickProfile:
    """Loop-thread CPU per part of the tick (nanoseconds), accumulated over the ticks."""

    def __init__(self) -> None:
        self.cpu_ns = dict.fromkeys(TICK_PARTS, 0)
        self.ticks = 0
        self._last_ns = 0
        self.loop_thread_id: int | None = None

    def begin(self) -> None:
        """A tick starts (on the loop thread)."""
        if self.loop_thread_id is None:
            self.loop_thread_id = threading.get_native_id()
        self._last_ns = time.thread_time_ns()

    def mark(self, part: str) -> None:
        """Charge the loop thread's CPU since the last mark to ``part``."""
        now_ns = time.thread_time_ns()
        self.cpu_ns[part] += now_ns - self._last_ns
        self._last_ns = now_ns

    def end(self) -> None:
        """A tick ended."""
        self.ticks += 1

    def snapshot(self) -> tuple[int, dict[str, int]]:
        """(ticks, CPU ns per part) so far."""
        return self.ticks, dict(self.cpu_ns)


class _NullProfile:
    """Not profiling: every call does nothing."""

    loop_thread_id = None

    def begin(self) -> None:
        pass

    def mark(self, part: str) -> None:
        pass

    def end(self) -> None:
        pass


NULL_PROFILE = _NullProfile()


@dataclass(frozen=True)
class ThreadSample:
    """One thread's name and CPU seconds (user + system) at one instant."""

    tid: int
    name: str
    cpu_s: float


def _clock_ticks_per_s() -> int:
    return os.sysconf("SC_CLK_TCK")


def stat_cpu_s(stat_text: str) -> float:
    """User + system CPU seconds from the text of a ``/proc/.../stat`` file."""
    fields = stat_text.rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / _clock_ticks_per_s()


def _thread_cpu_s(task_dir: str) -> float:
    """A thread's CPU seconds: ``schedstat``'s nanoseconds on a CPU where the kernel has it,
    else ``stat``'s clock ticks (10 ms grain)."""
    try:
        with open(f"{task_dir}/schedstat") as f:
            return int(f.read().split()[0]) * 1e-9
    except (OSError, ValueError, IndexError):
        with open(f"{task_dir}/stat") as f:
            return stat_cpu_s(f.read())


def thread_samples(pid: int | str = "self") -> list[ThreadSample]:
    """CPU seconds of every live thread of process ``pid``, named by Python's threading where it
    knows the thread, else by the kernel's ``comm`` (MAVSDK's C++ threads)."""
    python_names = {t.native_id: t.name for t in threading.enumerate()} if pid == "self" else {}
    out = []
    base = f"/proc/{pid}/task"
    for entry in os.listdir(base):
        try:
            with open(f"{base}/{entry}/comm") as f:
                comm = f.read().strip()
            cpu_s = _thread_cpu_s(f"{base}/{entry}")
        except OSError:  # the thread ended meanwhile
            continue
        tid = int(entry)
        out.append(ThreadSample(tid, python_names.get(tid, comm), cpu_s))
    return out


def process_cpu_s(pid: int | str = "self") -> float:
    """CPU seconds (user + system) of process ``pid``'s threads, live and ended, so far."""
    with open(f"/proc/{pid}/stat") as f:
        return stat_cpu_s(f.read())
