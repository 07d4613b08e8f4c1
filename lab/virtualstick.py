"""SDL virtual joysticks, attached through ctypes on the SDL2 instance pygame itself loaded.

Used by the tests (``tests/support/virtual_joystick.py`` re-exports it) and by
``teleopd study --pilot sim``, where the simulated pilot moves a virtual stick that the
daemon's real joystick reader (``daemon.joystick``) reads.

The pygame wheel bundles its own libSDL2; this helper finds that exact library in the
process's memory map (after ``import pygame``) so a stick attached here is the one
pygame's real joystick path sees. Axis values are floats in [-1, 1] (SDL's int16
range), buttons are bools. Requires an SDL video driver (``SDL_VIDEODRIVER=dummy``
headless, as tests/conftest.py sets).

    with VirtualJoystick(naxes=4, nbuttons=4, name="teleopd test stick") as stick:
        stick.set_axis(1, -0.5)
        stick.press(0)
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

import pygame

SDL_JOYSTICK_TYPE_GAMECONTROLLER = 1
SDL_JOYSTICK_TYPE_FLIGHT_STICK = 4
SDL_VIRTUAL_JOYSTICK_DESC_VERSION = 1


class _Desc(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint16),
        ("type", ctypes.c_uint16),
        ("naxes", ctypes.c_uint16),
        ("nbuttons", ctypes.c_uint16),
        ("nhats", ctypes.c_uint16),
        ("vendor_id", ctypes.c_uint16),
        ("product_id", ctypes.c_uint16),
        ("padding", ctypes.c_uint16),
        ("button_mask", ctypes.c_uint32),
        ("axis_mask", ctypes.c_uint32),
        ("name", ctypes.c_char_p),
        ("userdata", ctypes.c_void_p),
        ("Update", ctypes.c_void_p),
        ("SetPlayerIndex", ctypes.c_void_p),
        ("Rumble", ctypes.c_void_p),
        ("RumbleTriggers", ctypes.c_void_p),
        ("SetLED", ctypes.c_void_p),
        ("SendEffect", ctypes.c_void_p),
    ]


def _loaded_sdl_path() -> str:
    """Path of the libSDL2 that pygame has mapped into this process."""
    for line in Path("/proc/self/maps").read_text().splitlines():
        path = line.split()[-1] if len(line.split()) >= 6 else ""
        if "libSDL2-2" in os.path.basename(path) and "SDL2_" not in os.path.basename(path):
            return path
    raise RuntimeError("pygame's libSDL2 is not loaded in this process")


_sdl: ctypes.CDLL | None = None


def sdl() -> ctypes.CDLL:
    """The SDL2 library instance pygame uses, with the virtual-joystick prototypes declared."""
    global _sdl
    if _sdl is None:
        lib = ctypes.CDLL(_loaded_sdl_path())
        lib.SDL_JoystickAttachVirtualEx.argtypes = [ctypes.POINTER(_Desc)]
        lib.SDL_JoystickAttachVirtualEx.restype = ctypes.c_int
        lib.SDL_JoystickDetachVirtual.argtypes = [ctypes.c_int]
        lib.SDL_JoystickDetachVirtual.restype = ctypes.c_int
        lib.SDL_JoystickOpen.argtypes = [ctypes.c_int]
        lib.SDL_JoystickOpen.restype = ctypes.c_void_p
        lib.SDL_JoystickClose.argtypes = [ctypes.c_void_p]
        lib.SDL_JoystickClose.restype = None
        lib.SDL_JoystickSetVirtualAxis.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int16]
        lib.SDL_JoystickSetVirtualAxis.restype = ctypes.c_int
        lib.SDL_JoystickSetVirtualButton.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint8]
        lib.SDL_JoystickSetVirtualButton.restype = ctypes.c_int
        lib.SDL_JoystickInstanceID.argtypes = [ctypes.c_void_p]
        lib.SDL_JoystickInstanceID.restype = ctypes.c_int32
        lib.SDL_NumJoysticks.restype = ctypes.c_int
        lib.SDL_JoystickGetDeviceInstanceID.argtypes = [ctypes.c_int]
        lib.SDL_JoystickGetDeviceInstanceID.restype = ctypes.c_int32
        lib.SDL_GetError.restype = ctypes.c_char_p
        _sdl = lib
    return _sdl


def _to_int16(value: float) -> int:
    value = max(-1.0, min(1.0, float(value)))
    return int(round(value * 32767.0)) if value >= 0 else int(round(value * 32768.0))


class VirtualJoystick:
    """One attached SDL virtual joystick; attach on construction (or ``attach()``), detach to
    unplug."""

    def __init__(
        self,
        naxes: int = 4,
        nbuttons: int = 4,
        name: str = "teleopd virtual stick",
        gamecontroller: bool = False,
        attach: bool = True,
    ) -> None:
        pygame.display.init()
        pygame.joystick.init()
        self.naxes = naxes
        self.nbuttons = nbuttons
        self.name = name
        self.gamecontroller = gamecontroller
        self._name_bytes = name.encode()
        self._handle: int | None = None
        self.device_index = -1
        self._axes = [0.0] * naxes
        self._buttons = [False] * nbuttons
        if attach:
            self.attach()

    def attach(self, axes: list[float] | None = None) -> None:
        """Plug the stick in, with its axes at ``axes`` (centred by default)."""
        lib = sdl()
        desc = _Desc()
        desc.version = SDL_VIRTUAL_JOYSTICK_DESC_VERSION
        desc.type = (
            SDL_JOYSTICK_TYPE_GAMECONTROLLER
            if self.gamecontroller
            else SDL_JOYSTICK_TYPE_FLIGHT_STICK
        )
        desc.naxes = self.naxes
        desc.nbuttons = self.nbuttons
        desc.vendor_id = 0x1209
        desc.product_id = 0x7E1E
        desc.name = self._name_bytes
        index = lib.SDL_JoystickAttachVirtualEx(ctypes.byref(desc))
        if index < 0:
            raise RuntimeError(f"SDL_JoystickAttachVirtualEx failed: {lib.SDL_GetError().decode()}")
        handle = lib.SDL_JoystickOpen(index)
        if not handle:
            raise RuntimeError(f"SDL_JoystickOpen failed: {lib.SDL_GetError().decode()}")
        self.device_index = index
        self._handle = handle
        self._axes = list(axes) if axes is not None else [0.0] * self.naxes
        for i, v in enumerate(self._axes):
            lib.SDL_JoystickSetVirtualAxis(handle, i, _to_int16(v))
        for i in range(self.nbuttons):
            lib.SDL_JoystickSetVirtualButton(handle, i, 0)
        self._buttons = [False] * self.nbuttons

    @property
    def attached(self) -> bool:
        """Whether the stick is currently plugged in."""
        return self._handle is not None

    @property
    def instance_id(self) -> int:
        """SDL instance id of the attached stick."""
        if self._handle is None:
            raise RuntimeError("virtual joystick is not attached")
        return sdl().SDL_JoystickInstanceID(self._handle)

    def set_axis(self, axis: int, value: float) -> None:
        """Move one axis to ``value`` in [-1, 1]; seen by pygame at its next event pump."""
        if self._handle is None:
            raise RuntimeError("virtual joystick is not attached")
        self._axes[axis] = value
        if sdl().SDL_JoystickSetVirtualAxis(self._handle, axis, _to_int16(value)) < 0:
            raise RuntimeError(sdl().SDL_GetError().decode())

    def set_axes(self, values: dict[int, float]) -> None:
        """Move several axes at once."""
        for axis, value in values.items():
            self.set_axis(axis, value)

    def set_button(self, button: int, pressed: bool) -> None:
        """Press or release one button."""
        if self._handle is None:
            raise RuntimeError("virtual joystick is not attached")
        self._buttons[button] = pressed
        if sdl().SDL_JoystickSetVirtualButton(self._handle, button, 1 if pressed else 0) < 0:
            raise RuntimeError(sdl().SDL_GetError().decode())

    def detach(self) -> None:
        """Unplug the stick (SDL raises a device-removed event)."""
        if self._handle is None:
            return
        lib = sdl()
        instance = lib.SDL_JoystickInstanceID(self._handle)
        index = next(
            (
                i
                for i in range(lib.SDL_NumJoysticks())
                if lib.SDL_JoystickGetDeviceInstanceID(i) == instance
            ),
            self.device_index,
        )
        lib.SDL_JoystickClose(self._handle)
        self._handle = None
        lib.SDL_JoystickDetachVirtual(index)

    def __enter__(self) -> VirtualJoystick:
        return self

    def __exit__(self, *exc: object) -> None:
        self.detach()
