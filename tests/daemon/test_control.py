"""The pure control step and the prepared-set tracker, run over many ticks on plain data."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.control import (
    KIND_HOVER,
    KIND_NONE,
    KIND_PILOT,
    PreparedTracker,
    control_step,
    prepared_for_tick,
    submit_flown_tick,
)
from daemon.statemachine import Mode, State
from daemon.worker import Answer, InferenceWorker
from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.selector import Selector
from vehicle.setpoints import SetpointConfig, hover_setpoint
from vehicle.state import VehicleState

ENGINE = EngineConfig()
SELECTOR = Selector(ENGINE)
SP = SetpointConfig()
ASSIST = Mode(State.OFFBOARD_ASSIST, offboard=True)
RAW = Mode(State.OFFBOARD_RAW, assist=False, offboard=True)
FAILSAFE = Mode(State.FAILSAFE, offboard=True)


def _inside(sp):
    lo, hi = SP.thrust_bounds
    return (
        sp.is_finite()
        and abs(sp.roll_rate_rad_s) <= SP.max_roll_rate_rad_s
        and abs(sp.pitch_rate_rad_s) <= SP.max_pitch_rate_rad_s
        and abs(sp.yaw_rate_rad_s) <= SP.max_yaw_rate_rad_s
        and lo <= sp.thrust <= hi
    )


def test_modes_decide_what_is_sent():
    state = VehicleState.level_hover()
    engine = IntentEngine(ENGINE, seed=0)
    out = control_step(ASSIST, (0.0, 0.5, 0.0), engine.prepared, state, SELECTOR, SP)
    assert out.kind == KIND_PILOT and out.assisted and not out.fallback
    assert out.setpoint.yaw_rate_rad_s > 0  # stick right -> turn right (FRD yaw rate positive)
    late = control_step(ASSIST, (0.0, 0.5, 0.0), None, state, SELECTOR, SP)
    assert late.kind == KIND_PILOT and not late.assisted and late.fallback
    hover = control_step(Mode(State.FAILSAFE, offboard=True), (1, 1, 1), None, state, SELECTOR, SP)
    assert hover.kind == KIND_HOVER and hover.setpoint == hover_setpoint(SP)
    idle = control_step(Mode(State.READY), (0.2, 0.0, 0.0), None, state, SELECTOR, SP)
    assert idle.kind == KIND_NONE and idle.setpoint is None


def test_assisted_loop_over_many_ticks_with_the_engine():
    engine = IntentEngine(ENGINE, seed=3)
    state = VehicleState.level_hover()
    rng = np.random.default_rng(0)
    for t in range(150):
        stick = (0.3, 0.4 * math.sin(t / 20) + 0.02 * rng.standard_normal(), 0.0)
        out = control_step(ASSIST, stick, engine.prepared, state, SELECTOR, SP)
        assert _inside(out.setpoint)
        engine.observe_and_prepare(out.raw, out.selection)
    assert engine.tick == 150


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e9, 1e9))


@settings(max_examples=60, deadline=None)
@given(
    stick=st.tuples(finite_or_not, finite_or_not, finite_or_not),
    roll=finite_or_not,
    pitch=finite_or_not,
    vn=finite_or_not,
    assisted=st.booleans(),
)
def test_setpoint_always_finite_and_inside_envelope(stick, roll, pitch, vn, assisted):
    state = VehicleState(roll_rad=roll, pitch_rad=pitch, vel_ned_m_s=(vn, 0.0, 0.0))
    out = control_step(ASSIST if assisted else RAW, stick, None, state, SELECTOR, SP)
    assert out.kind == KIND_PILOT and _inside(out.setpoint)
    assert np.isfinite(out.raw).all() and (np.abs(out.raw) <= 1).all()


def _answer(tick, submit_s, done_s):
    class Rec:
        prepared = f"set-for-{tick + 1}"

    return Answer(1, tick, Rec(), 100.0, submit_s, done_s)


def test_tracker_counts_a_miss_only_when_an_answer_was_due():
    tr = PreparedTracker(deadline_s=0.015)
    assert tr.for_tick(0, submitted_previous=False, worker_busy=False) == (None, False)
    tr.offer(_answer(0, 0.0, 0.005))
    assert tr.for_tick(1, True, False) == ("set-for-1", False)
    tr.offer(_answer(1, 0.02, 0.04))  # 20 ms: late
    assert tr.for_tick(2, True, False) == (None, True)
    assert tr.for_tick(3, False, True) == (None, True)  # still busy with an older job
    assert tr.for_tick(4, False, False) == ("set-for-2", False)  # re-engaged: latest, no miss
    assert tr.misses == 2


def test_sanitize_stick_matches_the_numpy_reference():
    """The scalar sanitize_stick gives numpy's clip of the finite values, bit for bit."""
    from daemon.control import sanitize_stick

    rng = np.random.default_rng(11)
    specials = [math.nan, math.inf, -math.inf, -0.0, 0.0, 1.0, -1.0, 1e300, -1e-320]
    for _ in range(300):
        values = rng.normal(0.0, 1.5, 3).tolist()
        for i in range(3):
            if rng.random() < 0.3:
                values[i] = specials[rng.integers(len(specials))]
        for stick in (tuple(values), np.array(values), list(values)):
            got, flagged = sanitize_stick(stick)
            ref = np.asarray(values, dtype=float)
            bad = ~np.isfinite(ref)
            expected = np.clip(np.where(bad, 0.0, ref), -1.0, 1.0)
            assert got.dtype == np.float64 and got.tobytes() == expected.tobytes()
            assert flagged == bool(bad.any())


def test_a_raw_tick_neither_uses_a_prepared_set_nor_misses_one():
    tr = PreparedTracker(deadline_s=0.015)
    tr.offer(_answer(0, 0.0, 0.005))
    assert prepared_for_tick(RAW, tr, 1, True, False) == (None, False)
    assert prepared_for_tick(ASSIST, tr, 1, True, False) == ("set-for-1", False)
    assert prepared_for_tick(ASSIST, tr, 2, True, False) == (None, True)


def test_only_a_tick_the_pilot_flew_is_handed_to_the_worker_with_its_vehicle_state():
    """The service's and the soak's hand-over: a real inline worker learns from the tick the
    pilot flew (with the vehicle's state as context), never from a hover."""
    cfg = load_config(SIM_CONFIG_PATH)
    worker_cfg = dataclasses.replace(cfg.worker, mode="inline")
    worker = InferenceWorker(cfg.engine, worker_cfg, cfg.control.period_s)
    worker.start()
    try:
        worker.poll(0.0, 1.0)  # the inline engine says it is ready, as the loop's first poll hears
        assert worker.ready
        state = VehicleState.level_hover()
        stick = (0.5, 0.1, 0.0)
        hover = control_step(FAILSAFE, stick, None, state, SELECTOR, SP)
        assert hover.kind == KIND_HOVER
        assert not submit_flown_tick(worker, 0, FAILSAFE, hover, state, 0.0)
        out = control_step(ASSIST, stick, None, state, SELECTOR, SP)
        assert submit_flown_tick(worker, 1, ASSIST, out, state, 0.0)
        answers = worker.poll(0.001, 1.0)
        assert [a.tick for a in answers] == [1]
    finally:
        worker.stop()
