"""Live status: a small JSON file under the service's runtime directory that `teleopd status`
reads.

``LiveStatus(directory)`` is a ``Service`` listener: inside the tick it only appends the row's
few numbers to a bounded deque (the last minute of ticks); a writer thread turns them into a
snapshot every ``interval_s`` and replaces ``<directory>/status.json`` atomically (write to a
temporary file, fsync-free ``rename``). The directory is created 0750 and the file is 0640,
so the ``teleopd`` group may read it (systemd's ``RuntimeDirectory=teleopd`` makes
``/run/teleopd`` for the unit). No network port is opened. ``close()`` removes the file, so
a stopped service leaves no status behind; a killed one leaves a file whose ``updated_unix_s``
stops moving, which the reader reports as stale.

The snapshot (``SNAPSHOT_KEYS``) uses the flight log's own columns, so its numbers are the
log's: ``deadline_misses_1min`` counts the rows with ``deadline_miss`` among those with
``t_s`` in ``(t_s - 60, t_s]``, ``worker_restarts_1min`` the increase of ``worker_restarts``
over the same rows.
"""

from __future__ import annotations

import collections
import json
import logging
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

log = logging.getLogger("teleopd.status")

STATUS_FILE = "status.json"  # `teleopd status` (daemon/commands/status.py) reads it
WINDOW_S = 60.0
SNAPSHOT_KEYS = (
    "pid",
    "started_unix_s",
    "updated_unix_s",
    "tick",
    "t_s",
    "state",
    "assist_on",
    "tick_rate_hz",
    "lag_ms",
    "lag_ms_p99_1min",
    "lag_ms_max_1min",
    "deadline_misses_1min",
    "deadline_misses_total",
    "worker_restarts_1min",
    "worker_restarts_total",
    "infer_us",
    "infer_us_p50_1min",
    "link_ok",
    "flight_mode",
    "armed",
    "stick_connected",
    "stick_usable",
    "log_file",
    "window_s",
)


class LiveStatus:
    """Keeps the last minute of ticks and publishes a snapshot file; see the module docstring."""

    def __init__(
        self,
        directory: str | Path,
        rate_hz: float,
        log_file: Callable[[], str | None] = lambda: None,
        interval_s: float = 0.2,
    ) -> None:
        self.directory = Path(directory)
        self.path = self.directory / STATUS_FILE
        self.log_file = log_file
        self.interval_s = interval_s
        self._ticks: collections.deque[tuple] = collections.deque(maxlen=int(WINDOW_S * rate_hz))
        self._last: dict[str, Any] | None = None
        self._misses_total = 0
        self._started_unix_s = time.time()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.writes = 0

    # ---- the loop side: one append per tick ----
    def listener(self, row: dict[str, Any]) -> None:
        """Service listener: remember this tick's numbers (cheap: runs inside the tick)."""
        miss = bool(row.get("deadline_miss"))
        item = (row["t_s"], row["lag_ms"], miss, row["worker_restarts"], row["infer_us"])
        with self._lock:  # uncontended but for the writer's copy, five times a second
            self._misses_total += miss
            self._ticks.append(item)
            self._last = row

    # ---- the writer thread ----
    def start(self) -> LiveStatus:
        """Create the directory (0750) and start publishing."""
        self.directory.mkdir(mode=0o750, parents=True, exist_ok=True)
        self._thread = threading.Thread(target=self._run, name="teleopd-status", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop publishing and remove the status file."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        try:
            mine = json.loads(self.path.read_text()).get("pid") == os.getpid()
        except (OSError, ValueError, AttributeError):
            mine = False
        if mine:  # a second service (a sim beside the unit) may have taken the file over
            self.path.unlink(missing_ok=True)

    def _run(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                self.write()
            except OSError as exc:  # a full or vanished runtime directory must not stop a flight
                log.warning("status file %s not written: %s", self.path, exc)

    def snapshot(self) -> dict[str, Any] | None:
        """The current snapshot (None before the first tick)."""
        import numpy as np  # here, not at import: `teleopd status` reads without numpy

        with self._lock:
            last, misses_total, ticks = self._last, self._misses_total, list(self._ticks)
        if last is None:
            return None
        ticks = np.array(ticks, dtype=float)
        t_last = float(ticks[-1, 0])
        ticks = ticks[ticks[:, 0] > t_last - WINDOW_S]
        t, lag, miss, restarts, infer = ticks.T
        span_s = t[-1] - t[0]
        return {
            "pid": os.getpid(),
            "started_unix_s": self._started_unix_s,
            "updated_unix_s": time.time(),
            "tick": int(last["tick"]),
            "t_s": float(last["t_s"]),
            "state": str(last["state"]),
            "assist_on": bool(last["assist_on"]),
            "tick_rate_hz": float((len(t) - 1) / span_s) if span_s > 0 else 0.0,
            "lag_ms": float(last["lag_ms"]),
            "lag_ms_p99_1min": float(np.percentile(lag, 99)),
            "lag_ms_max_1min": float(lag.max()),
            "deadline_misses_1min": int(miss.sum()),
            "deadline_misses_total": int(misses_total),
            "worker_restarts_1min": int(restarts[-1] - restarts[0]),
            "worker_restarts_total": int(last["worker_restarts"]),
            "infer_us": float(last["infer_us"]),
            "infer_us_p50_1min": float(np.median(infer)),
            "link_ok": bool(last["link_ok"]),
            "flight_mode": str(last["flight_mode"]),
            "armed": bool(last["armed"]),
            "stick_connected": bool(last["stick_connected"]),
            "stick_usable": bool(last["stick_usable"]),
            "log_file": self.log_file(),
            "window_s": WINDOW_S,
        }

    def write(self) -> None:
        """Replace the status file with the current snapshot (atomic rename; 0640)."""
        snap = self.snapshot()
        if snap is None:
            return
        tmp = self.path.with_name(f".{STATUS_FILE}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_CLOEXEC, 0o640)
        try:
            os.fchmod(fd, 0o640)
            os.write(fd, json.dumps(snap).encode())
        finally:
            os.close(fd)
        os.replace(tmp, self.path)
        self.writes += 1
