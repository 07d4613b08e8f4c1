"""MAVLink's STATUSTEXT severities (MAV_SEVERITY), as lower-case names.

A plain tuple in a module of its own, so that the config's validation table and the link
share one list without the config importing the link (and MAVSDK with it).
"""

#: most severe last, as MAV_SEVERITY counts down from EMERGENCY (0) to DEBUG (7)
STATUS_TEXT_SEVERITIES: tuple[str, ...] = (
    "debug",
    "info",
    "notice",
    "warning",
    "error",
    "critical",
    "alert",
    "emergency",
)
