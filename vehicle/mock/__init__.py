"""vehicle.mock: a pymavlink MAVLink 2 autopilot that imitates PX4 (and ArduCopter) for SITL-style tests."""
