"""`teleopd bench queue`: one tick of the batched LWPR model queue at the paper's size.

Per tick: every one of ``--k`` queued models learns ``--samples`` hindsight samples of
``--inputs`` inputs, the front model predicts ``--candidates`` candidates with confidence, and the
queue rotates. With ``--groups G`` the queue holds G groups of ``--k`` models in one bank (the
engine's queue with G adapted dimensions): each group learns its own stream (seed + g) in the same
batched pass and each group's front model predicts. The stream imitates the engine's (a smooth,
noisy pilot signal; signed offsets of each candidate from the last action and from a quadratic
extrapolation; Gaussian hindsight labels), with the engine's default LWPR parameters. ``--ticks``
timed ticks after ``--warmup``. A tick is ``ModelQueue.tick`` (learn, predict, rotate: one
kernel call on the compiled backend). ``--backend`` picks the LWPR backend; ``both`` runs a
numba and a numpy queue on the same stream in one process, alternating which goes first tick by
tick, so that the comparison sees the same machine load. One JSON object on stdout: per-tick
wall time p50/p99/max in microseconds (and this thread's CPU time, which a shared machine
inflates less), the front models' RF count and trusted fraction (means over the groups), RSS
growth over the timed ticks, the load average at the end; with ``both``, one such block per
backend under ``backends`` and the CPU p50/p99 speed-up.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from typing import Any

import numpy as np

from bench import current_rss_mb

TARGET_P99_US = 250.0  # at or below the reference C library's median through ctypes
REFERENCE_C_US = {"p50": 261.0, "p99": 480.0}  # C library called per sample via ctypes, here
TARGET_RSS_GROWTH_KB = 1024.0


def engine_lwpr_params(n_in: int) -> dict[str, Any]:
    """The engine's default LWPR parameters for the queued models (its config is the source)."""
    try:
        from intent.config import EngineConfig
        from intent.reward import lwpr_params

        cfg = EngineConfig()
        return {**lwpr_params(cfg, n_in), "max_rfs": cfg.lwpr_max_rfs}
    except ImportError:  # engine not installed: its documented defaults
        return {
            "init_D": 25.0,
            "init_alpha": 50.0,
            "init_lambda": 0.95,
            "final_lambda": 0.999,
            "tau_lambda": 0.99,
            "w_gen": 0.2,
            "w_prune": 1.0,
            "update_D": True,
            "max_rfs": 200,
        }


