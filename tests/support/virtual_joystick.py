"""SDL virtual joysticks for tests: the daemon's own helper (``lab.virtualstick``), which
``teleopd study --pilot sim`` also flies through."""

from lab.virtualstick import VirtualJoystick, sdl

__all__ = ["VirtualJoystick", "sdl"]
