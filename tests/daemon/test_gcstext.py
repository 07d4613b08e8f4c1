"""Ground-station texts (daemon/gcstext.py): wording limits, what each state change says, the
per-condition rate limit, raw-fallback runs; on a simulated clock."""

from __future__ import annotations

import itertools

from daemon.gcstext import MAX_TEXT_CHARS, PREFIX, SEVERITIES, GcsAnnouncer
from daemon.statemachine import Event, Mode, State, step

PERIOD_S = 0.02


def _all_modes() -> list[Mode]:
    return [
        Mode(state, assist, worker_ok, offboard)
        for state, assist, worker_ok, offboard in itertools.product(
            State, (True, False), (True, False), (True, False)
        )
    ]


def test_every_state_change_gives_at_most_one_prefixed_short_text_of_a_known_severity():
    seen = set()
    for mode in _all_modes():
        for event in Event:
            after, _ = step(mode, event)
            gcs = GcsAnnouncer(rate_limit_s=0.0, min_severity="debug")
            gcs.transition(0.0, mode, after, event)
            texts = gcs.due(0.0)
            assert len(texts) <= 1
            for t in texts:
                assert t.text.startswith(PREFIX) and len(t.text) <= MAX_TEXT_CHARS, t
                assert t.text.isascii() and t.severity in SEVERITIES
                seen.add(t.text)
            if after.offboard != mode.offboard:  # engaging or releasing is always announced
                assert texts, (mode, event)
    assert "teleopd: engaged, assist on" in seen
    assert "teleopd: released by pilot" in seen
    assert "teleopd: stick lost: hovering" in seen
    assert "teleopd: loop back after a stall: released" in seen
    assert any(t.startswith("teleopd: shutting down") for t in seen)


def test_a_long_reason_is_cut_to_the_statustext_field():
    gcs = GcsAnnouncer()
    flying = Mode(State.OFFBOARD_ASSIST, offboard=True)
    gcs.transition(0.0, flying, Mode(State.READY), Event.OFFBOARD_LOST, "released: " + "x" * 80)
    [text] = gcs.due(0.0)
    assert len(text.text) == MAX_TEXT_CHARS and text.severity == "warning"


def _flap(gcs: GcsAnnouncer, hz: float, seconds: float) -> list[tuple[float, str]]:
    """Toggle assistance at ``hz`` while flying, ticking at 50 Hz; returns (time, text) sent."""
    mode = Mode(State.OFFBOARD_ASSIST, offboard=True)
    sent = []
    next_toggle = 0.0
    for tick in range(int(seconds / PERIOD_S) + 100):  # and 2 s of quiet after the flapping
        now = tick * PERIOD_S
        if now < seconds and now >= next_toggle - 1e-9:
            after, _ = step(mode, Event.ASSIST_TOGGLE)
            gcs.transition(now, mode, after, Event.ASSIST_TOGGLE)
            mode = after
            next_toggle += 1.0 / hz
        sent += [(now, t.text) for t in gcs.due(now)]
    return sent


def test_a_condition_flapping_at_10_hz_gives_at_most_one_text_per_second_and_ends_current():
    gcs = GcsAnnouncer(rate_limit_s=1.0)
    sent = _flap(gcs, hz=10.0, seconds=5.0)
    times = [t for t, _ in sent]
    assert all(b - a >= 1.0 - 1e-9 for a, b in zip(times, times[1:], strict=False))
    assert 4 <= len(sent) <= 6  # the first at once, then one per second of flapping
    # 50 toggles: an even number, so assistance ends on; so does the ground station
    assert sent[-1][1] == "teleopd: assist on"
    assert gcs.suppressed > 40


def test_a_flap_back_to_what_was_sent_last_is_not_repeated():
    gcs = GcsAnnouncer(rate_limit_s=1.0)
    sent = _flap(gcs, hz=10.0, seconds=0.2)  # off, then on inside the window: on is news
    assert sent == [(0.0, "teleopd: raw (assist off)"), (1.0, "teleopd: assist on")]
    gcs = GcsAnnouncer(rate_limit_s=1.0)
    mode = Mode(State.OFFBOARD_ASSIST, offboard=True)
    raw, _ = step(mode, Event.ASSIST_TOGGLE)
    gcs.transition(0.0, mode, raw, Event.ASSIST_TOGGLE)
    assert [t.text for t in gcs.due(0.0)] == ["teleopd: raw (assist off)"]
    gcs.transition(0.3, raw, mode, Event.ASSIST_TOGGLE)  # back on: held (window closed)
    gcs.transition(0.4, mode, raw, Event.ASSIST_TOGGLE)  # off again: what was sent last
    assert gcs.due(0.5) == [] and gcs.due(1.5) == []


