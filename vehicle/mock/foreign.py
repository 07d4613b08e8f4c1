"""A foreign component on the vehicle's MAVLink network, for the fault rig and the fuzz tests.

``ForeignComponent(mock, component_id=191).start()`` sends, through ``mock.inject`` (so on
the very radio or TCP stream the autopilot uses, in both flavours), frames carrying the
autopilot's *system* id and another *component* id, as a camera, gimbal, radio or second
companion computer would, or something malicious on a telemetry radio: plausible but wrong
ATTITUDE (banked), LOCAL_POSITION_NED and GLOBAL_POSITION_INT (elsewhere, moving),
EXTENDED_SYS_STATE (on the ground) and HEARTBEAT stating the autopilot's type with another
flight mode (PX4 POSCTL, ArduCopter LAND) and disarmed. It keeps sending while the
autopilot is frozen or rebooting, so its heartbeats would keep a dead autopilot looking
alive to anyone who believed them. ``stop()`` ends it; ``sent`` counts frames.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.mock.ardupilot import AP_MODES
from vehicle.mock.px4 import px4_custom_mode

#: What the foreign component claims (the vehicle hovers level near the origin at 2 m).
FOREIGN_ATTITUDE_RAD = (0.5, -0.4, 2.0)
FOREIGN_RATES_RAD_S = (0.8, -0.6, 1.2)
FOREIGN_POS_NED_M = (30.0, -20.0, -15.0)
FOREIGN_VEL_NED_M_S = (4.0, -3.0, 1.0)


class ForeignComponent:
    """Sends plausible telemetry as component ``component_id`` of the mock's system."""

    def __init__(
        self,
        mock: Any,
        component_id: int = 191,
        rate_hz: float = 50.0,
        heartbeat_hz: float = 2.0,
    ) -> None:
        self.mock = mock
        self.autopilot = mock.config.autopilot
        self.component_id = int(component_id)
        self.rate_hz = float(rate_hz)
        self.heartbeat_hz = float(heartbeat_hz)
        self._mav = mavlink.MAVLink(
            None, srcSystem=mock.config.system_id, srcComponent=self.component_id
        )
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.sent = 0

    def heartbeat(self) -> bytes:
        """A HEARTBEAT of the autopilot's type and system: another mode, disarmed."""
        if self.autopilot == "px4":
            kind, custom = mavlink.MAV_AUTOPILOT_PX4, px4_custom_mode("POSCTL")
        else:
            kind, custom = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, AP_MODES["LAND"]
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        msg = mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, kind, base, custom, mavlink.MAV_STATE_STANDBY, 3
        )
        return msg.pack(self._mav)

    def telemetry(self, time_boot_ms: int) -> list[bytes]:
        """One round of the streamed messages."""
        (roll, pitch, yaw), (p, q, r) = FOREIGN_ATTITUDE_RAD, FOREIGN_RATES_RAD_S
        (x, y, z), (vx, vy, vz) = FOREIGN_POS_NED_M, FOREIGN_VEL_NED_M_S
        msgs = [
            mavlink.MAVLink_attitude_message(time_boot_ms, roll, pitch, yaw, p, q, r),
            mavlink.MAVLink_local_position_ned_message(time_boot_ms, x, y, z, vx, vy, vz),
            mavlink.MAVLink_global_position_int_message(
                time_boot_ms, 473977433, 85455957, 489330, 0, 400, -300, 100, 9000
            ),
            mavlink.MAVLink_extended_sys_state_message(0, mavlink.MAV_LANDED_STATE_ON_GROUND),
        ]
        return [m.pack(self._mav) for m in msgs]

    def start(self) -> ForeignComponent:
        """Start sending on its own thread."""
        self._thread = threading.Thread(target=self._run, name="foreign-component", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        t0 = time.monotonic()
        next_heartbeat = t0
        period = 1.0 / self.rate_hz
        while not self._stop.wait(period):
            now = time.monotonic()
            packets = self.telemetry(int((now - t0) * 1e3) + 1)
            if now >= next_heartbeat:
                packets.append(self.heartbeat())
                next_heartbeat = now + 1.0 / self.heartbeat_hz
            for packet in packets:
                self.mock.inject(packet)
            self.sent += len(packets)

    def stop(self) -> None:
        """Stop sending."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)

    def __enter__(self) -> ForeignComponent:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
