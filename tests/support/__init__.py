"""Shared test helpers (virtual joystick, mock autopilot fixtures).

Each is owned by the part it serves.
"""
