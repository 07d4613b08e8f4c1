"""Shared test helpers (virtual joystick, mock autopilot fixtures), each owned by the part it serves."""
