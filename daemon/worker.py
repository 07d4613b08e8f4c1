"""Inference worker: ``engine.observe_and_prepare`` off the control loop, with a deadline and
restarts.

Modes (``worker.mode``): ``process`` (default; a spawned process, so neither the GIL
nor a crash there touches the loop), ``thread``, or ``inline`` (computed inside
``submit``; for tests and benchmarks). The loop calls, once per tick:

- ``poll(now_s) -> list[Answer]`` (never blocks) to collect answers and run health checks,
- ``submit(tick, raw, selection, now_s, context)`` to hand over the tick it just flew (dropped,
  returning False, while an earlier job is still in flight or the worker is starting).

An answer is *on time* when it was computed within ``deadline_s`` of its submission
(``CLOCK_MONOTONIC`` is system-wide, so the worker stamps completion itself). In inline mode
the worker stamps the submission too, on the same wall clock, as it computes: the answer is
ready when ``submit`` returns, so its lateness is its compute time, whatever clock the caller
runs on (the soak's is simulated; the supervision in ``poll`` stays on the caller's). A worker
that raises, dies, or leaves a job unanswered for ``restart_after_misses`` tick periods
is replaced (after ``restart_backoff_s``) by a fresh engine; ``events`` then reports
``"worker_fault"`` and, at its first on-time answer, ``"worker_healthy"``.

Fault injection is the lab's (``lab.faultplan.FaultPlan``), handed over as an object: with a
plan, each backend calls ``faults.before_prepare(tick, in_process)`` before the engine, inside
the worker itself, and a replacement worker gets ``faults.armed_after(tick)``. Without one
(``teleopd run``) there is nothing in the way.

The compiled LWPR kernels (``engine.lwpr_backend: numba``) are loaded by the new worker
before its engine, off the control loop (in the worker process, or the worker thread): from
numba's cache in about a second, or, on a cold cache, compiled for about a minute. Until the
worker reports ready the loop flies raw input (``submit`` refuses), and the startup timeout
is ``KERNEL_COMPILE_TIMEOUT_S`` while the kernels load. ``kernel_state`` ("loading",
"compiling", "numba", "numpy") and ``take_notices()`` ("kernel_compiling", "kernel_ready")
tell the loop, which logs them and puts them in STATUS.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from daemon.config import WorkerConfig
from daemon.realtime import below_the_loop
from daemon.worker_channel import FramedChannel
from intent.context import VehicleContext
from intent.selector import PreparedSet, Selection

log = logging.getLogger("teleopd.worker")

#: A new worker that has not reported ready by then is replaced.
STARTUP_TIMEOUT_S = 30.0
#: The same while it loads the LWPR kernels (a cold numba cache compiles them: about a minute
#: on this class of machine, a few on a slow companion computer).
KERNEL_COMPILE_TIMEOUT_S = 900.0


@dataclass(frozen=True)
class Answer:
    """One worker answer: the TickRecord for ``tick`` (or an error), with its timing.

    From a worker process ``record`` is a ``RemoteRecord`` (its ``prepared`` set only, which is
    all the loop reads); the thread and inline modes hand over the engine's ``TickRecord``.
    """

    generation: int
    tick: int
    record: Any
    compute_us: float
    submit_s: float
    done_s: float
    error: str | None = None

    def on_time(self, deadline_s: float) -> bool:
        """Whether it was ready within the deadline of its submission."""
        return self.error is None and self.done_s - self.submit_s <= deadline_s


def _compute(engine: Any, faults: Any, job: tuple, in_process: bool) -> tuple:
    tick, raw, selection, submit_s = job[:4]
    context = job[4] if len(job) > 4 else None  # the fault rig's poisoned jobs have none
    t0 = time.perf_counter()
    try:
        if faults is not None:  # the lab's fault plan: a delay, a crash, a hard exit
            faults.before_prepare(tick, in_process)
        record = engine.observe_and_prepare(raw, selection, context)
        return ("ok", tick, record, (time.perf_counter() - t0) * 1e6, submit_s, time.monotonic())
    except Exception as exc:  # reported to the loop, which restarts the worker
        return (
            "error",
            tick,
            repr(exc),
            (time.perf_counter() - t0) * 1e6,
            submit_s,
            time.monotonic(),
        )


def _make_engine(engine_cfg: Any, seed: int, state: dict[str, Any] | None = None) -> Any:
    """A fresh engine of ``seed``, or one continuing ``state`` (``IntentEngine.state_dict``)."""
    from intent.engine import IntentEngine

    engine = IntentEngine(engine_cfg, seed=seed)
    if state is not None:
        engine.load_state_dict(state)
    return engine


#: a request for the engine's ``state_dict``, answered with ("state", state) between jobs
STATE_REQUEST = ("state",)


def _load_kernels(engine_cfg: Any, send: Any) -> None:
    """With the numba backend: say whether the cache is warm, load (or compile) the kernels,
    report how it went (``daemon.kernelcache.load_report``)."""
    if getattr(engine_cfg, "lwpr_backend", "numpy") != "numba":
        return
    from daemon.kernelcache import cache_is_warm, load_report

    send(("kernel_loading", cache_is_warm()))
    send(("kernel", load_report()))


# ---- the process backend's wire format
# Each message is one frame of ``daemon.worker_channel.FramedChannel`` (a length-prefixed pickle
# on the pipe's socket; the loop reads it without blocking). A job is ``job_to_wire``'s tuple,
# an answer ``_answer_to_wire``'s; a field added to either tuple (and read back in its
# ``*_from_wire``) crosses with no other change.
# The loop and a worker process exchange plain Python floats and tuples, never numpy arrays:
# on the loop's cold cache (one tick every 20 ms, other processes in between) unpickling one
# small array costs ~30 us, since numpy rebuilds the dtype and the array through its Python
# layer, and a TickRecord with its prepared set holds about fifteen. The loop needs only the
# prepared set of an answer (the selector reads its decision tables and hold), so that is all
# that comes back; float64 -> float -> float64 is exact, so the models see the same numbers.


@dataclass(frozen=True)
class RemoteRecord:
    """What a worker process returns of its ``TickRecord``: the prepared set the loop uses."""

    tick: int
    prepared: PreparedSet


def job_to_wire(job: tuple) -> tuple:
    """``(tick, raw, selection, submit_s, context)`` as plain Python values for the pipe, tagged
    "job"; anything else (the fault rig's poisoned jobs) crosses as it is, for the worker to fail
    on. ``context`` is the vehicle's ``VehicleContext`` at the tick, or None."""
    if len(job) != 5 or type(job[1]) is not np.ndarray or not isinstance(job[2], Selection):
        return job
    tick, raw, selection, submit_s, context = job
    sel = (
        tuple(selection.stick.tolist()),
        tuple(selection.action.tolist()),
        selection.assisted,
        selection.authority,
        selection.prepared_tick,
        selection.held,
    )
    ctx = None if context is None else context.to_wire()
    return ("job", tick, tuple(raw.tolist()), sel, submit_s, ctx)


def job_from_wire(wire: tuple) -> tuple:
    """The job ``job_to_wire`` encoded, with its arrays and ``Selection`` rebuilt."""
    if len(wire) != 6 or wire[0] != "job":
        return wire
    _, tick, raw, (stick, action, assisted, authority, prepared_tick, held), submit_s, ctx = wire
    selection = Selection(
        np.array(stick), np.array(action), assisted, authority, prepared_tick, held
    )
    return (tick, np.array(raw), selection, submit_s, VehicleContext.from_wire(ctx))


def prepared_to_wire(prepared: PreparedSet) -> tuple:
    """A ``PreparedSet`` as nested tuples of Python floats (its tables already are)."""
    p = prepared
    values = tuple(tuple(v.tolist()) for v in p.values)
    log_belief = tuple(tuple(b.tolist()) for b in p.log_belief)
    return (p.tick, p.dims, values, log_belief, p.rule, p.tables, p.hold)


def prepared_from_wire(wire: tuple) -> PreparedSet:
    """The ``PreparedSet`` that ``prepared_to_wire`` encoded (equal, arrays rebuilt)."""
    tick, dims, values, log_belief, rule, tables, hold = wire
    return PreparedSet(
        tick,
        dims,
        tuple(np.array(v) for v in values),
        tuple(np.array(b) for b in log_belief),
        rule,
        tables,
        hold,
    )


def _answer_to_wire(answer: tuple) -> tuple:
    """A ``_compute`` result for the pipe: an "ok" answer carries its prepared set only."""
    if answer[0] != "ok":
        return answer
    kind, tick, record, compute_us, submit_s, done_s = answer
    return (kind, tick, prepared_to_wire(record.prepared), compute_us, submit_s, done_s)


def _answer_from_wire(answer: tuple) -> tuple:
    if answer[0] != "ok":
        return answer
    kind, tick, prepared, compute_us, submit_s, done_s = answer
    record = RemoteRecord(tick, prepared_from_wire(prepared))
    return (kind, tick, record, compute_us, submit_s, done_s)


def _process_main(
    conn: Any,
    engine_cfg: Any,
    seed: int,
    faults: Any,
    state: dict[str, Any] | None = None,
) -> None:
    """Entry point of the worker process: answer jobs until told to stop or the pipe closes.
    Under a real-time loop it runs below the loop and MAVSDK's threads (``below_the_loop``).
    The messages cross as ``FramedChannel`` frames.
    SIGINT is the service's to handle (it arrives blocked, see ``_ProcessBackend``): ignored
    here, so a Ctrl-C in a terminal prints no worker traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    below_the_loop()
    channel = FramedChannel(conn.fileno(), blocking=True)
    send, recv = channel.send, channel.receive_one
    _load_kernels(engine_cfg, send)
    engine = _make_engine(engine_cfg, seed, state)
    send(("ready",))
    while True:
        try:
            job = recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        if job == STATE_REQUEST:
            send(("state", engine.state_dict()))
            continue
        answer = _compute(engine, faults, job_from_wire(job), in_process=True)
        send(_answer_to_wire(answer))


class _ProcessBackend:
    """A spawned worker process; started and reaped on helper threads, never in the loop."""

    def __init__(
        self,
        engine_cfg: Any,
        seed: int,
        faults: Any,
        state: dict[str, Any] | None = None,
    ) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe(duplex=True)
        #: the loop's end, read without blocking
        self.channel = FramedChannel(self.conn.fileno(), blocking=False)
        self.proc = ctx.Process(
            target=_process_main,
            args=(child, engine_cfg, seed, faults, state),
            name="teleopd-inference",
            daemon=True,
        )
        self._started = threading.Event()

        def start() -> None:
            # The child inherits this thread's signal mask across spawn's fork and exec: with
            # SIGINT blocked from its first instruction, a terminal's Ctrl-C (sent to the whole
            # process group) never reaches the worker, even while it imports. The service
            # alone handles it and stops the worker through the pipe.
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                self.proc.start()
            finally:
                child.close()
                self._started.set()

        threading.Thread(target=start, name="teleopd-worker-start", daemon=True).start()

    def send(self, job: tuple) -> None:
        self.channel.send(job_to_wire(job))

    def receive(self) -> list[tuple]:
        return [_answer_from_wire(item) for item in self.channel.receive()]

    def alive(self) -> bool:
        return not self._started.is_set() or self.proc.is_alive()

    def stop(self, graceful: bool = True) -> None:
        conn, proc, started = self.conn, self.proc, self._started
        if graceful:
            with contextlib.suppress(OSError, ValueError):
                self.channel.send(None)

        def reap() -> None:
            started.wait(30.0)
            if proc._popen is None:  # never started
                conn.close()
                return
            proc.join(timeout=0.5 if graceful else 0.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=2.0)
            conn.close()

        self.reaper = threading.Thread(target=reap, name="teleopd-worker-reap", daemon=True)
        self.reaper.start()


class _ThreadBackend:
    def __init__(self, engine_cfg: Any, seed: int, faults: Any, state: dict | None = None) -> None:
        self.jobs: queue.SimpleQueue = queue.SimpleQueue()
        self.answers: queue.SimpleQueue = queue.SimpleQueue()

        def serve() -> None:  # the kernels load, and the engine is built, in this thread
            _load_kernels(engine_cfg, self.answers.put)
            engine = _make_engine(engine_cfg, seed, state)
            self.answers.put(("ready",))
            while (job := self.jobs.get()) is not None:
                if job == STATE_REQUEST:
                    self.answers.put(("state", engine.state_dict()))
                    continue
                self.answers.put(_compute(engine, faults, job, in_process=False))

        self.thread = threading.Thread(target=serve, name="teleopd-inference", daemon=True)
        self.thread.start()

    def send(self, job: tuple) -> None:
        self.jobs.put(job)

    def receive(self) -> list[tuple]:
        out = []
        while True:
            try:
                out.append(self.answers.get_nowait())
            except queue.Empty:
                return out

    def alive(self) -> bool:
        return self.thread.is_alive()

    def stop(self, graceful: bool = True) -> None:
        self.jobs.put(None)  # a hung thread is abandoned (daemon thread); its answers are ignored


class _InlineBackend:
    def __init__(self, engine_cfg: Any, seed: int, faults: Any, state: dict | None = None) -> None:
        self.pending: list[tuple] = []
        _load_kernels(engine_cfg, self.pending.append)
        self.engine = _make_engine(engine_cfg, seed, state)
        self.faults = faults
        self.pending.append(("ready",))

    def send(self, job: tuple) -> None:
        if job == STATE_REQUEST:
            self.pending.append(("state", self.engine.state_dict()))
            return
        if len(job) >= 4:  # judged on the wall clock it computes on (the module docstring)
            job = (*job[:3], time.monotonic(), *job[4:])
        self.pending.append(_compute(self.engine, self.faults, job, in_process=False))

    def receive(self) -> list[tuple]:
        out, self.pending = self.pending, []
        return out

    def alive(self) -> bool:
        return True

    def stop(self, graceful: bool = True) -> None:
        self.pending = []


_BACKENDS = {"process": _ProcessBackend, "thread": _ThreadBackend, "inline": _InlineBackend}


class InferenceWorker:
    """Supervises one backend: submits jobs, collects answers, restarts on crash or hang."""

    def __init__(
        self,
        engine_cfg: Any,
        cfg: WorkerConfig,
        period_s: float,
        faults: Any = None,
        initial_state: dict[str, Any] | None = None,
    ) -> None:
        """``faults``: the lab's fault plan (``lab.faultplan.FaultPlan``), None in the field."""
        self.engine_cfg = engine_cfg
        #: the engine's ``state_dict`` the first backend continues from (a study carrying one
        #: engine through a participant's trials); a replacement after a fault starts fresh
        self.initial_state = initial_state
        self.cfg = cfg
        self.faults = faults
        self.period_s = period_s
        self.generation = 0
        self.restarts = 0
        self.answered = 0
        self.dropped_submissions = 0
        self.events: list[str] = []
        self.healthy = True
        self.ready = False
        #: the LWPR kernels of the current worker: "loading", "compiling" (a cold cache),
        #: "numba" (loaded), "numpy" (the fallback), or "" (the numpy backend was configured)
        self.kernel_state = ""
        #: the last ``daemon.kernelcache.load_report`` a worker sent
        self.kernel_report: dict[str, Any] = {}
        self.notices: list[str] = []
        self._backend: Any = None
        self._in_flight: tuple[int, float] | None = None  # (tick, submit_s)
        self._restart_at_s: float | None = None
        self._spawned_s = 0.0
        self._max_submitted_tick = -1

    def start(self) -> None:
        """Start the first backend; a second call keeps it (``teleopd run`` starts the worker
        before the link connects, so the kernels load meanwhile, and the service's start
        then finds it running)."""
        if self.generation == 0:
            self._spawn()

    def _spawn(self) -> None:
        self.generation += 1
        self.ready = False
        self._in_flight = None
        self._spawned_s = time.monotonic()
        backend = _BACKENDS[self.cfg.mode]
        state = self.initial_state if self.generation == 1 else None
        self._backend = backend(self.engine_cfg, self.cfg.seed, self._armed_faults(), state=state)

    def _armed_faults(self) -> Any:
        """The fault plan for a new backend: a crash or exit whose tick was reached has fired."""
        if self.faults is None:
            return None
        return self.faults.armed_after(self._max_submitted_tick)

    def _fault(self, reason: str, now_s: float) -> None:
        log.warning(
            "inference worker fault (%s): restarting in %.2f s", reason, self.cfg.restart_backoff_s
        )
        if self._backend is not None:
            self._backend.stop(graceful=False)
            self._backend = None
        self._in_flight = None
        self.restarts += 1
        self._restart_at_s = now_s + self.cfg.restart_backoff_s
        if self.healthy:
            self.healthy = False
            self.events.append("worker_fault")

    @property
    def busy(self) -> bool:
        """Whether a job is waiting for its answer."""
        return self._in_flight is not None

    def submit(
        self,
        tick: int,
        raw: np.ndarray,
        selection: Any,
        now_s: float,
        context: VehicleContext | None = None,
    ) -> bool:
        """Hand over the tick just flown (with the vehicle's state at it, when known); False
        (dropped) if the worker is busy or restarting."""
        if self._backend is None or self._in_flight is not None or not self.ready:
            self.dropped_submissions += 1
            return False
        self._in_flight = (tick, now_s)
        self._max_submitted_tick = max(self._max_submitted_tick, tick)
        try:
            self._backend.send((tick, raw, selection, now_s, context))
        except (OSError, ValueError, BrokenPipeError) as exc:
            self._fault(f"send failed: {exc}", now_s)
            return False
        return True

    def poll(self, now_s: float, deadline_s: float) -> list[Answer]:
        """Collect answers (non-blocking) and supervise; fills ``events``."""
        if self._backend is None:
            if self._restart_at_s is not None and now_s >= self._restart_at_s:
                self._restart_at_s = None
                self._spawn()
            return []
        try:
            raw_answers = self._backend.receive()
        except (EOFError, OSError) as exc:
            self._fault(f"pipe closed: {exc}", now_s)
            return []
        answers = []
        for item in raw_answers:
            if item[0] == "ready":
                self.ready = True
                continue
            if item[0] in ("kernel_loading", "kernel"):
                self._kernel_message(item, now_s)
                continue
            if item[0] == "state":
                continue  # (``engine_state`` reads its own answer)
            kind, tick, payload, compute_us, submit_s, done_s = item
            if self._in_flight is not None and self._in_flight[0] == tick:
                self._in_flight = None
            if kind == "error":
                self._fault(payload, now_s)
                return answers
            answer = Answer(self.generation, tick, payload, compute_us, submit_s, done_s)
            self.answered += 1
            answers.append(answer)
            if not self.healthy and answer.on_time(deadline_s):
                self.healthy = True
                self.events.append("worker_healthy")
        if not self._backend.alive():
            self._fault("worker died", now_s)
        elif not self.ready and now_s - self._spawned_s > self._startup_timeout_s():
            self._fault(f"not ready after {self._startup_timeout_s():.0f} s", now_s)
        elif (
            self._in_flight is not None
            and now_s - self._in_flight[1] > self.cfg.restart_after_misses * self.period_s
        ):
            self._fault(f"no answer for {now_s - self._in_flight[1]:.2f} s", now_s)
        return answers

    def _startup_timeout_s(self) -> float:
        loading = self.kernel_state in ("loading", "compiling")
        return KERNEL_COMPILE_TIMEOUT_S if loading else STARTUP_TIMEOUT_S

    def _kernel_message(self, item: tuple, now_s: float) -> None:
        """A worker's ("kernel_loading", warm) or ("kernel", report): state, log, notices."""
        if item[0] == "kernel_loading":
            warm = bool(item[1])
            self.kernel_state = "loading" if warm else "compiling"
            if not warm:
                log.warning(
                    "LWPR kernels are not in numba's cache: the inference worker compiles them "
                    "(about a minute); flying raw input until it is ready "
                    "(run `teleopd warmup` at install to avoid this)"
                )
                self.notices.append("kernel_compiling")
            return
        report = dict(item[1])
        self.kernel_report = report
        self._spawned_s = now_s  # the engine itself gets the ordinary startup timeout
        if not report.get("available"):
            self.kernel_state = "numpy"
            log.warning(
                "LWPR kernels unavailable (%s): the engine runs the numpy backend",
                report.get("error"),
            )
        else:
            self.kernel_state = "numba"
            how = "loaded from the cache" if report.get("from_cache") else "compiled"
            log.info(
                "LWPR kernels %s in %.1f s (%s)",
                how,
                report.get("seconds", 0.0),
                report.get("cache_dir"),
            )
        self.notices.append("kernel_ready")

    def take_notices(self) -> list[str]:
        """Return and clear the kernel notices since the last call."""
        out, self.notices = self.notices, []
        return out

    def take_events(self) -> list[str]:
        """Return and clear the health events since the last call."""
        out, self.events = self.events, []
        return out

    def process_cpu_s(self) -> float:
        """CPU seconds (user + system) of the current worker process (0 in thread/inline mode)."""
        proc = getattr(self._backend, "proc", None)
        if proc is None or proc.pid is None:
            return 0.0
        try:
            fields = open(f"/proc/{proc.pid}/stat").read().rsplit(")", 1)[1].split()
        except OSError:
            return 0.0
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def engine_state(self, timeout_s: float = 5.0) -> dict[str, Any] | None:
        """The engine's ``state_dict`` once the job in flight is answered (blocking, at most
        ``timeout_s``: for the end of a flight, never inside the loop); None if the worker is not
        running or does not answer in time."""
        if self._backend is None or not self.ready:
            return None
        try:
            self._backend.send(STATE_REQUEST)
        except (OSError, ValueError) as exc:
            log.warning("asking the inference worker for its engine state failed: %s", exc)
            return None
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and self._backend.alive():
            for item in self._backend.receive():
                if item[0] == "state":
                    return item[1]
            time.sleep(0.01)
        log.warning("the inference worker did not send its engine state in %.1f s", timeout_s)
        return None

    def stop(self) -> None:
        """Stop the backend (at shutdown; waits up to a second for a worker process to exit)."""
        if self._backend is not None:
            self._backend.stop()
            reaper = getattr(self._backend, "reaper", None)
            if reaper is not None:
                reaper.join(timeout=1.0)
            self._backend = None
