"""Ground-station texts: what the pilot's QGroundControl or Mission Planner shows of the daemon.

The daemon's own state changes (engaged and released, assistance on and off, a run of raw
fallbacks, a worker restart, the stick lost and back, the stall watchdog, shutdown) become
short MAVLink STATUSTEXTs, ``teleopd:``-prefixed and at most ``MAX_TEXT_CHARS`` long, with
a MAV_SEVERITY name (``SEVERITIES``, least to most severe).

Pure: ``GcsAnnouncer`` is fed once per tick with what happened (``transition``,
``stick_event``, ``tick``) and ``due(now_s)`` returns the texts to send now; the app
hands them to the link. Each condition (``engage``, ``assist``, ``stick``, ...) sends at
most one text per ``gcs.rate_limit_s``: a change inside that window is held back, and
only the latest held-back text goes out when the window ends, unless it says again what
was sent last (a condition that flapped back). So a condition flapping at any rate costs
at most one text per window, and the ground station still ends on the current state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from daemon.statemachine import Event, Mode
from vehicle.severity import STATUS_TEXT_SEVERITIES

SEVERITIES: tuple[str, ...] = STATUS_TEXT_SEVERITIES
PREFIX = "teleopd: "
MAX_TEXT_CHARS = 50  # the STATUSTEXT text field
RUN_GAP_S = 0.1  # deadline misses closer than this belong to one run of raw fallbacks

_RELEASE_REASONS: dict[Event, tuple[str, str]] = {
    Event.DISENGAGE: ("notice", "released by pilot"),
    Event.OFFBOARD_LOST: ("warning", "released: autopilot left offboard"),
    Event.LINK_LOST: ("critical", "released: autopilot link lost"),
    Event.VEHICLE_REBOOT: ("critical", "released: autopilot rebooted"),
    Event.WATCHDOG_TRIPPED: ("warning", "loop back after a stall: released"),
    Event.INPUT_TIMEOUT: ("critical", "stick lost too long: released"),
}


@dataclass(frozen=True)
class GcsText:
    """One text for the ground station."""

    condition: str
    severity: str
    text: str


@dataclass
class _Window:
    last_sent_s: float = -1e18
    last_text: str = ""
    pending: GcsText | None = None


def severity_rank(name: str) -> int:
    """Position of a severity name in ``SEVERITIES`` (higher is more severe)."""
    return SEVERITIES.index(name)


def make_text(message: str) -> str:
    """``teleopd: <message>``, cut to ``MAX_TEXT_CHARS`` characters of ASCII."""
    text = (PREFIX + message).encode("ascii", "replace").decode()
    return text[:MAX_TEXT_CHARS]


@dataclass
class GcsAnnouncer:
    """Turns the daemon's state changes into rate-limited ground-station texts."""

    enabled: bool = True
    min_severity: str = "info"
    rate_limit_s: float = 1.0
    raw_fallback_s: float = 0.5
    _windows: dict[str, _Window] = field(default_factory=dict)
    _ready: list[GcsText] = field(default_factory=list)
    _miss_run_since_s: float | None = None
    _miss_run_announced: bool = False
    _last_miss_s: float = 0.0
    _restarts: int = 0
    suppressed: int = 0

    @classmethod
    def from_config(cls, cfg: object) -> GcsAnnouncer:
        """From a ``GcsConfig`` (``gcs`` section)."""
        return cls(
            enabled=cfg.status_text,
            min_severity=cfg.min_severity,
            rate_limit_s=cfg.rate_limit_s,
            raw_fallback_s=cfg.raw_fallback_s,
        )

    # ------------------------------------------------------------ inputs
    def offer(self, now_s: float, condition: str, severity: str, message: str) -> None:
        """Queue one text for ``condition``: sent at the next ``due`` unless its window is
        closed (then it waits, replacing any older held-back text of that condition)."""
        if not self.enabled or severity_rank(severity) < severity_rank(self.min_severity):
            return
        item = GcsText(condition, severity, make_text(message))
        window = self._windows.setdefault(condition, _Window())
        if now_s - window.last_sent_s >= self.rate_limit_s and window.pending is None:
            self._send(window, item, now_s)
        else:
            if window.pending is not None:
                self.suppressed += 1
            window.pending = item

    def transition(
        self, now_s: float, before: Mode, after: Mode, event: Event, reason: str | None = None
    ) -> None:
        """One state-machine step (call it for every fired event); ``reason`` words a release
        the event alone does not explain (an offboard refusal, the autopilot's new mode)."""
        if before == after:
            return
        if event is Event.SHUTDOWN:
            words = "shutting down: hover, released" if before.offboard else "shutting down"
            self.offer(now_s, "shutdown", "notice", words)
            return
        if after.offboard and not before.offboard:
            self.offer(now_s, "engage", "notice", "engaged, " + _assist_words(after))
            return
        if before.offboard and not after.offboard:
            severity, words = _RELEASE_REASONS.get(event, ("warning", f"released ({event.value})"))
            self.offer(now_s, "engage", severity, reason or words)
            return
        if event is Event.INPUT_LOST and after.hovering:
            self.offer(now_s, "stick", "critical", "stick lost: hovering")
            return
        if before.flying_pilot and after.flying_pilot and before.state is not after.state:
            if event in (Event.WORKER_FAULT, Event.WORKER_HEALTHY):
                if event is Event.WORKER_FAULT:
                    self.offer(now_s, "worker", "warning", "assist lost: worker fault, raw")
                else:
                    self.offer(now_s, "worker", "info", "worker back: assist on")
            else:
                self.offer(now_s, "assist", "info", _assist_words(after))
        elif event is Event.ENGAGE and before.hovering and after.flying_pilot:
            self.offer(now_s, "stick", "notice", "stick back: flying, " + _assist_words(after))

    def stall_text(self) -> GcsText | None:
        """The stall watchdog's text, sent from its own thread at once (no rate limit: it acts
        at most once per engagement); None if texts are off."""
        if not self.enabled or severity_rank("critical") < severity_rank(self.min_severity):
            return None
        return GcsText("watchdog", "critical", make_text("loop stalled: hover, leaving offboard"))

    def stick_event(self, now_s: float, event: str, mode: Mode) -> None:
        """A joystick event of this tick ("unplugged", "plugged")."""
        if event == "unplugged" and not mode.offboard:  # in offboard: the INPUT_LOST text
            self.offer(now_s, "stick", "warning", "stick unplugged")
        elif event == "plugged":
            self.offer(now_s, "stick", "notice", "stick back: centre it to use it")

    def tick(self, now_s: float, mode: Mode, deadline_miss: bool, worker_restarts: int) -> None:
        """Per-tick conditions: runs of raw fallbacks while assisted, worker restarts.

        Deadline misses less than ``RUN_GAP_S`` apart form one run (a slow worker misses every
        other tick); a run that lasts ``raw_fallback_s`` is announced once, and its end too.
        """
        if worker_restarts > self._restarts:
            self.offer(now_s, "restart", "warning", f"worker restarting ({worker_restarts})")
        self._restarts = worker_restarts
        if deadline_miss and mode.assisted:
            if self._miss_run_since_s is None:
                self._miss_run_since_s = now_s
            self._last_miss_s = now_s
            run_s = now_s - self._miss_run_since_s
            if not self._miss_run_announced and run_s >= self.raw_fallback_s:
                self._miss_run_announced = True
                self.offer(now_s, "fallback", "warning", f"assist late {run_s:.1f} s: flying raw")
        elif self._miss_run_since_s is not None and now_s - self._last_miss_s >= RUN_GAP_S:
            if self._miss_run_announced and mode.assisted:
                self.offer(now_s, "fallback", "info", "assist on time again")
            self._miss_run_since_s = None
            self._miss_run_announced = False

    # ------------------------------------------------------------ output
    def due(self, now_s: float, flush: bool = False) -> list[GcsText]:
        """The texts to send now: new ones, and held-back ones whose window has ended (all of
        them with ``flush``, at shutdown)."""
        fresh, self._ready = self._ready, []
        for window in self._windows.values():
            item = window.pending
            if item is not None and (flush or now_s - window.last_sent_s >= self.rate_limit_s):
                window.pending = None
                if item.text == window.last_text:
                    self.suppressed += 1
                    continue
                self._send(window, item, now_s)
        held, self._ready = self._ready, []
        return held + fresh  # the held-back ones are older news

    def _send(self, window: _Window, item: GcsText, now_s: float) -> None:
        window.last_sent_s = now_s
        window.last_text = item.text
        self._ready.append(item)


def _assist_words(mode: Mode) -> str:
    if mode.assisted:
        return "assist on"
    return "raw (assist off)" if not mode.assist else "raw (worker not ready)"
