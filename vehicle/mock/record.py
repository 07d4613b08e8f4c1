"""SetpointRecord:
every SET_ATTITUDE_TARGET the mock received, with its receive time, for tests and latency;
ReceivedText: one STATUSTEXT the mock received from the companion.

Timestamps are `time.monotonic()` seconds (CLOCK_MONOTONIC, shared by every
process on the machine), taken when the mock's receive loop read the packet.
Thread-safe: the mock thread appends, tests read snapshots.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass


@dataclass(frozen=True)
class ReceivedSetpoint:
    """One attitude-rate setpoint as it arrived (SI,
    FRD body rates) and what the autopilot did with it.
    """

    recv_time_s: float
    time_boot_ms: int
    type_mask: int
    roll_rate_rad_s: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float
    thrust: float
    flight_mode: str
    honoured: bool


@dataclass(frozen=True)
class ReceivedText:
    """One STATUSTEXT the mock received: when, from whom, MAV_SEVERITY (0 emergency .. 7 debug)."""

    recv_time_s: float
    system_id: int
    component_id: int
    severity: int
    text: str


class SetpointRecord:
    """Append-only, thread-safe list of `ReceivedSetpoint`,
    bounded to the last `max_len` entries.
    """

    def __init__(self, max_len: int = 200_000) -> None:
        self._items: list[ReceivedSetpoint] = []
        self._lock = threading.Lock()
        self._max_len = max_len
        self._total = 0

    def append(self, item: ReceivedSetpoint) -> None:
        """Add one setpoint (called by the mock thread)."""
        with self._lock:
            self._items.append(item)
            self._total += 1
            if len(self._items) > self._max_len:
                del self._items[: len(self._items) - self._max_len]

    def snapshot(self) -> list[ReceivedSetpoint]:
        """A copy of what has been received so far."""
        with self._lock:
            return list(self._items)

    def since(self, t_s: float) -> list[ReceivedSetpoint]:
        """Setpoints received at or after monotonic time `t_s`."""
        with self._lock:
            return [s for s in self._items if s.recv_time_s >= t_s]

    def clear(self) -> None:
        """Forget everything received so far."""
        with self._lock:
            self._items.clear()

    @property
    def total(self) -> int:
        """How many setpoints arrived since the mock started (including ones trimmed away)."""
        with self._lock:
            return self._total

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)
