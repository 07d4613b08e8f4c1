"""Engage on a settled vehicle: how long the vehicle has been steady, and a press that waits.

``vehicle.settle`` judges the motion against the limits; ``EngageSettle`` keeps the time: the
vehicle counts as settled once its low-passed motion stayed within
``control.engage_max_speed_m_s`` and ``control.engage_max_rate_rad_s`` for
``control.engage_settle_s``. A pilot's engage press on a vehicle that is not settled is held
(``request``) and ``daemon.app`` engages when it settles, or refuses after
``control.engage_wait_s``. The alternative, starting the setpoint loops from whatever motion
the take-off left, would hand the pilot a vehicle that first corrects a drift nobody commanded.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vehicle.settle import SettleLimits, low_pass, motion, unsettled_reason
from vehicle.state import VehicleState


class EngageSettle:
    """Per-tick settle tracking and the pending engage press."""

    def __init__(self, control_cfg: Any) -> None:
        self.limits = SettleLimits(
            max_speed_m_s=control_cfg.engage_max_speed_m_s,
            max_rate_rad_s=control_cfg.engage_max_rate_rad_s,
        )
        self.settle_s = float(control_cfg.engage_settle_s)
        self.reason: str | None = "no telemetry yet"
        self._steady_since_s: float | None = None
        self._motion: np.ndarray | None = None
        self._last_s: float | None = None
        self._requested_s: float | None = None
        self.announced = False

    def observe(self, state: VehicleState, now_s: float) -> bool:
        """Take this tick's state; whether the vehicle is settled now."""
        dt_s = 0.0 if self._last_s is None else now_s - self._last_s
        self._last_s = now_s
        self._motion = low_pass(self._motion, motion(state), dt_s)
        self.reason = unsettled_reason(self._motion, self.limits)
        if self.reason is not None:
            self._steady_since_s = None
            return False
        if self._steady_since_s is None:
            self._steady_since_s = now_s
        if now_s - self._steady_since_s < self.settle_s:
            self.reason = f"steady for {now_s - self._steady_since_s:.1f} s of {self.settle_s:g}"
            return False
        return True

    @property
    def pending(self) -> bool:
        """Whether a press waits for the vehicle to settle."""
        return self._requested_s is not None

    def request(self, now_s: float) -> None:
        """A pilot pressed engage (a second press while waiting keeps the first one's clock)."""
        if self._requested_s is None:
            self._requested_s = now_s
            self.announced = False

    def waited_s(self, now_s: float) -> float:
        """How long the pending press has waited (0 if none)."""
        return 0.0 if self._requested_s is None else now_s - self._requested_s

    def cancel(self) -> None:
        """The press was served, dropped or refused."""
        self._requested_s = None
        self.announced = False
