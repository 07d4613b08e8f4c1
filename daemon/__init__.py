"""daemon: the asyncio service (config, joystick, control loop, watchdogs, flight log, CLI).

The only I/O layer.
"""