def test_different_conditions_do_not_hold_each_other_back():
    gcs = GcsAnnouncer(rate_limit_s=1.0)
    flying = Mode(State.OFFBOARD_ASSIST, offboard=True)
    gcs.transition(0.0, Mode(State.READY), flying, Event.ENGAGE)
    raw, _ = step(flying, Event.WORKER_FAULT)
    gcs.transition(0.02, flying, raw, Event.WORKER_FAULT)
    gcs.tick(0.02, raw, False, worker_restarts=1)
    texts = gcs.due(0.02)
    assert [t.condition for t in texts] == ["engage", "worker", "restart"]
    assert [t.severity for t in texts] == ["notice", "warning", "warning"]


def test_min_severity_and_off_switch():
    flying = Mode(State.OFFBOARD_ASSIST, offboard=True)
    raw, _ = step(flying, Event.ASSIST_TOGGLE)
    quiet = GcsAnnouncer(min_severity="warning")
    quiet.transition(0.0, flying, raw, Event.ASSIST_TOGGLE)  # info: below the minimum
    quiet.transition(0.0, flying, Mode(State.FAILSAFE), Event.LINK_LOST)  # critical
    assert [t.severity for t in quiet.due(0.0)] == ["critical"]
    off = GcsAnnouncer(enabled=False)
    off.transition(0.0, flying, Mode(State.FAILSAFE), Event.LINK_LOST)
    assert off.due(0.0) == []


def test_a_run_of_raw_fallbacks_is_announced_once_after_raw_fallback_s_and_its_end_too():
    gcs = GcsAnnouncer(raw_fallback_s=0.5, rate_limit_s=1.0)
    mode = Mode(State.OFFBOARD_ASSIST, offboard=True)
    sent = []
    for tick in range(200):
        now = tick * PERIOD_S
        miss = 50 <= tick < 110 and tick % 2 == 0  # a slow worker: every other tick, 1.2 s
        gcs.tick(now, mode, miss, worker_restarts=0)
        sent += [(tick, t.text) for t in gcs.due(now)]
    assert [t for _, t in sent] == [
        "teleopd: assist late 0.5 s: flying raw",
        "teleopd: assist on time again",
    ]
    assert sent[0][0] == 50 + 26  # the first miss at or after 0.5 s into the run
    assert sent[1][0] == 50 + 26 + 50  # its end (tick 113) waited for the rate-limit window


def test_short_miss_runs_and_misses_outside_assistance_stay_quiet():
    gcs = GcsAnnouncer(raw_fallback_s=0.5)
    assisted = Mode(State.OFFBOARD_ASSIST, offboard=True)
    raw = Mode(State.OFFBOARD_RAW, assist=False, offboard=True)
    for tick in range(300):
        now = tick * PERIOD_S
        gcs.tick(now, assisted if tick < 100 else raw, tick % 30 < 10 or tick >= 100, 0)
        assert gcs.due(now) == []


def test_shutdown_flushes_held_back_texts():
    gcs = GcsAnnouncer(rate_limit_s=1.0)
    flying = Mode(State.OFFBOARD_ASSIST, offboard=True)
    raw, _ = step(flying, Event.ASSIST_TOGGLE)
    gcs.transition(0.0, flying, raw, Event.ASSIST_TOGGLE)
    gcs.due(0.0)
    gcs.transition(0.1, raw, flying, Event.ASSIST_TOGGLE)
    after, _ = step(flying, Event.SHUTDOWN)
    gcs.transition(0.2, flying, after, Event.SHUTDOWN)
    assert [t.text for t in gcs.due(0.2, flush=True)] == [
        "teleopd: assist on",
        "teleopd: shutting down: hover, released",
    ]


def test_stick_unplugged_outside_offboard_and_back():
    gcs = GcsAnnouncer(rate_limit_s=0.0)
    gcs.stick_event(0.0, "unplugged", Mode(State.READY))
    gcs.stick_event(0.0, "unplugged", Mode(State.OFFBOARD_ASSIST, offboard=True))  # INPUT_LOST's
    gcs.stick_event(1.0, "plugged", Mode(State.CONNECTED))
    gcs.stick_event(1.0, "engage", Mode(State.CONNECTED))
    assert [(t.severity, t.text) for t in gcs.due(1.0)] == [
        ("warning", "teleopd: stick unplugged"),
        ("notice", "teleopd: stick back: centre it to use it"),
    ]


def test_the_stall_text_is_critical_and_obeys_the_switches():
    stall = GcsAnnouncer().stall_text()
    assert stall.severity == "critical" and stall.text.startswith("teleopd: loop stalled")
    assert GcsAnnouncer(enabled=False).stall_text() is None
    assert GcsAnnouncer(min_severity="alert").stall_text() is None
