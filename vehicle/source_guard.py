"""Which MAVLink sender the link believes: the autopilot's own system and component id only.

MAVSDK 4.1 cannot be told this. Its ``Configuration`` sets only our own system/component
id; its telemetry plugin registers ATTITUDE, LOCAL_POSITION_NED, EXTENDED_SYS_STATE...
handlers for the whole system without a component filter; and its HEARTBEAT handling takes
the flight mode from any component's heartbeat (only the armed flag is limited to
component 1) and counts every component's heartbeat as the system being connected. So a
camera, gimbal, radio or second companion computer of the vehicle's system id could move
the attitude, position, velocity or mode the daemon acts on, or keep a dead autopilot
looking alive.

The link therefore reads those messages itself (MAVSDK's MAVLink-direct plugin, which
reports each message's sender) and passes each through ``AutopilotSource.accept``: the
autopilot's system id and component 1 (``MAV_COMP_ID_AUTOPILOT1``, the component MAVSDK
itself sends commands to and takes the armed flag from); everything else is dropped and
counted per sender and message. Without MAVLink signing a sender that forges the
autopilot's own ids cannot be told apart (the fuzz tests cover that case separately).
"""

from __future__ import annotations

import threading
from collections import Counter

MAV_COMP_ID_AUTOPILOT1 = 1


class AutopilotSource:
    """The one sender whose telemetry counts; counts what else was seen and dropped."""

    def __init__(self, system_id: int, component_id: int = MAV_COMP_ID_AUTOPILOT1) -> None:
        self.system_id = int(system_id)
        self.component_id = int(component_id)
        self._lock = threading.Lock()
        self._dropped: Counter[tuple[int, int, str]] = Counter()
        self.accepted = 0

    def accept(self, system_id: int, component_id: int, message: str) -> bool:
        """True for the autopilot's own message; False (and counted) for any other sender's."""
        if int(system_id) == self.system_id and int(component_id) == self.component_id:
            self.accepted += 1
            return True
        with self._lock:
            self._dropped[(int(system_id), int(component_id), message)] += 1
        return False

    @property
    def dropped_total(self) -> int:
        """How many messages from other senders were dropped."""
        with self._lock:
            return sum(self._dropped.values())

    def dropped(self) -> dict[str, int]:
        """Dropped messages per ``"sysid/compid MESSAGE"`` (for logs, STATUS and reports)."""
        with self._lock:
            items = sorted(self._dropped.items())
        return {f"{s}/{c} {name}": n for (s, c, name), n in items}
