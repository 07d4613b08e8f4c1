"""SDL virtual joysticks for tests: the daemon's own helper (``daemon.virtualstick``), which
``teleopd study --pilot sim`` also flies through."""

from daemon.virtualstick import VirtualJoystick, sdl

__all__ = ["VirtualJoystick", "sdl"]
