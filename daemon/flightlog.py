"""Flight log: one gzip CSV per flight, one row per tick, written in self-contained gzip blocks.

Layout: ``<dir>/flight-<UTC stamp>-<part>.csv.gz`` (directory 0750, files 0640). Every
``flush_every_ticks`` rows are compressed as one complete gzip member and appended by a
writer thread, so a SIGKILL leaves a file that any gzip reader decodes up to the last
block (``read_flight_log`` also tolerates a torn final block). A part larger than
``max_file_mb`` is closed and the flight continues in the next part (each part has the
header row); beyond ``max_files`` the oldest logs are deleted. ``close()`` flushes and
fsyncs. If the directory becomes unwritable the flight goes on: ``degraded`` turns True,
rows are counted in ``rows_dropped``, and writing resumes when a new part can be opened.

Each part may open with ``# key: value`` note lines before the column row (``notes``: what
the flight ran under, e.g. ``# realtime: refused (...)``); ``read_flight_log`` skips them and
``read_flight_log_notes`` returns them.

Schema (``CORE_COLUMNS``, then the intent engine's ``TickRecord.as_flat_dict()`` keys
prefixed ``eng_``): see ``COLUMN_DOCS``. Booleans are 0/1, missing values are empty.
The time columns (``EXACT_COLUMNS``: ``t_s``, ``wall_time_s``) are written repr-exact (the
shortest text that reads back as the same float64: ``wall_time_s`` ~1.8e9 keeps its
sub-microsecond part); every other float has 9 significant digits (more than float32 on the
MAVLink wire carries, and far finer than any sensor).
"""

from __future__ import annotations

import gzip
import io
import logging
import os
import queue
import threading
import time
import zlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from daemon.config import LogConfig

log = logging.getLogger("teleopd.flightlog")

COLUMN_DOCS: dict[str, str] = {
    "t_s": "seconds since the daemon started (monotonic clock, at the tick's scheduled start)",
    "tick": "tick number from 0",
    "wall_time_s": "UNIX time of the tick",
    "lag_ms": "how late the tick started against its schedule",
    "tick_compute_ms": "time from the tick's start to the setpoint handed to MAVSDK",
    "state": "state machine state (DISCONNECTED, CONNECTED, READY, OFFBOARD_ASSIST, OFFBOARD_RAW, "
    "FAILSAFE)",
    "assist_on": "the pilot's assistance switch (0/1)",
    "assisted": "this tick's selection used the adapted set (0/1)",
    "deadline_miss": "the prepared set was not ready by the deadline: the tick flew raw (0/1)",
    "worker_restarts": "inference worker restarts so far",
    "stick_connected": "joystick plugged in (0/1)",
    "stick_usable": "joystick plugged in and seen centred since it was plugged (0/1)",
    "stick_speed": "shaped stick, speed axis, [-1, 1]",
    "stick_yaw": "shaped stick, yaw axis, [-1, 1]",
    "stick_climb": "shaped stick, climb axis, [-1, 1]",
    "sel_speed": "selected action in stick units, speed",
    "sel_yaw": "selected action in stick units, yaw",
    "sel_climb": "selected action in stick units, climb",
    "act_speed_m_s": "selected action, forward speed m/s",
    "act_yaw_rate_rad_s": "selected action, yaw rate rad/s",
    "act_climb": "selected action, climb (normalised)",
    "sp_kind": "what was sent: pilot, hover or none",
    "sp_roll_rate_rad_s": "setpoint roll rate (FRD)",
    "sp_pitch_rate_rad_s": "setpoint pitch rate (FRD)",
    "sp_yaw_rate_rad_s": "setpoint yaw rate (FRD)",
    "sp_thrust": "setpoint thrust (autopilot meaning)",
    "sp_events": "setpoint conversion events (clamps), separated by '|'",
    "hover_thrust_est": "online hover-thrust estimate of the setpoint loops (collective thrust)",
    "veh_roll_rad": "vehicle roll",
    "veh_pitch_rad": "vehicle pitch",
    "veh_yaw_rad": "vehicle yaw",
    "veh_n_m": "vehicle position north",
    "veh_e_m": "vehicle position east",
    "veh_d_m": "vehicle position down",
    "veh_vn_m_s": "velocity north",
    "veh_ve_m_s": "velocity east",
    "veh_vd_m_s": "velocity down",
    "veh_p_rad_s": "vehicle body roll rate (FRD)",
    "veh_q_rad_s": "vehicle body pitch rate (FRD)",
    "veh_r_rad_s": "vehicle body yaw rate (FRD)",
    # a simulator's ground truth beside the estimate above (the veh_* columns)
    "truth_roll_rad": "true roll (a simulator's ground truth, vehicle.truth; nan without one)",
    "truth_pitch_rad": "true pitch",
    "truth_yaw_rad": "true yaw",
    "truth_n_m": "true position north, from the estimator's origin (nan until it is known)",
    "truth_e_m": "true position east",
    "truth_d_m": "true position down",
    "truth_vn_m_s": "true velocity north",
    "truth_ve_m_s": "true velocity east",
    "truth_vd_m_s": "true velocity down",
    "flight_mode": "autopilot flight mode",
    "armed": "vehicle armed (0/1)",
    "link_ok": "autopilot heartbeat fresh (0/1)",
    "infer_us": "inference (observe_and_prepare) compute time of the latest answer, microseconds",
    "log_degraded": "the log could not be written for a while (0/1)",
    "events": "daemon events this tick, separated by '|'",
}
CORE_COLUMNS: tuple[str, ...] = tuple(COLUMN_DOCS)
ENGINE_PREFIX = "eng_"
EXACT_COLUMNS: frozenset[str] = frozenset({"t_s", "wall_time_s"})  # floats written repr-exact