class Workload:
    """A deterministic engine-like stream of training samples and candidate rows per tick."""

    def __init__(self, seed: int, n_in: int, samples: int, candidates: int):
        self.rng = np.random.default_rng(seed)
        self.n_in = n_in
        self.samples = samples
        self.dense = np.linspace(-1.0, 1.0, candidates)
        self.history: list[float] = [0.0, 0.0, 0.0]
        self.t = 0

    def _features(self, cand: np.ndarray) -> np.ndarray:
        a = self.history[-1]
        h = np.array(self.history[-3:])
        q = 3 * h[2] - 3 * h[1] + h[0]  # quadratic extrapolation through the last three
        cols = [cand - a, cand - q, np.full_like(cand, 1.0 / (1.0 + abs(a)))]
        extra = 0
        while len(cols) < self.n_in:
            extra += 1
            cols.append(cand * (0.5**extra))  # the candidate's own action, scaled
        return np.column_stack(cols[: self.n_in])

    def tick(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Training X (S, n_in), labels Y (S,) and candidate rows (C, n_in) for one tick."""
        self.t += 1
        u = 0.6 * np.sin(0.03 * self.t) + 0.3 * np.sin(0.11 * self.t) + 0.05 * self.rng.normal()
        u = float(np.clip(u, -1.0, 1.0))
        n = len(self.dense)
        strata = ((np.arange(self.samples - 1) + self.rng.random(self.samples - 1)) * n) / (
            self.samples - 1
        )
        train = np.append(self.dense[np.minimum(strata.astype(int), n - 1)], u)
        X = self._features(train)
        Y = np.exp(-0.5 * ((train - u) / 0.05) ** 2)
        self.history.append(u)
        del self.history[:-3]
        return X, Y, self._features(self.dense)


def _rss_kb() -> float:
    """This process's resident set size in kB (``bench.current_rss_mb``)."""
    return current_rss_mb() * 1e6 / 1024.0


def _load_average() -> list[float]:
    """1, 5 and 15 minute load averages (empty where the OS does not say)."""
    try:
        import os

        return [round(v, 2) for v in os.getloadavg()]
    except (OSError, AttributeError):
        return []


#: `teleopd bench queue` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "the batched LWPR model queue, per tick"


def configure(parser: argparse.ArgumentParser) -> None:
    """Workload size and seed."""
    parser.add_argument("--k", type=int, default=10, help="LWPR models in the queue")
    parser.add_argument("--samples", type=int, default=12, help="training samples per tick")
    parser.add_argument("--candidates", type=int, default=101, help="candidates predicted per tick")
    parser.add_argument("--inputs", type=int, default=3, help="LWPR inputs")
    parser.add_argument(
        "--groups", type=int, default=1, help="queues in one bank (the engine's adapted dimensions)"
    )
    parser.add_argument("--ticks", type=int, default=5000, help="timed ticks")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first")
    parser.add_argument("--seed", type=int, default=0, help="workload seed")
    parser.add_argument(
        "--backend",
        choices=("numba", "numpy", "both"),
        default="numba",
        help="LWPR backend; both = numba and numpy alternating in this process",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object (always done)")


def _summary(times: np.ndarray, cpu: np.ndarray, n_rfs: np.ndarray, trusted: np.ndarray, queue):
    us = 1e6 * times
    return {
        "us_per_tick": {
            "p50": float(np.percentile(us, 50)),
            "p99": float(np.percentile(us, 99)),
            "max": float(us.max()),
        },
        # CPU time of this thread per tick: the same work without the waits of a shared machine
        "cpu_us_per_tick": {
            "p50": float(np.percentile(1e6 * cpu, 50)),
            "p99": float(np.percentile(1e6 * cpu, 99)),
        },
        "front_n_rfs_mean": float(n_rfs.mean()),
        "trusted_fraction_mean": float(trusted.mean()),
        "capacity_hits": queue.capacity_hits,
    }


def _tick_data(works: list[Workload]) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """One tick's samples and candidates of every group (the plain queue's shapes for one)."""
    parts = [w.tick() for w in works]
    if len(works) == 1:  # the plain queue's (S, n_in), (S,)
        return parts[0][0], parts[0][1], [parts[0][2]]
    return (
        np.stack([p[0] for p in parts]),
        np.stack([p[1] for p in parts]),
        [p[2] for p in parts],
    )


def _time_ticks(
    args: argparse.Namespace, queues: list, names: tuple[str, ...], works: list[Workload]
) -> tuple[np.ndarray, ...]:
    """``args.ticks`` timed ticks of every queue on the same data, alternating which backend goes
    first; per backend and tick: wall time, thread CPU time, mean receptive fields, trusted
    fraction."""
    nb = len(queues)
    times = np.empty((nb, args.ticks))
    cpu = np.empty((nb, args.ticks))
    n_rfs = np.empty((nb, args.ticks))
    trusted = np.empty((nb, args.ticks))
    for i in range(args.ticks):
        X, Y, Cs = _tick_data(works)
        for j in range(nb):
            q = (j + i) % nb  # alternate which backend goes first
            queue = queues[q]
            c0 = time.thread_time()
            t0 = time.perf_counter()
            preds = queue.tick(X, Y, Cs)
            times[q, i] = time.perf_counter() - t0
            cpu[q, i] = time.thread_time() - c0
            n_rfs[q, i] = np.mean([p.n_rfs for p in preds])
            trusted[q, i] = np.mean([p.trusted_fraction for p in preds])
        if (i + 1) % 1000 == 0:
            p50 = ", ".join(
                f"{n} {1e6 * np.median(times[j, : i + 1]):.0f}" for j, n in enumerate(names)
            )
            print(f"{i + 1} ticks, p50 us: {p50}", file=sys.stderr)
    return times, cpu, n_rfs, trusted


def _usage_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the arguments (None: nothing)."""
    for name in ("k", "samples", "candidates", "inputs", "groups"):
        if getattr(args, name) < 1:
            return f"--{name} must be >= 1"
    if args.ticks < 1 or args.warmup < 0:
        return "--ticks must be >= 1 and --warmup >= 0"
    return None


def run(args: argparse.Namespace) -> int:
    """Warm up, time the ticks, print the JSON summary."""
    from intent.model_queue import ModelQueue

    problem = _usage_error(args)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    params = engine_lwpr_params(args.inputs)
    max_rfs = params.pop("max_rfs")
    G = args.groups
    names = ("numba", "numpy") if args.backend == "both" else (args.backend,)
    queues = [
        ModelQueue(args.k, args.inputs, groups=G, max_rfs=max_rfs, backend=b, **params)
        for b in names
    ]
    for name, queue in zip(names, queues, strict=True):
        if queue.backend != name:
            print(f"backend {name} is unavailable (see the warning above)", file=sys.stderr)
            return 1
    works = [Workload(args.seed + g, args.inputs, args.samples, args.candidates) for g in range(G)]
    for _ in range(args.warmup):
        X, Y, Cs = _tick_data(works)
        for queue in queues:
            queue.tick(X, Y, Cs)
    rss0 = _rss_kb()
    times, cpu, n_rfs, trusted = _time_ticks(args, queues, names, works)
    blocks = {
        name: _summary(times[j], cpu[j], n_rfs[j], trusted[j], queues[j])
        for j, name in enumerate(names)
    }
    out = {
        "k": args.k,
        "samples_per_tick": args.samples,
        "candidates": args.candidates,
        "inputs": args.inputs,
        "groups": G,
        "ticks": args.ticks,
        "seed": args.seed,
        "backend": args.backend,
    }
    if len(queues) == 1:
        out.update(blocks[names[0]])
    else:
        out["backends"] = blocks
        out["speedup_cpu"] = {
            p: blocks["numpy"]["cpu_us_per_tick"][p] / blocks["numba"]["cpu_us_per_tick"][p]
            for p in ("p50", "p99")
        }
    out.update(
        {
            "rss_growth_kb": _rss_kb() - rss0,
            "load_average": _load_average(),
            "lwpr_params": {**params, "max_rfs": max_rfs},
            "target_p99_us": TARGET_P99_US,
            "reference_c_us": REFERENCE_C_US,
            "machine": f"{platform.machine()} {platform.python_implementation()} "
            f"{platform.python_version()}",
        }
    )
    print(json.dumps(out))
    return 0
