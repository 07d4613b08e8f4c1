"""Rate keeper, stall watchdog, sd_notify and the inference worker in its three modes."""

from __future__ import annotations

import dataclasses
import socket
import threading
import time

import numpy as np
import pytest

from daemon.config import build_section
from daemon.ratekeeper import RateKeeper
from daemon.sdnotify import SdNotifier
from daemon.watchdog import StallWatchdog
from daemon.worker import InferenceWorker
from intent.config import EngineConfig
from intent.selector import Selector
from lab.faultplan import FaultPlan


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_ratekeeper_schedule_does_not_drift_and_skips_missed_slots():
    clock = FakeClock()
    rk = RateKeeper(50.0, lag_warn_s=0.005, clock=clock)
    slots = []
    for _ in range(10):
        slots.append(rk.next_slot())
        clock.t = slots[-1] + 0.001  # always start 1 ms late
        assert rk.mark_started(clock.t) == pytest.approx(0.001)
    assert slots == pytest.approx(
        [100.0 + 0.02 * i for i in range(10)]
    )  # lateness does not accumulate
    clock.t += 0.1  # a 100 ms hiccup
    slot = rk.next_slot()
    assert rk.skipped == 4 and slot == pytest.approx(100.0 + 0.02 * 14)
    rk.mark_started(clock.t)
    assert rk.lagging_ticks == 1


async def test_ratekeeper_sleeps_to_the_schedule():
    rk = RateKeeper(100.0)
    for _ in range(5):
        await rk.wait()
    assert rk.tick == 4 and rk.scheduled_s == pytest.approx(rk.start_s + 0.04)
    assert time.monotonic() >= rk.scheduled_s


def test_watchdog_trips_once_when_armed_and_silent():
    tripped = threading.Event()
    calls = []
    wd = StallWatchdog(0.05, lambda silent: (calls.append(silent), tripped.set()))
    wd.start()
    try:
        for _ in range(10):  # healthy loop, armed: no trip
            wd.armed = True
            wd.kick()
            time.sleep(0.01)
        assert not calls
        assert tripped.wait(2.0)
        time.sleep(0.1)
        assert len(calls) == 1 and calls[0] > 0.05 and not wd.armed
        assert wd.acknowledge() and not wd.acknowledge()
    finally:
        wd.stop()


def test_sdnotify_speaks_the_datagram_protocol(tmp_path):
    path = str(tmp_path / "notify.sock")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(path)
    try:
        n = SdNotifier.from_environ({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "500000"})
        assert n.enabled and n.watchdog_usec == 500000
        assert n.ready("flying") and n.watchdog() and n.stopping()
        got = [server.recv(4096).decode() for _ in range(3)]
        assert got == ["READY=1\nSTATUS=flying", "WATCHDOG=1", "STOPPING=1"]
        n.close()
    finally:
        server.close()
    outside = SdNotifier.from_environ({})
    assert not outside.enabled and not outside.ready() and not outside.watchdog()


def _drive(worker, ticks, period_s=0.02, deadline_s=0.015):
    """Wait for the worker to be ready, then submit ``ticks`` (an int or a range) at
    ``period_s``."""
    selector = Selector(EngineConfig())
    answers, events, submitted = [], [], []
    t_end = time.monotonic() + 20
    while not worker.ready and time.monotonic() < t_end:
        worker.poll(time.monotonic(), deadline_s)
        time.sleep(0.01)
    assert worker.ready
    for tick in range(ticks) if isinstance(ticks, int) else ticks:
        now = time.monotonic()
        answers += worker.poll(now, deadline_s)
        events += worker.take_events()
        raw = np.array([0.2, 0.1 * np.sin(tick / 5), 0.0])
        if worker.submit(tick, raw, selector.raw(raw), now):
            submitted.append(tick)
        time.sleep(period_s)
    t_end = time.monotonic() + 5
    while worker.busy and time.monotonic() < t_end:
        answers += worker.poll(time.monotonic(), deadline_s)
        time.sleep(0.005)
    events += worker.take_events()
    return answers, events, submitted


@pytest.mark.parametrize("mode", ["inline", "thread", "process"])
def test_worker_answers_every_tick_on_time(mode):
    worker = InferenceWorker(
        EngineConfig(),
        build_section("worker", {"mode": mode, "restart_after_misses": 10000}),
        period_s=0.02,
    )
    worker.start()
    try:
        answers, events, submitted = _drive(worker, 15, deadline_s=0.5)
    finally:
        worker.stop()
    # every accepted job is answered, in order (a busy worker refuses, never queues)
    assert [a.tick for a in answers] == submitted and len(submitted) >= 2
    assert events == [] and worker.restarts == 0
    assert worker.dropped_submissions == 15 - len(submitted)


@pytest.mark.parametrize("mode", ["inline", "thread", "process"])
def test_worker_hands_its_engine_state_over_and_a_new_worker_continues_it(mode):
    """A study carries one engine through a participant's trials: the state a worker sends at
    the end of one flight is the state of an engine fed the same ticks, and a worker started
    from it continues that engine, not a fresh one of its seed."""
    from intent.engine import IntentEngine

    cfg = build_section("worker", {"mode": mode, "restart_after_misses": 10000})

    def worker(state=None):
        w = InferenceWorker(EngineConfig(), cfg, 0.02, initial_state=state)
        w.start()
        return w

    first = worker()
    try:
        answers, _, submitted = _drive(first, 12, deadline_s=5.0)
        state = first.engine_state(timeout_s=10.0)
    finally:
        first.stop()
    assert state is not None and len(submitted) >= 2
    assert state["tick"] == len(submitted)  # every answered job is in the state
    mirror = IntentEngine(EngineConfig(), seed=cfg.seed)
    selector = Selector(EngineConfig())
    for tick in submitted:
        raw = np.array([0.2, 0.1 * np.sin(tick / 5), 0.0])
        mirror.observe_and_prepare(raw, selector.raw(raw), None)
    assert mirror.state_dict()["tick"] == state["tick"]
    np.testing.assert_allclose(mirror.state_dict()["history"], state["history"], rtol=1e-12)
    second = worker(state)
    try:
        _drive(second, 3, deadline_s=5.0)
        carried = second.engine_state(timeout_s=10.0)
    finally:
        second.stop()
    assert carried is not None and carried["tick"] > state["tick"]
    assert second.engine_state() is None  # stopped: nothing to ask


