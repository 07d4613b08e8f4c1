"""The pilot's joystick through pygame: read once per tick, shaped to stick units, hot-plug aware.

``JoystickReader(cfg).poll(now_s)`` drains SDL's device events, reads the configured
axes (SDL GameController mapping where SDL knows the stick, raw axes otherwise),
shapes them (``daemon.shaping``) and turns buttons into actions with hold times. It
never blocks. An unplug is seen at the next poll (``connected`` False, event
``"unplugged"``); a stick that is (re)plugged counts again only once it has been seen
centred (``usable``). Stick order is (speed, yaw, climb), each in [-1, 1].

Actions emitted in ``StickSample.events``: ``"engage"`` (engage button held
``engage_hold_s``; the state machine toggles offboard), ``"assist_toggle"`` (press),
``"arm"`` (arm button held ``arm_hold_s``; off by default), ``"unplugged"``,
``"plugged"``, ``"non_finite"``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

from daemon.config import JoystickConfig
from daemon.shaping import IDENTITY, AxisCalibration, AxisShaping, load_calibration


@dataclass(frozen=True)
class StickSample:
    """One tick's joystick reading."""

    t_s: float
    connected: bool
    usable: bool
    centred: bool
    stick: tuple[float, float, float]
    events: tuple[str, ...] = ()
    name: str = ""


@dataclass
class ButtonAction:
    """One configured button turned into an action: on press, or once held ``hold_s``."""

    index: int
    hold_s: float
    action: str
    on_press: bool = False
    pressed_since_s: float | None = None
    fired: bool = False

    def update(self, pressed: bool, now_s: float) -> bool:
        """Advance with the current button state; True exactly once per qualifying press."""
        if not pressed:
            self.pressed_since_s = None
            self.fired = False
            return False
        if self.pressed_since_s is None:
            self.pressed_since_s = now_s
        if not self.fired and (self.on_press or now_s - self.pressed_since_s >= self.hold_s):
            self.fired = True
            return True
        return False


@dataclass
class _Device:
    joystick: object
    controller: object | None
    instance_id: int
    name: str
    guid: str


def button_actions(cfg: JoystickConfig) -> list[ButtonAction]:
    """The configured engage, assist and arm buttons (-1 = none) with their hold rules."""
    return [
        ButtonAction(i, h, name, on_press=op)
        for i, h, name, op in (
            (cfg.engage_button, cfg.engage_hold_s, "engage", False),
            (cfg.assist_button, 0.0, "assist_toggle", True),
            (cfg.arm_button, cfg.arm_hold_s, "arm", False),
        )
        if i >= 0
    ]


def describe_joysticks() -> list[dict[str, object]]:
    """Every stick SDL sees: index, name, GUID, axis/button counts and whether SDL has a mapping."""
    pg, controller = _pygame()
    out = []
    for index in range(pg.joystick.get_count()):
        joy = pg.joystick.Joystick(index)
        out.append(
            {
                "index": index,
                "name": joy.get_name(),
                "guid": joy.get_guid(),
                "axes": joy.get_numaxes(),
                "buttons": joy.get_numbuttons(),
                "gamecontroller": bool(controller.is_controller(index)),
            }
        )
    return out


def _pygame():
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame
    from pygame._sdl2 import controller

    if not pygame.display.get_init():
        pygame.display.init()
    if not pygame.joystick.get_init():
        pygame.joystick.init()
    if not controller.get_init():
        controller.init()
    return pygame, controller


