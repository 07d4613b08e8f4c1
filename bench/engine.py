"""`teleopd bench engine`: per-tick cost of the engine's two halves on a synthetic pilot signal.

A smooth yaw-rate profile plus noise (and, with ``--dims 3``, varying speed
and climb) drives ``IntentEngine.select`` and ``observe_and_prepare`` for
``--warmup`` ticks, then ``--ticks`` timed ticks. Prints one JSON object on
stdout (``--json``) with p50/p99/max in microseconds of each half and of the
whole tick (wall clock, and thread CPU time for a shared machine), RSS growth
over the timed ticks, the front model's coverage
(trusted fraction, confidence, receptive fields) and the issue's targets.
Human-readable progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from typing import Any

from bench import print_result

TARGET_SELECT_P99_US = 50.0
TARGET_OBSERVE_P99_US = {1: 1000.0, 3: 1500.0}  # issue 11 (compiled LWPR kernel)
TARGET_RSS_GROWTH_MB = 2.0


#: `teleopd bench engine` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "the intent engine's select and observe_and_prepare, per tick"


def configure(parser: argparse.ArgumentParser) -> None:
    """Workload options: library size, queue length, window, adapted dimensions, ticks, seed."""
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument("--primitives", type=int, default=101, help="dense primitives N (odd)")
    parser.add_argument("--k", type=int, default=10, help="LWPR models in the queue")
    parser.add_argument("--window", type=int, default=10, help="hindsight window m")
    parser.add_argument("--dims", type=int, choices=(1, 3), default=1, help="adapted dimensions")
    parser.add_argument("--ticks", type=int, default=5000, help="timed ticks")
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first")
    parser.add_argument("--seed", type=int, default=0, help="engine and signal seed")
    parser.add_argument(
        "--backend",
        choices=("numba", "numpy"),
        default=None,
        help="LWPR backend (engine.lwpr_backend; default: the config's, numba)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any EngineConfig key (repeatable), e.g. --set beta=0",
    )


def _parse_overrides(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def _rss_mb() -> float:
    """Current resident set size in MB (Linux /proc; 0 where unavailable)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return 0.0


def pilot_signal(n_ticks: int, rate_hz: float, seed: int, dims: int) -> Any:
    """The benchmark's synthetic stick, (n_ticks, 3) in stick units: smooth yaw plus noise
    (and varying speed and climb for ``dims`` 3); deterministic given ``seed``."""
    import numpy as np

    rng = np.random.default_rng(seed + 1)
    t = np.arange(n_ticks) / rate_hz
    yaw = 0.6 * np.sin(2 * np.pi * 0.2 * t) + 0.3 * np.sin(2 * np.pi * 0.53 * t + 1.0)
    yaw += 0.05 * rng.standard_normal(n_ticks)
    speed = np.full(n_ticks, 0.5)
    climb = np.zeros(n_ticks)
    if dims == 3:
        speed += 0.3 * np.sin(2 * np.pi * 0.1 * t) + 0.03 * rng.standard_normal(n_ticks)
        climb += 0.4 * np.sin(2 * np.pi * 0.15 * t) + 0.03 * rng.standard_normal(n_ticks)
    return np.clip(np.stack([speed, yaw, climb], axis=1), -1.0, 1.0)


def _stats(us) -> dict[str, float]:
    import numpy as np

    a = np.asarray(us, dtype=float)
    return {
        "p50": round(float(np.percentile(a, 50)), 2),
        "p99": round(float(np.percentile(a, 99)), 2),
        "max": round(float(a.max()), 2),
        "mean": round(float(a.mean()), 2),
    }


