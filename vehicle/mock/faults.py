"""Fault injection for the mock's radio:
packet loss each way, latency with jitter, freeze, offboard refusal.

`FaultState` holds the live settings (tests flip them from their own thread);
`DelayLine` applies loss and delay to packets in one direction. Reboot and the RC
mode switch act on the autopilot itself and live in `MockAutopilot`.
"""

from __future__ import annotations

import heapq
import random
import threading
from typing import Generic, TypeVar

from vehicle.mock.config import FaultConfig, check_fault

T = TypeVar("T")


class FaultState:
    """Live fault settings, seeded from a `FaultConfig`;
    every setter validates and is thread-safe.
    """

    def __init__(self, config: FaultConfig, seed: int = 0) -> None:
        self._lock = threading.Lock()
        self.drop_to_vehicle = config.drop_to_vehicle
        self.drop_from_vehicle = config.drop_from_vehicle
        self.latency_s = config.latency_s
        self.jitter_s = config.jitter_s
        self.refuse_offboard = config.refuse_offboard
        self._frozen_until_s = -1.0
        self.rng = random.Random(seed)

    def set_drop(self, to_vehicle: float | None = None, from_vehicle: float | None = None) -> None:
        """Drop this fraction of packets towards the vehicle and/or from it (0 = none, 1 = all)."""
        if to_vehicle is not None:
            check_fault("drop_to_vehicle", to_vehicle)
        if from_vehicle is not None:
            check_fault("drop_from_vehicle", from_vehicle)
        with self._lock:
            if to_vehicle is not None:
                self.drop_to_vehicle = float(to_vehicle)
            if from_vehicle is not None:
                self.drop_from_vehicle = float(from_vehicle)

    def set_latency(self, latency_s: float, jitter_s: float = 0.0) -> None:
        """Delay every packet each way by latency_s plus a uniform 0..jitter_s."""
        check_fault("latency_s", latency_s)
        check_fault("jitter_s", jitter_s)
        with self._lock:
            self.latency_s, self.jitter_s = float(latency_s), float(jitter_s)

    def freeze_until(self, until_s: float) -> None:
        """Neither send nor receive until monotonic time until_s."""
        with self._lock:
            self._frozen_until_s = until_s

    def is_frozen(self, now_s: float) -> bool:
        """True while a freeze is in effect."""
        return now_s < self._frozen_until_s

    def set_refuse_offboard(self, refuse: bool) -> None:
        """Make the autopilot refuse (True) or allow (False) switching to offboard/GUIDED."""
        if not isinstance(refuse, bool):
            raise ValueError(f"refuse_offboard must be true or false, got {refuse!r}")
        self.refuse_offboard = refuse


class DelayLine(Generic[T]):
    """One direction of the radio:
    drops a fraction of items and releases the rest after latency + jitter.
    """

    def __init__(self, faults: FaultState, to_vehicle: bool, keep_order: bool) -> None:
        self._faults = faults
        self._to_vehicle = to_vehicle
        self._keep_order = keep_order  # a TCP stream cannot reorder
        self._heap: list[tuple[float, int, T]] = []
        self._seq = 0
        self._last_release_s = 0.0
        self.dropped = 0

    def push(self, item: T, now_s: float) -> None:
        """Offer one item; it is either dropped or queued for release."""
        f = self._faults
        drop = f.drop_to_vehicle if self._to_vehicle else f.drop_from_vehicle
        if drop > 0.0 and f.rng.random() < drop:
            self.dropped += 1
            return
        delay = f.latency_s + (f.rng.uniform(0.0, f.jitter_s) if f.jitter_s > 0.0 else 0.0)
        release = now_s + delay
        if self._keep_order:
            release = max(release, self._last_release_s)
            self._last_release_s = release
        self._seq += 1
        heapq.heappush(self._heap, (release, self._seq, item))

    def pop_due(self, now_s: float) -> list[T]:
        """Items whose release time has come, in release order."""
        out: list[T] = []
        heap = self._heap
        while heap and heap[0][0] <= now_s:
            out.append(heapq.heappop(heap)[2])
        return out

    def next_release_s(self) -> float | None:
        """When the next queued item is due, or None."""
        return self._heap[0][0] if self._heap else None

    def clear(self) -> None:
        """Lose everything in flight."""
        self._heap.clear()
