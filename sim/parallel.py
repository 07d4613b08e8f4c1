"""Trials in parallel processes, with results identical to flying them one after another.

A trial is a pure function of its setup, condition and seed (``sim.runner.run_trial``), so
the experiment's trials may fly in any process in any order. ``fly_tasks`` hands a list of
tasks to a pool of worker processes and returns their results **in the tasks' order**,
whatever order they finish in; the seed belongs to the task (``cfg.seed + i`` for trial
``i``), never to the worker. So ``--jobs N`` prints exactly what ``--jobs 1`` prints.

Where the platform has ``fork`` (Linux), the workers are forked from a parent that has
already loaded the compiled LWPR kernels (``warm_kernels``), so each worker starts with
them in memory instead of loading numba's cache again; elsewhere they are spawned and
each loads the kernels once, on its first engine trial. The setups go to each worker
once, when the pool starts; a task names its setup by index.

``jobs=1`` flies every task in this process, in order, with no pool at all.

API: ``default_jobs()``, ``check_jobs(n)``, ``fly_tasks(setups, tasks, jobs, progress)``,
``Task``, ``fly_task(setup, task)``.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from sim.conditions import Condition
from sim.runner import TrialResult, TrialSetup, run_trial

#: called after each finished task with (tasks done, tasks in all, the task's label)
TaskProgress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class Task:
    """Trials to fly: which setup (an index into the setups), which condition, which seed.

    ``session_trials`` > 1 is a session: that many trials in a row (seeds ``seed``,
    ``seed + 1``, ...) with the condition's state (the engine's models, a filter's memory)
    carried from each trial to the next, as one pilot flies one engine trial after trial.
    """

    setup_index: int
    condition: Condition
    seed: int
    label: str = ""
    session_trials: int = 1


def fly_task(setup: TrialSetup, task: Task) -> list[TrialResult]:
    """The task's trials, in order (one, or a session's trials with the state carried)."""
    if task.session_trials == 1:
        return [run_trial(setup, task.condition, task.seed)]
    stepper = task.condition.start(setup.engine, task.seed)
    return [
        run_trial(setup, task.condition, task.seed + i, stepper=stepper)
        for i in range(task.session_trials)
    ]


def default_jobs() -> int:
    """The number of cores this process may run on (its CPU affinity where the OS says)."""
    count = getattr(os, "process_cpu_count", None)  # Python 3.13+
    if count is not None:
        return max(int(count() or 1), 1)
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # no affinity on this platform (macOS, Windows)
        return max(os.cpu_count() or 1, 1)


def check_jobs(jobs: int) -> int:
    """``jobs`` when it is a whole number >= 1; a ValueError naming it otherwise."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs={jobs!r} is not allowed: expected a whole number >= 1")
    return jobs


def warm_kernels() -> None:
    """Load (or compile) the compiled LWPR kernels in this process, so forked workers share
    them; a missing numba leaves the engine's numpy fallback, which needs no warming."""
    from intent.engine import IntentEngine  # noqa: F401 - imported once, before the fork
    from intent.lwpr_compiled import load_kernel

    load_kernel()  # None (and one warning) without numba: the numpy fallback needs no warming


_worker_setups: Sequence[TrialSetup] = ()


def _init_worker(setups: Sequence[TrialSetup]) -> None:
    global _worker_setups
    _worker_setups = setups


def _fly(task: Task) -> list[TrialResult]:
    return fly_task(_worker_setups[task.setup_index], task)


def _context() -> multiprocessing.context.BaseContext:
    """``fork`` where it is safe: a single-threaded parent (the `teleopd experiment` command).
    A parent with other threads (a test runner's, a library's) may hold a lock one of them took
    at the instant of the fork, which the child then waits on forever (seen: a pool of forked
    workers hung under pytest-xdist's threads): there the workers are spawned. Every thread that
    runs Python counts, the ones ``threading`` never saw too (``_thread.start_new_thread``, as
    pytest-xdist's execnet starts its receiver), so they are counted by their frames; threads
    with no Python frame (OpenBLAS's pool) are fork-safe and do not count."""
    python_threads = len(sys._current_frames())
    if "fork" in multiprocessing.get_all_start_methods() and python_threads == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def fly_tasks(
    setups: Sequence[TrialSetup],
    tasks: Sequence[Task],
    jobs: int = 1,
    progress: TaskProgress | None = None,
) -> list[TrialResult]:
    """Fly every task (on ``jobs`` processes) and return the trials' results in the tasks' order
    (a session task gives its trials in a row); ``progress`` counts tasks."""
    check_jobs(jobs)
    total = len(tasks)
    results: list[TrialResult] = []
    if jobs == 1 or total <= 1:
        for done, task in enumerate(tasks):
            if progress is not None:
                progress(done, total, task.label)
            results.extend(fly_task(setups[task.setup_index], task))
        return results
    ctx = _context()
    if ctx.get_start_method() == "fork":
        warm_kernels()
    workers = min(jobs, total)
    # small chunks keep both cores busy to the end; ordered imap keeps the tasks' order
    chunk = max(1, min(8, total // (workers * 8)))
    with ctx.Pool(workers, initializer=_init_worker, initargs=(tuple(setups),)) as pool:
        flown = pool.imap(_fly, tasks, chunksize=chunk)
        for done, (task, trials) in enumerate(zip(tasks, flown, strict=True), start=1):
            results.extend(trials)
            if progress is not None:
                progress(done, total, task.label)
    return results
