"""A simulated pilot as a stick source: ``sim.pilot.PilotModel`` closing the loop on the link's
telemetry.

``SimulatedPilotStick(pilot, telemetry)`` offers the same ``poll(now_s) -> StickSample``
as the joystick reader. It holds the stick centred until ``fly_from(origin)`` is
called (the path is flown relative to ``origin``, the vehicle's position when offboard
is engaged), and ``press("engage")`` makes the pilot press a button at the next poll,
as a human would with a hold on the real stick.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from daemon.joystick import StickSample


class SimulatedPilotStick:
    """The pilot model behind the stick-source interface."""

    def __init__(self, pilot: Any, telemetry: Callable[[], Any]) -> None:
        self.pilot = pilot
        self.telemetry = telemetry
        self.origin_ned_m: np.ndarray | None = None
        self._paused_origin: np.ndarray | None = None
        self._t0_s: float | None = None
        self._pending: list[str] = []
        self.last_stick = (0.0, 0.0, 0.0)

    def fly_from(self, origin_ned_m: np.ndarray) -> None:
        """Start flying the path, anchored at ``origin_ned_m``."""
        self.origin_ned_m = np.asarray(origin_ned_m, dtype=float).copy()
        self.origin_ned_m[2] = 0.0
        self.pilot.reset()
        self._t0_s = None

    def centre(self) -> None:
        """Stop flying: the hand goes back to centre (``resume()`` flies on, same origin)."""
        self._paused_origin = (
            self.origin_ned_m if self.origin_ned_m is not None else self._paused_origin
        )
        self.origin_ned_m = None

    def resume(self) -> None:
        """Fly on after ``centre()``, anchored where the flight started."""
        if self._paused_origin is not None:
            self.origin_ned_m = self._paused_origin

    def press(self, action: str) -> None:
        """Press a button action ("engage", "assist_toggle") at the next poll."""
        self._pending.append(action)

    def relative_state(self, state: Any, origin_ned_m: np.ndarray | None = None) -> Any:
        """The vehicle state with the position relative to the path origin.

        A copy with only ``pos_ned_m`` replaced: ``dataclasses.replace`` would re-check and
        re-copy every field (a dozen small numpy calls per tick on the loop's cold cache).
        """
        origin = self.origin_ned_m if origin_ned_m is None else origin_ned_m
        pos = np.asarray(state.pos_ned_m, dtype=float) - origin
        pos.flags.writeable = False
        relative = copy.copy(state)
        object.__setattr__(relative, "pos_ned_m", pos)
        return relative

    def poll(self, now_s: float) -> StickSample:
        """One stick reading: centred, or the pilot's command for the current telemetry."""
        events, self._pending = tuple(self._pending), []
        origin = self.origin_ned_m  # read once: behind a ground station this runs on its thread
        if origin is None:
            stick = (0.0, 0.0, 0.0)
        else:
            if self._t0_s is None:
                self._t0_s = now_s
            state = self.relative_state(self.telemetry().state, origin)
            u = self.pilot.stick(state, now_s - self._t0_s)
            stick = (float(u[0]), float(u[1]), float(u[2]))
        self.last_stick = stick
        centred = all(abs(v) <= 0.05 for v in stick)
        return StickSample(now_s, True, True, centred, stick, events, "simulated pilot")

    def close(self) -> None:
        """Nothing to release."""