@dataclass
class JoystickReader:
    """Reads the configured stick each tick; handles unplug and replug; never blocks."""

    cfg: JoystickConfig
    centre_tolerance: float = 0.05
    #: test seam below the shaping: (axis index, raw SDL value) -> value (NaN, inf, stuck...)
    raw_filter: Callable[[int, float], float] | None = None
    _device: _Device | None = field(default=None, init=False)
    _needs_centre: bool = field(default=True, init=False)
    _shaping: tuple[AxisShaping, AxisShaping, AxisShaping] = field(init=False)
    _buttons: list[ButtonAction] = field(init=False)

    def __post_init__(self) -> None:
        calibration: dict[int, AxisCalibration] = {}
        if self.cfg.calibration_file:
            calibration = load_calibration(self.cfg.calibration_file)
        self._shaping = tuple(
            AxisShaping(calibration.get(a.axis, IDENTITY), a.invert, a.deadzone, a.expo)
            for a in self.cfg.axes
        )
        self._buttons = button_actions(self.cfg)
        self._pg, self._controller = _pygame()
        self._pg.event.set_allowed(None)
        self._pg.event.set_blocked(
            [
                self._pg.JOYAXISMOTION,
                self._pg.JOYBUTTONDOWN,
                self._pg.JOYBUTTONUP,
                self._pg.JOYHATMOTION,
                self._pg.JOYBALLMOTION,
                self._pg.CONTROLLERAXISMOTION,
                self._pg.CONTROLLERBUTTONDOWN,
                self._pg.CONTROLLERBUTTONUP,
            ]
        )
        self._try_open()

    @property
    def connected(self) -> bool:
        """Whether the configured stick is currently plugged in and open."""
        return self._device is not None

    def _matches(self, index: int) -> bool:
        device = self.cfg.device
        if isinstance(device, int):
            return index == device
        joy = self._pg.joystick.Joystick(index)
        return device == joy.get_name() or device.lower() == joy.get_guid().lower()

    def _try_open(self) -> bool:
        pg = self._pg
        count = pg.joystick.get_count()
        if isinstance(self.cfg.device, int):
            # An index names "the n-th stick"; after a replug SDL may renumber, so any stick
            # at that position (or the only one) is accepted.
            candidates = [self.cfg.device] if self.cfg.device < count else []
        else:
            candidates = [i for i in range(count) if self._matches(i)]
        if not candidates:
            return False
        index = candidates[0]
        joy = pg.joystick.Joystick(index)
        joy.init()
        ctrl = None
        if self.cfg.mapping != "raw" and self._controller.is_controller(index):
            ctrl = self._controller.Controller(index)
        self._device = _Device(joy, ctrl, joy.get_instance_id(), joy.get_name(), joy.get_guid())
        self._needs_centre = True
        return True

    def _read_axis(self, axis: int) -> float:
        dev = self._device
        if dev.controller is not None:
            value = dev.controller.get_axis(axis) / 32767.0
        else:
            joy = dev.joystick
            value = joy.get_axis(axis) if axis < joy.get_numaxes() else 0.0
        return self.raw_filter(axis, value) if self.raw_filter is not None else value

    def _read_button(self, button: int) -> bool:
        dev = self._device
        if dev.controller is not None:
            return bool(dev.controller.get_button(button))
        joy = dev.joystick
        return bool(joy.get_button(button)) if button < joy.get_numbuttons() else False

    def pressed_buttons(self) -> int:
        """The first 32 buttons of the open stick as bits (bit i = button i pressed; 0 if none),
        as a ground station puts them into MANUAL_CONTROL."""
        if self._device is None:
            return 0
        bits = 0
        for i in range(32):
            try:
                bits |= int(self._read_button(i)) << i
            except Exception:  # beyond what SDL's GameController knows: not pressed
                break
        return bits

    def read_raw_axes(self) -> tuple[float, ...]:
        """Unshaped readings of every raw axis of the open stick (for calibration)."""
        self._pg.event.pump()
        if self._device is None:
            return ()
        joy = self._device.joystick
        return tuple(joy.get_axis(i) for i in range(joy.get_numaxes()))

    def poll(self, now_s: float) -> StickSample:
        """Drain device events, read and shape the stick, and turn buttons into actions."""
        pg = self._pg
        events: list[str] = []
        for ev in pg.event.get((pg.JOYDEVICEADDED, pg.JOYDEVICEREMOVED)):
            if (
                ev.type == pg.JOYDEVICEREMOVED
                and self._device is not None
                and ev.instance_id == self._device.instance_id
            ):
                self._device = None
                events.append("unplugged")
                for b in self._buttons:
                    b.update(False, now_s)
            elif ev.type == pg.JOYDEVICEADDED and self._device is None and self._try_open():
                events.append("plugged")
        pg.event.clear()
        if self._device is None:
            return StickSample(now_s, False, False, False, (0.0, 0.0, 0.0), tuple(events))
        values = []
        non_finite = False
        for spec, shaping in zip(self.cfg.axes, self._shaping, strict=True):
            value, bad = shaping.apply(self._read_axis(spec.axis))
            non_finite |= bad
            values.append(value)
        if non_finite:
            events.append("non_finite")
        stick = (values[0], values[1], values[2])
        centred = all(abs(v) <= self.centre_tolerance for v in stick)
        if self._needs_centre and centred:
            self._needs_centre = False
        usable = not self._needs_centre
        for button in self._buttons:
            if button.update(self._read_button(button.index), now_s) and usable:
                events.append(button.action)
        return StickSample(now_s, True, usable, centred, stick, tuple(events), self._device.name)

    def close(self) -> None:
        """Release the stick (pygame keeps running for other users)."""
        self._device = None