def run(args: argparse.Namespace) -> int:
    """Run the workload; 0 on success, 2 for a bad workload or config."""
    import numpy as np

    from intent.config import DIMENSIONS, EngineConfig
    from intent.engine import IntentEngine

    try:
        overrides = _parse_overrides(args.set)
        mapping = {
            "n_primitives": args.primitives,
            "queue_length": args.k,
            "window": args.window,
            "adapt": "all" if args.dims == 3 else "yaw",
            **({"lwpr_backend": args.backend} if args.backend else {}),
            **overrides,
        }
        cfg = EngineConfig.from_mapping(mapping)
        if args.ticks < 1 or args.warmup < 0 or args.seed < 0:
            raise ValueError("--ticks must be >= 1, --warmup and --seed >= 0")
    except ValueError as exc:
        print(f"teleopd bench engine: {exc}", file=sys.stderr)
        return 2

    engine = IntentEngine(cfg, seed=args.seed)
    backend = engine._reward.queue.backend
    if backend != cfg.lwpr_backend:
        print(f"teleopd bench engine: backend {cfg.lwpr_backend} is unavailable", file=sys.stderr)
        return 1
    raws = pilot_signal(args.warmup + args.ticks, cfg.rate_hz, args.seed, args.dims)
    print(
        f"bench engine: N={cfg.n_primitives} k={cfg.queue_length} m={cfg.window} "
        f"dims={args.dims}, {args.warmup} warm-up + {args.ticks} timed ticks",
        file=sys.stderr,
    )
    for u in raws[: args.warmup]:
        engine.observe_and_prepare(u, engine.select(u))

    n = args.ticks
    dims = cfg.adapted_dims
    # the bookkeeping is written (so its pages are resident) before RSS is first read,
    # so that the reported growth is the engine's, not this loop's arrays filling up
    select_ns = np.full(n, 0.0)
    observe_ns = np.full(n, 0.0)
    select_cpu_ns = np.full(n, 0.0)
    select_again_ns = np.full(n, 0.0)
    observe_cpu_ns = np.full(n, 0.0)
    trusted = np.full((n, len(dims)), 0.0)
    conf = np.full((n, len(dims)), 0.0)
    n_rfs = np.full((n, len(dims)), 0.0)
    perf = time.perf_counter_ns
    cpu = time.thread_time_ns
    rss_start = _rss_mb()
    for i, u in enumerate(raws[args.warmup :]):
        c0, t0 = cpu(), perf()
        sel = engine.select(u)  # first call on the set just prepared, caches cold
        t1, c1 = perf(), cpu()
        engine.select(u)  # the same call again: warm caches, cached score terms
        t1b = perf()
        select_again_ns[i] = t1b - t1
        c1b = cpu()
        rec = engine.observe_and_prepare(u, sel)
        t2, c2 = perf(), cpu()
        select_ns[i] = t1 - t0
        observe_ns[i] = t2 - t1b
        select_cpu_ns[i] = c1 - c0
        observe_cpu_ns[i] = c2 - c1b
        trusted[i] = rec.trusted_fraction[list(dims)]
        conf[i] = rec.conf_median[list(dims)]
        n_rfs[i] = rec.front_n_rfs[list(dims)]
        if (i + 1) % 5000 == 0:
            print(f"  {i + 1} ticks, rss {_rss_mb():.1f} MB", file=sys.stderr)
    rss_end = _rss_mb()

    select_us = _stats(select_ns / 1e3)
    observe_us = _stats(observe_ns / 1e3)
    tick_us = _stats((select_ns + observe_ns) / 1e3)
    coverage = {
        DIMENSIONS[d]: {
            "trusted_fraction_mean": round(float(trusted[:, j].mean()), 4),
            "trusted_fraction_min": round(float(trusted[:, j].min()), 4),
            "conf_median": round(float(np.median(conf[:, j])), 4),
            "front_n_rfs_mean": round(float(n_rfs[:, j].mean()), 2),
            "front_n_rfs_max": int(n_rfs[:, j].max()),
        }
        for j, d in enumerate(dims)
    }
    observe_target = TARGET_OBSERVE_P99_US[args.dims]
    rss_growth = rss_end - rss_start
    result = {
        "benchmark": "engine",
        "workload": {
            "primitives": cfg.n_primitives,
            "k": cfg.queue_length,
            "window": cfg.window,
            "dims": args.dims,
            "ticks": n,
            "warmup": args.warmup,
            "seed": args.seed,
            "train_samples": cfg.train_samples,
            "backend": backend,
            "overrides": overrides,
        },
        "select_us": select_us,
        "observe_and_prepare_us": observe_us,
        "tick_us": tick_us,
        # thread CPU time: what the tick costs when the shared box preempts us (wall >= cpu)
        "select_cpu_us": _stats(select_cpu_ns / 1e3),
        # select_us is the first call on a freshly prepared set, right after the model update
        # ran in this same thread (caches cold); select_repeat_us repeats it with warm caches
        "select_repeat_us": _stats(select_again_ns / 1e3),
        "observe_and_prepare_cpu_us": _stats(observe_cpu_ns / 1e3),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "rss_start_mb": round(rss_start, 2),
        "rss_end_mb": round(rss_end, 2),
        "rss_growth_mb": round(rss_growth, 3),
        "coverage": coverage,
        "targets": {
            "select_p99_us": TARGET_SELECT_P99_US,
            "observe_and_prepare_p99_us": observe_target,
            "rss_growth_mb": TARGET_RSS_GROWTH_MB,
            "select_met": select_us["p99"] <= TARGET_SELECT_P99_US,
            "observe_and_prepare_met": observe_us["p99"] <= observe_target,
            "rss_met": rss_growth <= TARGET_RSS_GROWTH_MB,
        },
        "machine": {
            "platform": platform.platform(),
            "machine": platform.machine(),
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "numpy": np.__version__,
        },
    }
    print(
        f"select p50/p99 {select_us['p50']}/{select_us['p99']} us, observe_and_prepare "
        f"p50/p99 {observe_us['p50']}/{observe_us['p99']} us, rss growth {rss_growth:.2f} MB",
        file=sys.stderr,
    )
    print_result(result, compact=args.json)
    return 0
