"""The HEARTBEAT's mode fields as MAVSDK's FlightMode and LandedState names (pure, no I/O).

The link reads the autopilot's own HEARTBEAT and EXTENDED_SYS_STATE itself (MAVSDK's
telemetry would take them from any component of the system, see ``vehicle.source_guard``),
so it decodes them here with the names MAVSDK 4.1's telemetry plugin gives: PX4's
custom_mode is ``main_mode << 16 | sub_mode << 24``; ArduCopter's is the mode number
(GUIDED -> "OFFBOARD", LOITER and BRAKE -> "HOLD", as MAVSDK 4.1 names them).
"""

from __future__ import annotations

#: the autopilot flavours the vehicle parts speak (the link's mode names, the mock's imitations)
AUTOPILOTS = ("px4", "ardupilot")
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128

_PX4_MAIN = {
    1: "MANUAL",
    2: "ALTCTL",
    3: "POSCTL",
    5: "ACRO",
    6: "OFFBOARD",
    7: "STABILIZED",
    8: "RATTITUDE",
}
_PX4_AUTO_SUB = {
    1: "READY",
    2: "TAKEOFF",
    3: "HOLD",
    4: "MISSION",
    5: "RETURN_TO_LAUNCH",
    6: "LAND",
    8: "FOLLOW_ME",
}
_PX4_MAIN_AUTO = 4
_ARDUCOPTER = {
    0: "STABILIZED",
    1: "ACRO",
    2: "ALTCTL",
    3: "MISSION",
    4: "OFFBOARD",  # GUIDED
    5: "HOLD",  # LOITER
    6: "RETURN_TO_LAUNCH",
    9: "LAND",
    16: "POSCTL",  # POSHOLD
    17: "HOLD",  # BRAKE
    21: "RETURN_TO_LAUNCH",  # SMART_RTL
    22: "HOLD",  # FLOWHOLD
    23: "FOLLOW_ME",
    27: "RETURN_TO_LAUNCH",  # AUTO_RTL
}
# MAV_LANDED_STATE -> MAVSDK LandedState name
LANDED_STATES = {0: "UNKNOWN", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKING_OFF", 4: "LANDING"}
IN_AIR_STATES = frozenset({"IN_AIR", "TAKING_OFF", "LANDING"})


def flight_mode_name(autopilot: int, custom_mode: int) -> str:
    """MAVSDK's FlightMode name for a HEARTBEAT's ``custom_mode`` of this MAV_AUTOPILOT."""
    custom_mode = int(custom_mode)
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        return _ARDUCOPTER.get(custom_mode, "UNKNOWN")
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    if main == _PX4_MAIN_AUTO:
        return _PX4_AUTO_SUB.get(sub, "UNKNOWN")
    return _PX4_MAIN.get(main, "UNKNOWN")


def heartbeat_mode(autopilot: int, base_mode: int, custom_mode: int) -> str | None:
    """The flight mode a HEARTBEAT states, or None if it states none (custom mode not enabled)."""
    if not int(base_mode) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None
    return flight_mode_name(autopilot, custom_mode)


def heartbeat_armed(base_mode: int) -> bool:
    """Whether a HEARTBEAT says the motors are armed."""
    return bool(int(base_mode) & MAV_MODE_FLAG_SAFETY_ARMED)


def landed_state_name(landed_state: int) -> str:
    """MAVSDK's LandedState name of an EXTENDED_SYS_STATE ``landed_state``."""
    return LANDED_STATES.get(int(landed_state), "UNKNOWN")