def selection_columns(selection: Any) -> dict[str, float]:
    """A tick's selection as the log's columns: the selected stick (speed, yaw, climb) and the
    physical action it stands for. One place, so the soak's rows are the daemon's."""
    stick, action = selection.stick.tolist(), selection.action.tolist()  # one tolist each
    return {
        "sel_speed": stick[0],
        "sel_yaw": stick[1],
        "sel_climb": stick[2],
        "act_speed_m_s": action[0],
        "act_yaw_rate_rad_s": action[1],
        "act_climb": action[2],
    }


def setpoint_columns(sp: Any) -> dict[str, float]:
    """A sent setpoint as the log's columns (body rates and thrust)."""
    return {
        "sp_roll_rate_rad_s": sp.roll_rate_rad_s,
        "sp_pitch_rate_rad_s": sp.pitch_rate_rad_s,
        "sp_yaw_rate_rad_s": sp.yaw_rate_rad_s,
        "sp_thrust": sp.thrust,
    }


#: the ``truth_*`` columns, all NaN: a tick without a simulator's truth
_NO_TRUTH: dict[str, float] = {
    name: float("nan") for name in COLUMN_DOCS if name.startswith("truth_")
}


def truth_columns(truth: Any) -> dict[str, float]:
    """A simulator's ground truth (``vehicle.truth.GroundTruth``, or None) as the log's
    ``truth_*`` columns, NaN where there is none. Read for the log and the lab's
    listeners only, after the tick's setpoint has gone out: never by the control path."""
    if truth is None:
        return dict(_NO_TRUTH)
    s = truth.state
    pn, pe, pd = s.pos_ned_m.tolist()
    vn, ve, vd = s.vel_ned_m_s.tolist()
    return {
        "truth_roll_rad": s.roll_rad,
        "truth_pitch_rad": s.pitch_rad,
        "truth_yaw_rad": s.yaw_rad,
        "truth_n_m": pn,
        "truth_e_m": pe,
        "truth_d_m": pd,
        "truth_vn_m_s": vn,
        "truth_ve_m_s": ve,
        "truth_vd_m_s": vd,
    }


