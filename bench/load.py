"""The load rig of ``teleopd bench daemon --load N [--io-load]``: other work beside a flight.

``BackgroundLoad(cpu_hogs=N, io_load=True, max_s=S)`` starts, as child processes at normal
priority (SCHED_OTHER, nice 0, whatever the bench itself runs at):

- N CPU hogs, each a busy loop, and
- one disk writer: 1 MiB writes, each followed by ``fsync``, paced to ``IO_RATE_MIB_S``
  (a test suite's or a logger's kind of traffic, the same on a fast or a slow disk), into a
  file in its own temporary directory, rewritten from the start past 64 MiB (bounded disk
  use; the file is unlinked once open, so even a killed writer leaves no data behind); it
  reports bytes, fsyncs and the fsync time p50/p99 when it stops.

Every child ends by itself after ``max_s`` (so nothing outlives the bench even if the
bench is killed), gets SIGKILL if the bench process dies (``PR_SET_PDEATHSIG``), and is
stopped (SIGTERM, then SIGKILL) when the context ends; the writer's directory is removed.
``report()`` says what ran and the load averages sampled every second meanwhile.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

PR_SET_PDEATHSIG = 1
IO_RATE_MIB_S = 32.0  # the disk writer's pace: 32 fsynced 1 MiB writes per second at most

HOG_CODE = """
import sys, time
end = time.monotonic() + float(sys.argv[1])
x = 0
while time.monotonic() < end:
    for _ in range(20000):
        x += 1
"""

WRITER_CODE = """
import json, os, signal, sys, time
start = time.monotonic()
end = start + float(sys.argv[1])
path = os.path.join(sys.argv[2], "load.bin")
rate_mib_s = float(sys.argv[3])
chunk = os.urandom(1 << 20)
limit = 64 << 20
stop = []
signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
fd = os.open(path, os.O_WRONLY | os.O_CREAT, 0o600)
os.unlink(path)  # nameless from now on: its space comes back even if the writer is killed
written = fsyncs = offset = 0
fsync_ms = []
while time.monotonic() < end and not stop:
    if offset >= limit:
        offset = 0
        os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, chunk)
    offset += len(chunk)
    written += len(chunk)
    t0 = time.perf_counter()
    os.fsync(fd)
    fsync_ms.append((time.perf_counter() - t0) * 1e3)
    fsyncs += 1
    ahead_s = start + written / (rate_mib_s * (1 << 20)) - time.monotonic()
    if ahead_s > 0:
        time.sleep(ahead_s)
os.close(fd)
fsync_ms.sort()
def pick(q):
    return round(fsync_ms[min(len(fsync_ms) - 1, int(q * len(fsync_ms)))], 2) if fsync_ms else None
print(json.dumps({"bytes_written": written, "fsyncs": fsyncs,
                  "fsync_ms_p50": pick(0.5), "fsync_ms_p99": pick(0.99)}), flush=True)
"""


def loadavg() -> list[float]:
    """The 1, 5 and 15 minute load averages (/proc/loadavg)."""
    try:
        with open("/proc/loadavg") as f:
            return [float(x) for x in f.read().split()[:3]]
    except OSError:
        return [float(x) for x in os.getloadavg()]


def _normal_priority_child() -> None:
    """preexec_fn: SCHED_OTHER at nice 0, and SIGKILL if the bench dies."""
    with contextlib.suppress(OSError, AttributeError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, 0)
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)


class BackgroundLoad:
    """N CPU hogs and optionally a disk writer beside the flight; see the module docstring."""

    def __init__(self, cpu_hogs: int = 0, io_load: bool = False, max_s: float = 120.0) -> None:
        if cpu_hogs < 0 or cpu_hogs > 64:
            raise ValueError(f"--load: value {cpu_hogs!r} is not allowed; expected 0..64 hogs")
        self.cpu_hogs = int(cpu_hogs)
        self.io_load = bool(io_load)
        self.max_s = float(max_s)
        self._procs: list[subprocess.Popen] = []
        self._writer: subprocess.Popen | None = None
        self._dir: str | None = None
        self._samples: list[list[float]] = []
        self._stop = threading.Event()
        self._sampler: threading.Thread | None = None
        self.loadavg_before = loadavg()
        self.loadavg_after: list[float] | None = None
        self.io: dict[str, Any] | None = None
        self.started_s = self.stopped_s = 0.0

    def _spawn(self, code: str, *args: str, stdout: Any = subprocess.DEVNULL) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, "-c", code, f"{self.max_s:g}", *args],
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=subprocess.DEVNULL,
            preexec_fn=_normal_priority_child,
            close_fds=True,
        )

    def start(self) -> BackgroundLoad:
        """Start the hogs and the writer, and the load-average sampler."""
        self.loadavg_before = loadavg()
        self.started_s = time.monotonic()
        for _ in range(self.cpu_hogs):
            self._procs.append(self._spawn(HOG_CODE))
        if self.io_load:
            self._dir = tempfile.mkdtemp(prefix="teleopd-ioload-")
            self._writer = self._spawn(
                WRITER_CODE, self._dir, f"{IO_RATE_MIB_S:g}", stdout=subprocess.PIPE
            )
            self._procs.append(self._writer)
        self._sampler = threading.Thread(target=self._sample, name="loadavg", daemon=True)
        self._sampler.start()
        return self

    def _sample(self) -> None:
        while not self._stop.wait(1.0):
            self._samples.append(loadavg())

    def stop(self) -> None:
        """Stop every child (SIGTERM, then SIGKILL), collect the writer's figures, clean up."""
        self._stop.set()
        self.stopped_s = time.monotonic()
        for proc in self._procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in self._procs:
            try:
                proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=3.0)
        if self._writer is not None and self._writer.stdout is not None:
            text = self._writer.stdout.read().decode(errors="replace").strip()
            self._writer.stdout.close()
            with contextlib.suppress(ValueError, IndexError):
                self.io = json.loads(text.splitlines()[-1])
        if self._dir is not None:
            shutil.rmtree(self._dir, ignore_errors=True)
        if self._sampler is not None:
            self._sampler.join(timeout=2.0)
        self.loadavg_after = loadavg()

    @property
    def running(self) -> int:
        """How many children are still alive."""
        return sum(p.poll() is None for p in self._procs)

    def __enter__(self) -> BackgroundLoad:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def report(self) -> dict[str, Any]:
        """What the flight ran under, for the benchmark's JSON."""
        one_min = [s[0] for s in self._samples]
        return {
            "cpu_hogs": self.cpu_hogs,
            "io_load": self.io_load,
            "io": None if self.io is None else dict(self.io, rate_limit_mib_s=IO_RATE_MIB_S),
            "cpu_count": os.cpu_count(),
            "loadavg_before": self.loadavg_before,
            "loadavg_after": self.loadavg_after,
            "loadavg_1min_during": {
                "min": min(one_min, default=None),
                "max": max(one_min, default=None),
            },
            "max_s": self.max_s,
            "ran_s": round(self.stopped_s - self.started_s, 1) if self.started_s else 0.0,
        }
