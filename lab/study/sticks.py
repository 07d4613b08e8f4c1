"""Stick sources of a study trial, all behind the daemon's ``poll(now_s) -> StickSample``.

- ``ConditionStick`` wraps the person's stick for one trial: a filter condition (lpf, 1€, ...)
  filters the adapted dimensions exactly as ``sim.conditions`` does (the daemon then flies it
  raw), the assistance button is ignored (the person must not switch conditions), and the raw
  stick of every tick is kept for the report's open-loop replay.
- ``KeyboardStick``: no joystick plugged in: the arrow keys (and W/S for climb), seen by the
  window's process and shared through ``ViewChannel.keys``, drive the stick with a slew rate;
  space held ``engage_hold_s`` is the engage button.
- ``VirtualPilotStick``: ``--pilot sim``: the simulated pilot (``sim.pilot``) moves an SDL
  virtual joystick, and the daemon's real ``JoystickReader`` reads it, so the whole input path
  (SDL, mapping, deadzone, expo, the engage hold) is the one a person's stick takes.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from daemon.joystick import ButtonAction, JoystickReader, StickSample

#: keyboard stick slew: full deflection in 0.5 s, back to centre in 0.25 s
KEY_SLEW_PER_S = 2.0
KEY_RETURN_PER_S = 4.0
#: ``ViewChannel.keys`` indices
KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT, KEY_CLIMB_UP, KEY_CLIMB_DOWN, KEY_ENGAGE = range(7)
N_KEYS = 7
VIRTUAL_STICK_NAME = "teleopd simulated pilot"


class ConditionStick:
    """The person's stick as one trial's condition sees it (see the module docstring)."""

    def __init__(self, inner: Any, condition: Any, engine_cfg: Any, period_s: float) -> None:
        from intent.filters import make_filter

        self.inner = inner
        self.condition = condition
        self.centre_tolerance = 0.05
        self.dims = list(condition.engine_config(engine_cfg).adapted_dims)
        self.filter = (
            make_filter(condition.filter_kind, period_s, **condition.params)
            if condition.kind == "filter"
            else None
        )
        self.last_raw: tuple[float, float, float] = (0.0, 0.0, 0.0)
        #: engaging waits for this (the inference worker ready: no condition starts raw)
        self.gate: Any = None

    def poll(self, now_s: float) -> StickSample:
        """The inner stick's sample, filtered for a filter condition, without assist toggles
        (and without an engage before ``gate`` allows it)."""
        sample = self.inner.poll(now_s)
        self.last_raw = sample.stick
        closed = self.gate is not None and not self.gate()
        events = tuple(
            e for e in sample.events if e != "assist_toggle" and not (closed and e == "engage")
        )
        stick = sample.stick
        if self.filter is not None and sample.connected:
            shaped = np.array(stick, dtype=float)
            shaped[self.dims] = self.filter(shaped[self.dims])
            stick = (float(shaped[0]), float(shaped[1]), float(shaped[2]))
        if stick is sample.stick and events == sample.events:
            return sample
        return dataclasses.replace(sample, stick=stick, events=events)

    def __getattr__(self, name: str) -> Any:
        # press / fly_from / centre / resume of a simulated pilot, close, ...
        return getattr(self.inner, name)

    def close(self) -> None:
        """The study closes the inner stick itself (it outlives a trial's Service)."""


class KeyboardStick:
    """Arrow keys as a stick, with a slew rate (see the module docstring)."""

    def __init__(self, keys: Any, engage_hold_s: float, centre_tolerance: float = 0.05) -> None:
        self.keys = keys
        self.centre_tolerance = centre_tolerance
        self.stick = [0.0, 0.0, 0.0]
        self._engage = ButtonAction(KEY_ENGAGE, engage_hold_s, "engage")
        self._last_s: float | None = None
        self._seen_centred = False

    def targets(self) -> tuple[float, float, float]:
        """Where the held keys push each axis (speed, yaw, climb)."""
        k = self.keys
        return (
            float(bool(k[KEY_UP])) - float(bool(k[KEY_DOWN])),
            float(bool(k[KEY_RIGHT])) - float(bool(k[KEY_LEFT])),
            float(bool(k[KEY_CLIMB_UP])) - float(bool(k[KEY_CLIMB_DOWN])),
        )

    def poll(self, now_s: float) -> StickSample:
        """Slew each axis towards its keys' target; space held is the engage button."""
        dt = 0.0 if self._last_s is None else max(0.0, now_s - self._last_s)
        self._last_s = now_s
        for i, target in enumerate(self.targets()):
            rate = KEY_RETURN_PER_S if target == 0.0 else KEY_SLEW_PER_S
            step = rate * dt
            value = self.stick[i]
            self.stick[i] = value + max(-step, min(step, target - value))
        stick = (self.stick[0], self.stick[1], self.stick[2])
        centred = all(abs(v) <= self.centre_tolerance for v in stick)
        self._seen_centred |= centred
        events = ()
        if self._engage.update(bool(self.keys[KEY_ENGAGE]), now_s) and self._seen_centred:
            events = ("engage",)
        return StickSample(now_s, True, self._seen_centred, centred, stick, events, "keyboard")

    def close(self) -> None:
        """Nothing to release."""


def inverse_shaping(value: float, invert: bool, deadzone: float, expo: float) -> float:
    """The raw (calibrated) axis reading that shapes to ``value`` (deadzone, expo, invert)."""
    x = min(1.0, max(-1.0, float(value)))
    if expo > 0.0 and x != 0.0:
        y = x  # (1-e) y + e y^3 = x is monotonic in y: Newton from y = x converges fast
        for _ in range(20):
            f = (1.0 - expo) * y + expo * y**3 - x
            y -= f / ((1.0 - expo) + 3.0 * expo * y * y)
        x = min(1.0, max(-1.0, y))
    if x != 0.0:
        x = math.copysign(abs(x) * (1.0 - deadzone) + deadzone, x)
    return -x if invert else x


class VirtualPilotStick:
    """The simulated pilot at an SDL virtual joystick read by the daemon's own reader."""

    def __init__(self, telemetry: Any, joystick_cfg: Any, centre_tol: float) -> None:
        from lab.virtualstick import VirtualJoystick

        self.telemetry = telemetry
        self.cfg = dataclasses.replace(
            joystick_cfg, device=VIRTUAL_STICK_NAME, mapping="raw", calibration_file=None
        )
        naxes = max(a.axis for a in self.cfg.axes) + 1
        buttons = [self.cfg.engage_button, self.cfg.assist_button, self.cfg.arm_button, 0]
        self.virtual = VirtualJoystick(
            naxes=max(naxes, 4), nbuttons=max(buttons) + 1, name=VIRTUAL_STICK_NAME
        )
        self.reader = JoystickReader(self.cfg, centre_tol)
        self.pilot: Any = None
        #: a stick the pilot holds instead of flying (the rating prompts)
        self.override: tuple[float, float, float] | None = None
        self._release_engage_s: float | None = None
        self._press_pending = False
        #: a press waits for this (``ConditionStick.gate``)
        self.press_gate: Any = None

    def new_pilot(self, pilot: Any) -> None:
        """A fresh pilot model (``sim.pilot.PilotModel``) for the next trial."""
        from lab.simpilot import SimulatedPilotStick

        self.pilot = SimulatedPilotStick(pilot, self.telemetry)

    # the simulated-pilot interface `lab.flight.fly` drives
    def press(self, action: str) -> None:
        """Press the engage button (held past the hold time at the next polls)."""
        if action == "engage":
            self._press_pending = True

    def fly_from(self, origin: Any) -> None:
        """Start flying the course from ``origin``."""
        self.pilot.fly_from(origin)

    def centre(self) -> None:
        """Hands back to centre."""
        if self.pilot is not None:
            self.pilot.centre()

    def resume(self) -> None:
        """Fly on after ``centre``."""
        self.pilot.resume()

    def set_stick(self, stick: tuple[float, float, float]) -> None:
        """Move the virtual axes so that the reader's shaped stick reads ``stick``."""
        for spec, value in zip(self.cfg.axes, stick, strict=True):
            raw = inverse_shaping(value, spec.invert, spec.deadzone, spec.expo)
            self.virtual.set_axis(spec.axis, raw)

    def _buttons(self) -> None:
        # on the process's own clock: callers poll on different time bases (a trial's service,
        # the rating prompt), and a press must end on time whichever polls next
        now_s = time.monotonic()
        if self._press_pending and (self.press_gate is None or self.press_gate()):
            self._press_pending = False
            self._release_engage_s = now_s + self.cfg.engage_hold_s + 0.15
            self.virtual.set_button(self.cfg.engage_button, True)
        elif self._release_engage_s is not None and now_s >= self._release_engage_s:
            self._release_engage_s = None
            self.virtual.set_button(self.cfg.engage_button, False)

    def poll(self, now_s: float) -> StickSample:
        """The pilot moves the virtual stick, then the daemon's reader reads it."""
        if self.override is not None:
            self.set_stick(self.override)
        elif self.pilot is not None:
            self.set_stick(self.pilot.poll(now_s).stick)
        else:
            self.set_stick((0.0, 0.0, 0.0))
        self._buttons()
        return self.reader.poll(now_s)

    def close(self) -> None:
        """Unplug the virtual stick."""
        self.reader.close()
        self.virtual.detach()
