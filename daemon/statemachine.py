"""Engagement state machine: DISCONNECTED -> CONNECTED -> READY -> OFFBOARD(ASSIST|RAW) -> FAILSAFE.

Pure and explicit: ``step(mode, event) -> (mode, actions)``. ``Mode`` carries the state
plus three flags (pilot's assistance switch, worker health, whether we currently claim
offboard). Actions tell the app what to do at the edge:

- ``"start_offboard"``: begin sending our setpoints (only from READY on ENGAGE),
- ``"stop_offboard"``: command hover and stop offboard so the autopilot holds,
- ``"release"``: stop claiming control without commanding anything (the link is gone, the
  vehicle rebooted, the autopilot left offboard itself, or the stall watchdog already acted),
- ``"hover"``: keep offboard but send the safe hover setpoint (input lost).

The app emits ENGAGE only for a pilot action (button or ``--auto-engage``) with a usable,
centred stick, so the machine never enters offboard otherwise. READY means: link up,
vehicle armed, stick usable.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from enum import StrEnum


class State(StrEnum):
    """Engagement states (OFFBOARD is split by whether assistance is active)."""

    DISCONNECTED = "DISCONNECTED"
    CONNECTED = "CONNECTED"
    READY = "READY"
    OFFBOARD_ASSIST = "OFFBOARD_ASSIST"
    OFFBOARD_RAW = "OFFBOARD_RAW"
    FAILSAFE = "FAILSAFE"


class Event(StrEnum):
    """Everything that can move the state machine."""

    LINK_UP = "link_up"
    LINK_LOST = "link_lost"
    READY = "ready"
    NOT_READY = "not_ready"
    ENGAGE = "engage"
    DISENGAGE = "disengage"
    ASSIST_TOGGLE = "assist_toggle"
    WORKER_FAULT = "worker_fault"
    WORKER_HEALTHY = "worker_healthy"
    INPUT_LOST = "input_lost"
    INPUT_TIMEOUT = "input_timeout"
    OFFBOARD_LOST = "offboard_lost"
    VEHICLE_REBOOT = "vehicle_reboot"
    WATCHDOG_TRIPPED = "watchdog_tripped"
    SHUTDOWN = "shutdown"


OFFBOARD_STATES = frozenset({State.OFFBOARD_ASSIST, State.OFFBOARD_RAW})


@dataclass(frozen=True)
class Mode:
    """The state and the flags that decide ASSIST vs RAW and whether we claim offboard."""

    state: State = State.DISCONNECTED
    assist: bool = True
    worker_ok: bool = True
    offboard: bool = False

    @property
    def flying_pilot(self) -> bool:
        """Whether this tick sends the pilot's (shaped, maybe assisted) setpoint."""
        return self.state in OFFBOARD_STATES

    @property
    def hovering(self) -> bool:
        """Whether this tick sends the safe hover setpoint inside offboard."""
        return self.state is State.FAILSAFE and self.offboard

    @property
    def assisted(self) -> bool:
        """Whether assistance is active (the tick may still fly raw on a deadline miss)."""
        return self.state is State.OFFBOARD_ASSIST


def _offboard_state(assist: bool, worker_ok: bool) -> State:
    return State.OFFBOARD_ASSIST if assist and worker_ok else State.OFFBOARD_RAW


def step(mode: Mode, event: Event) -> tuple[Mode, tuple[str, ...]]:
    """Apply one event; returns the new mode and the edge actions. Unhandled events change
    nothing."""
    s = mode.state
    rep = dataclasses.replace
    if event is Event.SHUTDOWN:
        return Mode(State.DISCONNECTED, mode.assist, mode.worker_ok, False), (
            ("stop_offboard",) if mode.offboard else ()
        )
    if event in (Event.LINK_LOST, Event.VEHICLE_REBOOT):
        if s is State.DISCONNECTED:
            return mode, ()
        target = State.FAILSAFE if event is Event.LINK_LOST else State.CONNECTED
        return rep(mode, state=target, offboard=False), (("release",) if mode.offboard else ())
    if event is Event.ASSIST_TOGGLE:
        assist = not mode.assist
        state = _offboard_state(assist, mode.worker_ok) if s in OFFBOARD_STATES else s
        return rep(mode, assist=assist, state=state), ()
    if event in (Event.WORKER_FAULT, Event.WORKER_HEALTHY):
        ok = event is Event.WORKER_HEALTHY
        state = _offboard_state(mode.assist, ok) if s in OFFBOARD_STATES else s
        return rep(mode, worker_ok=ok, state=state), ()
    if event is Event.LINK_UP:
        if s is State.DISCONNECTED or (s is State.FAILSAFE and not mode.offboard):
            return rep(mode, state=State.CONNECTED), ()
        return mode, ()
    if event is Event.READY:
        if s is State.CONNECTED or (s is State.FAILSAFE and not mode.offboard):
            return rep(mode, state=State.READY), ()
        return mode, ()
    if event is Event.NOT_READY:
        if s is State.READY:
            return rep(mode, state=State.CONNECTED), ()
        return mode, ()
    if event is Event.ENGAGE:
        if s is State.READY:
            return rep(mode, state=_offboard_state(mode.assist, mode.worker_ok), offboard=True), (
                "start_offboard",
            )
        if s is State.FAILSAFE and mode.offboard:
            return rep(mode, state=_offboard_state(mode.assist, mode.worker_ok)), ()
        return mode, ()
    if event is Event.DISENGAGE:
        if s in OFFBOARD_STATES:
            return rep(mode, state=State.READY, offboard=False), ("stop_offboard",)
        if s is State.FAILSAFE and mode.offboard:
            return rep(mode, offboard=False), ("stop_offboard",)
        return mode, ()
    if event is Event.INPUT_LOST:
        if s in OFFBOARD_STATES:
            return rep(mode, state=State.FAILSAFE), ("hover",)
        return mode, ()
    if event is Event.INPUT_TIMEOUT:
        if s is State.FAILSAFE and mode.offboard:
            return rep(mode, offboard=False), ("stop_offboard",)
        return mode, ()
    if event in (Event.OFFBOARD_LOST, Event.WATCHDOG_TRIPPED):
        if not mode.offboard:
            return mode, ()
        target = (
            State.READY if event is Event.OFFBOARD_LOST and s in OFFBOARD_STATES else State.FAILSAFE
        )
        return rep(mode, state=target, offboard=False), ("release",)
    raise ValueError(f"unknown event {event!r}; allowed are {', '.join(e.value for e in Event)}")


class StateMachine:
    """Holds the current mode and applies events, recording the last transition for the log."""

    def __init__(self, mode: Mode | None = None) -> None:
        self.mode = mode or Mode()
        self.transitions = 0

    def fire(self, event: Event) -> tuple[str, ...]:
        """Apply ``event``; returns the actions the app must carry out."""
        new, actions = step(self.mode, event)
        if new != self.mode:
            self.transitions += 1
        self.mode = new
        return actions
