"""Exhaustive test of the engagement state machine over every reachable mode and every event."""

from __future__ import annotations

import itertools

import pytest

from daemon.statemachine import OFFBOARD_STATES, Event, Mode, State, StateMachine, step


def _consistent(mode: Mode) -> bool:
    if mode.state in OFFBOARD_STATES:
        expected = State.OFFBOARD_ASSIST if mode.assist and mode.worker_ok else State.OFFBOARD_RAW
        return mode.offboard and mode.state is expected
    return mode.state is State.FAILSAFE or not mode.offboard


ALL_MODES = [
    m
    for m in (Mode(s, a, w, o) for s, a, w, o in itertools.product(State, *[(False, True)] * 3))
    if _consistent(m)
]


def _reachable() -> set[Mode]:
    seen = {Mode()}
    frontier = [Mode()]
    while frontier:
        mode = frontier.pop()
        for event in Event:
            new, _ = step(mode, event)
            if new not in seen:
                seen.add(new)
                frontier.append(new)
    return seen


@pytest.mark.parametrize("mode", ALL_MODES, ids=str)
@pytest.mark.parametrize("event", list(Event), ids=lambda e: e.value)
def test_every_transition_keeps_the_invariants(mode, event):
    new, actions = step(mode, event)
    assert _consistent(new)
    # offboard is only ever claimed from READY by a pilot's ENGAGE, with the start action
    if new.offboard and not mode.offboard:
        assert (
            mode.state is State.READY and event is Event.ENGAGE and actions == ("start_offboard",)
        )
    # giving up offboard always comes with an edge action that stops or releases it
    if mode.offboard and not new.offboard:
        assert actions and actions[0] in ("stop_offboard", "release")
    if "start_offboard" in actions:
        assert new.state in OFFBOARD_STATES
    if event is Event.SHUTDOWN:
        assert new.state is State.DISCONNECTED and not new.offboard
    if event is Event.LINK_LOST and mode.state is not State.DISCONNECTED:
        assert new.state is State.FAILSAFE and not new.offboard
    if event is Event.VEHICLE_REBOOT and mode.state is not State.DISCONNECTED:
        assert new.state is State.CONNECTED and not new.offboard
    # nothing but ENGAGE moves us into an offboard state from outside
    if new.state in OFFBOARD_STATES and mode.state not in OFFBOARD_STATES:
        assert event is Event.ENGAGE
    # ASSIST is only ever active with assistance on and a healthy worker
    if new.state is State.OFFBOARD_ASSIST:
        assert new.assist and new.worker_ok


def test_reachable_modes_are_all_consistent_and_cover_every_state():
    reachable = _reachable()
    assert all(_consistent(m) for m in reachable)
    assert {m.state for m in reachable} == set(State)


EXPECTED = [
    (Mode(), Event.LINK_UP, State.CONNECTED, ()),
    (Mode(State.CONNECTED), Event.READY, State.READY, ()),
    (Mode(State.READY), Event.NOT_READY, State.CONNECTED, ()),
    (Mode(State.READY), Event.ENGAGE, State.OFFBOARD_ASSIST, ("start_offboard",)),
    (Mode(State.READY, assist=False), Event.ENGAGE, State.OFFBOARD_RAW, ("start_offboard",)),
    (Mode(State.OFFBOARD_ASSIST, offboard=True), Event.ASSIST_TOGGLE, State.OFFBOARD_RAW, ()),
    (Mode(State.OFFBOARD_ASSIST, offboard=True), Event.WORKER_FAULT, State.OFFBOARD_RAW, ()),
    (
        Mode(State.OFFBOARD_RAW, worker_ok=False, offboard=True),
        Event.WORKER_HEALTHY,
        State.OFFBOARD_ASSIST,
        (),
    ),
    (Mode(State.OFFBOARD_ASSIST, offboard=True), Event.DISENGAGE, State.READY, ("stop_offboard",)),
    (Mode(State.OFFBOARD_ASSIST, offboard=True), Event.INPUT_LOST, State.FAILSAFE, ("hover",)),
    (Mode(State.FAILSAFE, offboard=True), Event.INPUT_TIMEOUT, State.FAILSAFE, ("stop_offboard",)),
    (Mode(State.FAILSAFE, offboard=True), Event.READY, State.FAILSAFE, ()),
    (Mode(State.FAILSAFE, offboard=True), Event.ENGAGE, State.OFFBOARD_ASSIST, ()),
    (Mode(State.FAILSAFE), Event.ENGAGE, State.FAILSAFE, ()),
    (Mode(State.FAILSAFE), Event.READY, State.READY, ()),
    (Mode(State.FAILSAFE), Event.LINK_UP, State.CONNECTED, ()),
    (Mode(State.OFFBOARD_RAW, offboard=True), Event.LINK_LOST, State.FAILSAFE, ("release",)),
    (Mode(State.OFFBOARD_RAW, offboard=True), Event.OFFBOARD_LOST, State.READY, ("release",)),
    (Mode(State.OFFBOARD_RAW, offboard=True), Event.VEHICLE_REBOOT, State.CONNECTED, ("release",)),
    (Mode(State.OFFBOARD_RAW, offboard=True), Event.WATCHDOG_TRIPPED, State.FAILSAFE, ("release",)),
    (
        Mode(State.OFFBOARD_RAW, offboard=True),
        Event.SHUTDOWN,
        State.DISCONNECTED,
        ("stop_offboard",),
    ),
    (Mode(State.CONNECTED), Event.ENGAGE, State.CONNECTED, ()),
    (Mode(), Event.READY, State.DISCONNECTED, ()),
]


@pytest.mark.parametrize(("mode", "event", "state", "actions"), EXPECTED)
def test_named_transitions(mode, event, state, actions):
    new, got = step(mode, event)
    assert (new.state, got) == (state, actions)


def test_machine_counts_transitions_and_full_flight_sequence():
    sm = StateMachine()
    for event in (Event.LINK_UP, Event.READY):
        assert sm.fire(event) == ()
    assert sm.fire(Event.ENGAGE) == ("start_offboard",)
    assert sm.mode.flying_pilot and sm.mode.assisted
    assert sm.fire(Event.INPUT_LOST) == ("hover",) and sm.mode.hovering
    assert sm.fire(Event.INPUT_TIMEOUT) == ("stop_offboard",)
    assert not sm.mode.hovering and sm.mode.state is State.FAILSAFE
    assert sm.transitions == 5
