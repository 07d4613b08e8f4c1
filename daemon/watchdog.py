"""Independent stall watchdog: a thread that acts when the control loop stops ticking.

MAVSDK keeps re-sending the last setpoint on its own threads, so a stalled Python
loop would keep the vehicle flying its last command. ``StallWatchdog`` runs outside
the event loop: the loop calls ``kick()`` every healthy tick; if no kick arrives for
``stall_s`` while ``armed`` (we claim offboard), the thread calls ``on_stall()`` once
(the app passes a thread-safe "hover then stop offboard" from the link), and the
systemd watchdog stops being fed because feeding happens only from healthy ticks.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
import traceback
from collections.abc import Callable

log = logging.getLogger("teleopd.watchdog")


class StallWatchdog:
    """Watches the loop's heartbeat from its own thread; trips once per stall."""

    def __init__(
        self,
        stall_s: float,
        on_stall: Callable[[float], None],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.stall_s = stall_s
        self.on_stall = on_stall
        self.clock = clock
        self.armed = False
        self.trips = 0
        self.last_trip_s: float | None = None
        self.tripped = False
        self._last_kick = clock()
        self._loop_thread_id: int | None = None
        self.stall_stack = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._run, name="teleopd-stall-watchdog", daemon=True
        )

    def start(self) -> None:
        """Start the watchdog thread (call it from the loop's thread: that thread's stack is logged
        on a trip)."""
        self._loop_thread_id = threading.get_ident()
        self._last_kick = self.clock()
        self._thread.start()

    def kick(self) -> None:
        """Called by the loop once per tick."""
        self._last_kick = self.clock()

    def acknowledge(self) -> bool:
        """Called by the loop after a stall: returns True once if the watchdog tripped since."""
        if self.tripped:
            self.tripped = False
            return True
        return False

    def _run(self) -> None:
        poll_s = max(0.002, self.stall_s / 10.0)
        while not self._stop.wait(poll_s):
            silent_s = self.clock() - self._last_kick
            if self.armed and silent_s > self.stall_s and not self.tripped:
                self.tripped = True
                self.armed = False
                self.trips += 1
                self.last_trip_s = self.clock()
                frame = sys._current_frames().get(self._loop_thread_id or -1)
                self.stall_stack = (
                    "".join(traceback.format_stack(frame)[-8:]) if frame is not None else ""
                )
                log.error(
                    "control loop stalled for %.0f ms: commanding hover and stopping offboard; "
                    "loop is at:\n%s",
                    silent_s * 1e3,
                    self.stall_stack,
                )
                try:
                    self.on_stall(silent_s)
                except Exception:  # the watchdog must survive whatever the link does
                    log.exception("stall action failed")

    def stop(self) -> None:
        """Stop the thread (at shutdown)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)