@pytest.mark.parametrize("mode", ["thread", "process"])
def test_worker_crash_and_hard_exit_restart_and_recover(mode):
    faults = FaultPlan(worker_crash_at_tick=3, worker_exit_at_tick=12 if mode == "process" else -1)
    cfg = dataclasses.replace(
        build_section("worker", {"mode": mode, "restart_after_misses": 10000}),
        restart_backoff_s=0.0,
    )  # hang detection off here: a loaded machine must not add restarts (hangs are tested below)
    worker = InferenceWorker(EngineConfig(), cfg, period_s=0.02, faults=faults)
    worker.start()
    try:
        answers, events = [], []
        for ticks in (
            range(0, 10),
            range(10, 20),
            range(20, 25),
        ):  # crash at 3, (process) hard exit at 12
            a, e, submitted = _drive(worker, ticks, period_s=0.03, deadline_s=5.0)
            answers, events = answers + a, events + e
    finally:
        worker.stop()
    expected_restarts = 2 if mode == "process" else 1
    assert worker.restarts == expected_restarts
    assert events == ["worker_fault", "worker_healthy"] * expected_restarts
    assert 3 not in {a.tick for a in answers}
    if mode == "process":
        assert 12 not in {a.tick for a in answers}
    last = [a.tick for a in answers if a.tick >= 20]
    assert last and last == submitted  # the replacement answers every job it accepts


def test_worker_slow_answers_are_late_and_a_hang_restarts():
    faults = FaultPlan(worker_delay_ms=40, worker_delay_from_tick=2, worker_delay_ticks=2)
    worker = InferenceWorker(
        EngineConfig(),
        build_section("worker", {"mode": "thread", "restart_after_misses": 50}),
        period_s=0.02,
        faults=faults,
    )
    worker.start()
    try:
        answers, _, _ = _drive(worker, 12, deadline_s=0.015)
    finally:
        worker.stop()
    late = {a.tick for a in answers if not a.on_time(0.015)}
    in_window = {a.tick for a in answers} & {2, 3}
    assert 2 in late and in_window <= late and worker.restarts == 0
    hang = FaultPlan(worker_delay_ms=2000, worker_delay_from_tick=1, worker_delay_ticks=1)
    worker = InferenceWorker(
        EngineConfig(),
        dataclasses.replace(
            build_section("worker", {"mode": "thread", "restart_after_misses": 5}),
            restart_backoff_s=0.0,
        ),
        period_s=0.02,
        faults=hang,
    )
    worker.start()
    try:
        _, events, _ = _drive(worker, 40)
    finally:
        worker.stop()
    assert worker.restarts >= 1 and events[:2] == ["worker_fault", "worker_healthy"]


def test_process_wire_format_carries_jobs_and_prepared_sets_exactly():
    """The worker process's pipe carries plain floats: jobs and prepared sets come back equal,
    bit for bit, with their numpy types (the engine and the selector see the same numbers)."""
    from daemon.worker import (
        job_from_wire,
        job_to_wire,
        prepared_from_wire,
        prepared_to_wire,
    )
    from intent.context import VehicleContext
    from intent.engine import IntentEngine
    from intent.selector import PreparedSet, Selection

    cfg = EngineConfig()
    engine, selector = IntentEngine(cfg, seed=3), Selector(cfg)
    rng = np.random.default_rng(5)
    selection = selector.raw(np.zeros(3))
    for tick in range(40):
        raw = np.clip(rng.normal(0.0, 0.4, 3), -1.0, 1.0)
        context = (
            None if tick % 2 else VehicleContext((tick, 1.0, -2.0), (0.5, 0, 0), 0.1, (0, 0, 0.2))
        )
        job = (tick, raw, selection, 12.5 + tick, context)
        back = job_from_wire(job_to_wire(job))
        assert back[0] == tick and back[3] == job[3] and back[4] == context
        assert back[1].dtype == np.float64 and back[1].tobytes() == raw.tobytes()
        assert isinstance(back[2], Selection) and back[2] == selection
        record = engine.observe_and_prepare(raw, selection, back[4])
        prepared = prepared_from_wire(prepared_to_wire(record.prepared))
        assert isinstance(prepared, PreparedSet) and prepared == record.prepared
        assert prepared.rule == record.prepared.rule
        assert prepared.tables == record.prepared.tables
        assert all(v.dtype == np.float64 for v in prepared.values + prepared.log_belief)
        # the loop selects the same primitive from either
        u = np.clip(raw + rng.normal(0.0, 0.2, 3), -1.0, 1.0)
        assert selector.select(prepared, u) == selector.select(record.prepared, u)
        selection = selector.select(record.prepared, raw)
    poisoned = (7, "poisoned", None, 1.0)  # the fault rig's: crosses as it is, fails in the worker
    assert job_from_wire(job_to_wire(poisoned)) == poisoned
