"""Drift-free fixed-rate scheduling on the monotonic clock, with lag recorded (openpilot's
Ratekeeper idea).

Tick ``n`` is scheduled at ``start + n * period``; waiting sleeps until the next
scheduled time, so the rate never drifts. A tick that starts late records its lag;
if the loop falls more than one whole period behind, the missed slots are skipped
(counted in ``skipped``) instead of bursting to catch up.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable


class RateKeeper:
    """Schedules ticks at ``rate_hz``; ``await wait()`` returns the lag of the tick that starts."""

    def __init__(
        self, rate_hz: float, lag_warn_s: float = 0.005, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz={rate_hz!r} is not allowed: expected a number > 0")
        self.period_s = 1.0 / rate_hz
        self.lag_warn_s = lag_warn_s
        self.clock = clock
        self.start_s = clock()
        self.tick = -1
        self.scheduled_s = self.start_s - self.period_s
        self.lag_s = 0.0
        self.lagging_ticks = 0
        self.skipped = 0

    def next_slot(self) -> float:
        """Schedule the next tick; returns its scheduled time (skipping whole missed periods)."""
        self.tick += 1
        self.scheduled_s += self.period_s
        behind = self.clock() - self.scheduled_s
        if behind > self.period_s:
            missed = int(behind // self.period_s)
            self.skipped += missed
            self.lagging_ticks += 1
            self.scheduled_s += missed * self.period_s
        return self.scheduled_s

    def mark_started(self, now_s: float) -> float:
        """Record the actual start of the current tick; returns its lag in seconds."""
        self.lag_s = max(0.0, now_s - self.scheduled_s)
        if self.lag_s > self.lag_warn_s:  # (a tick after skipped slots was counted in next_slot)
            self.lagging_ticks += 1
        return self.lag_s

    async def wait(self) -> float:
        """Sleep until the next scheduled tick; returns the lag in seconds."""
        target = self.next_slot()
        delay = target - self.clock()
        if delay > 0:
            await asyncio.sleep(delay)
        return self.mark_started(self.clock())