def _fmt(value: Any, exact: bool = False) -> str:
    """One CSV field: floats with 9 significant digits, or repr-exact when ``exact``."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return float.__repr__(value) if exact else f"{value:.9g}"
    if hasattr(value, "item"):
        return _fmt(value.item(), exact)
    text = str(value)
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


class FlightLog:
    """Appends one row per tick; compression and writing happen on a writer thread."""

    def __init__(
        self,
        cfg: LogConfig,
        extra_columns: Sequence[str] = (),
        stamp: str | None = None,
        notes: Mapping[str, str] | None = None,
    ) -> None:
        self.cfg = cfg
        self.columns: tuple[str, ...] = CORE_COLUMNS + tuple(extra_columns)
        self._exact = tuple(c in EXACT_COLUMNS for c in self.columns)
        self.directory = Path(cfg.dir)
        self.stamp = stamp or time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
        self.part = 0
        self.paths: list[Path] = []
        self.rows_written = 0
        self.rows_dropped = 0
        self.degraded = False
        self._rows: list[str] = []
        self._fd: int | None = None
        self._size = 0
        note_lines = "".join(
            f"# {key}: {' '.join(str(value).split())}\n" for key, value in (notes or {}).items()
        )
        self._header = (note_lines + ",".join(self.columns) + "\n").encode()
        self._queue: queue.SimpleQueue[tuple[bytes, int] | None] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._writer, name="teleopd-flightlog", daemon=True)
        self._thread.start()

    # ---- the loop side (cheap) ----
    def append(self, row: Mapping[str, Any]) -> None:
        """Add one tick's record (keys from ``columns``; absent keys are empty)."""
        fields = (_fmt(row.get(c), x) for c, x in zip(self.columns, self._exact, strict=True))
        self._rows.append(",".join(fields) + "\n")
        if len(self._rows) >= self.cfg.flush_every_ticks:
            self.flush()

    def flush(self) -> None:
        """Hand the pending rows to the writer thread as one gzip block."""
        if self._rows:
            block = "".join(self._rows).encode()
            self._queue.put((block, len(self._rows)))
            self._rows = []

    def close(self) -> None:
        """Flush, wait for the writer, fsync and close (call once at shutdown)."""
        self.flush()
        self._queue.put(None)
        self._thread.join(timeout=5.0)
        with self._lock:
            self._close_part()

    # ---- the writer thread ----
    def _writer(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            block, n = item
            with self._lock:
                self._write_block(block, n)

    def _open_part(self) -> None:
        self.directory.mkdir(mode=0o750, parents=True, exist_ok=True)
        os.chmod(self.directory, 0o750)
        self.part += 1
        path = self.directory / f"flight-{self.stamp}-{self.part:03d}.csv.gz"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_CLOEXEC, 0o640)
        os.fchmod(fd, 0o640)
        self._fd = fd
        self._size = 0
        self.paths.append(path)
        self._write(gzip.compress(self._header, compresslevel=6, mtime=0))
        self._prune()

    def _prune(self) -> None:
        logs = sorted(
            self.directory.glob("flight-*.csv.gz"), key=lambda p: (p.stat().st_mtime, p.name)
        )
        for old in logs[: max(0, len(logs) - self.cfg.max_files)]:
            if old not in self.paths[-1:]:
                old.unlink(missing_ok=True)

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        self._size += len(data)

    def _close_part(self) -> None:
        if self._fd is not None:
            try:
                os.fsync(self._fd)
            except OSError as exc:
                log.warning("flight log fsync failed: %s", exc)
            os.close(self._fd)
            self._fd = None

    def _write_block(self, block: bytes, n_rows: int) -> None:
        try:
            if self._fd is None or self._size > self.cfg.max_file_mb * 1e6:
                self._close_part()
                self._open_part()
            self._write(gzip.compress(block, compresslevel=6, mtime=0))
            self.rows_written += n_rows
            if self.degraded:
                log.warning("flight log writable again: %s", self.paths[-1])
                self.degraded = False
        except OSError as exc:
            if not self.degraded:
                log.warning("flight log degraded (%s); the flight continues without logging", exc)
            self.degraded = True
            self.rows_dropped += n_rows
            if self._fd is not None:
                try:
                    os.close(self._fd)
                except OSError:
                    pass
                self._fd = None


def _members(data: bytes) -> Iterable[bytes]:
    """Decompress concatenated gzip members, stopping quietly at a torn final member."""
    while data:
        d = zlib.decompressobj(wbits=31)
        try:
            out = d.decompress(data)
        except zlib.error:
            return
        if not d.eof:
            return
        yield out
        data = d.unused_data


def read_flight_log(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """Read one log part: (columns, rows as dicts of strings); a torn last block is skipped."""
    header, rows = read_flight_rows(path)
    return header, [dict(zip(header, r, strict=False)) for r in rows]


def read_flight_rows(path: str | Path) -> tuple[list[str], list[list[str]]]:
    """Read one log part: (columns, rows as lists of strings in column order); a torn last
    block is skipped. Cheaper than dicts for a whole-flight pass (the report)."""
    import csv

    text = b"".join(_members(Path(path).read_bytes())).decode()
    while text.startswith("# "):  # the part's note lines
        text = text.partition("\n")[2]
    reader = csv.reader(io.StringIO(text))
    header = next(reader, [])
    return header, [r for r in reader if r and r != header]


def read_flight_log_notes(path: str | Path) -> dict[str, str]:
    """The ``# key: value`` note lines a log part opens with."""
    notes: dict[str, str] = {}
    text = next(_members(Path(path).read_bytes()), b"").decode(errors="replace")
    for line in text.splitlines():
        if not line.startswith("# "):
            break
        key, _, value = line[2:].partition(": ")
        notes[key] = value
    return notes
