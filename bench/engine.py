"""`teleopd bench engine`: per-tick cost of the engine's two halves on a synthetic pilot signal.

A smooth yaw-rate profile plus noise (and, with ``--dims 3``, varying speed
and climb) drives ``IntentEngine.select`` and ``observe_and_prepare`` for
``--warmup`` ticks, then ``--ticks`` timed ticks. Prints one JSON object on
stdout (``--json``) with p50/p99/max in microseconds of each half and of the
whole tick (wall clock, and thread CPU time for a shared machine), RSS growth
over the timed ticks, the front model's coverage
(trusted fraction, confidence, receptive fields) and the issue's targets.
With ``--sim-seconds S`` (the route memory, ``memory_enabled``) the engine's memory first
flies S seconds of a synthetic course (a lemniscate, lap after lap, fed to the memory
directly: each tick timed), and the timed engine ticks then fly that course with the memory
full; ``route_memory`` reports the memory's per-tick cost (whole flight, and its last 600 s),
the samples it holds against its cap, its RSS growth and how often it was used.
Human-readable progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

from bench import current_rss_mb, machine_info, print_result

TARGET_SELECT_P99_US = 50.0
TARGET_OBSERVE_P99_US = {1: 1000.0, 3: 1500.0}  # the compiled LWPR kernel's target
TARGET_RSS_GROWTH_MB = 2.0
#: the route memory after an hour of flight: a whole tick's p99 for one axis, RSS an hour
TARGET_MEMORY_TICK_P99_US = 1000.0
TARGET_MEMORY_RSS_MB_PER_HOUR = 5.0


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
        "--sim-seconds",
        type=float,
        default=0.0,
        help="route memory: first fly this many seconds of a repeated synthetic course into the "
        "engine's route memory (memory_enabled; fed directly, timed per tick), then time the "
        "engine's ticks on that course with the memory full (0 = no memory, the default)",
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


#: the route memory's synthetic course: a lemniscate flown at this speed, and its size
COURSE_SPEED_M_S = 0.5
COURSE_A_M = 0.9


def course_flight(n_ticks: int, rate_hz: float, seed: int, yaw_rate_max_rad_s: float) -> Any:
    """A synthetic course flown again and again: per tick the vehicle's context on a
    lemniscate at ``COURSE_SPEED_M_S`` and a stick (3,) that flies it (its curvature's yaw
    stick plus noise). Returns (contexts, sticks); deterministic given ``seed``."""
    import numpy as np

    from intent.context import VehicleContext
    from sim.paths import make_path

    path = make_path("lemniscate", a_m=COURSE_A_M)
    rng = np.random.default_rng(seed + 2)
    s = (np.arange(n_ticks) * COURSE_SPEED_M_S / rate_hz) % path.length_m
    # a wander of a few centimetres across the course, lap to lap (no two passes the same)
    offset = 0.03 * np.sin(2 * np.pi * 0.013 * np.arange(n_ticks) / rate_hz)
    pts = path.point_at(s)
    heading = np.asarray(path.heading_at(s))
    north = pts[:, 0] - offset * np.sin(heading)
    east = pts[:, 1] + offset * np.cos(heading)
    yaw_stick = COURSE_SPEED_M_S * np.asarray(path.curvature_at(s)) / yaw_rate_max_rad_s
    sticks = np.zeros((n_ticks, 3))
    sticks[:, 0] = 0.4
    sticks[:, 1] = np.clip(yaw_stick + 0.03 * rng.standard_normal(n_ticks), -1.0, 1.0)
    vel = COURSE_SPEED_M_S * np.column_stack([np.cos(heading), np.sin(heading)])
    contexts = [
        VehicleContext((float(n), float(e), -2.0), (float(vn), float(ve), 0.0), float(h))
        for n, e, (vn, ve), h in zip(north, east, vel, heading, strict=True)
    ]
    return contexts, sticks


def _fill_memory(engine: Any, seconds: float, seed: int) -> tuple[dict[str, Any], list, Any]:
    """Feed ``seconds`` of the synthetic course to the engine's route memory (directly: its
    ``observe``, the memory's whole per-tick work), timing every tick, on a clock that ends
    at the engine's 0; the figures, and the contexts and sticks flown."""
    import numpy as np

    cfg = engine.config
    memory = engine.route_memory
    n = int(round(seconds * cfg.rate_hz))
    contexts, sticks = course_flight(n, cfg.rate_hz, seed, cfg.yaw_rate_max_rad_s)
    observe_ns = np.full(n, 0.0)
    weights = np.full(n, 0.0)
    perf = time.perf_counter_ns
    rss_start = current_rss_mb()
    for k in range(n):
        t0 = perf()
        # the memory's clock ends at 0, where the engine's timed ticks begin
        suggestion = memory.observe(sticks[k], contexts[k], (k - n) / cfg.rate_hz)
        observe_ns[k] = perf() - t0
        weights[k] = 0.0 if suggestion is None else suggestion.weight[1]
    rss_end = current_rss_mb()
    tail_s = min(seconds, 600.0)  # the cost at the end of the flight, the memory full
    tail = observe_ns[-int(round(tail_s * cfg.rate_hz)) :] / 1e3
    figures = {
        "sim_seconds": seconds,
        "ticks": n,
        "samples_held": memory.size,
        "samples_stored": memory.n_stored,
        "max_samples": memory.capacity,
        "under_cap": memory.size <= memory.capacity,
        "observe_us": _stats(observe_ns / 1e3),
        "observe_us_last_600_s": _stats(tail),
        "weight_mean": round(float(weights.mean()), 4),
        "weight_used_share": round(float((weights > 0.0).mean()), 4),
        "rss_growth_mb": round(rss_end - rss_start, 3),
    }
    return figures, contexts, sticks


def _stats(us) -> dict[str, float]:
    import numpy as np

    a = np.asarray(us, dtype=float)
    return {
        "p50": round(float(np.percentile(a, 50)), 2),
        "p99": round(float(np.percentile(a, 99)), 2),
        "max": round(float(a.max()), 2),
        "mean": round(float(a.mean()), 2),
    }


def _config_from_args(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    """The engine's config of the workload (and the ``--set`` overrides); ValueError if bad."""
    from intent.config import EngineConfig

    overrides = _parse_overrides(args.set)
    mapping = {
        "n_primitives": args.primitives,
        "queue_length": args.k,
        "window": args.window,
        "adapt": "all" if args.dims == 3 else "yaw",
        **({"lwpr_backend": args.backend} if args.backend else {}),
        **overrides,
    }
    if args.sim_seconds > 0.0:
        mapping.setdefault("memory_enabled", True)
    cfg = EngineConfig.from_mapping(mapping)
    if args.ticks < 1 or args.warmup < 0 or args.seed < 0 or args.sim_seconds < 0.0:
        raise ValueError("--ticks must be >= 1, --warmup, --seed and --sim-seconds >= 0")
    if args.sim_seconds > 0.0 and not cfg.memory_enabled:
        raise ValueError("--sim-seconds needs the route memory (memory_enabled=true)")
    return cfg, overrides


def _timed_ticks(engine: Any, raws: Any, contexts: list[Any], n: int, dims: Any) -> dict[str, Any]:
    """Time ``select`` (cold and warm) and ``observe_and_prepare`` over ``n`` ticks, with the
    model's coverage and the memory's weight per tick, and the RSS before and after."""
    import numpy as np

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
    memory_weights = np.full(n, 0.0)
    perf = time.perf_counter_ns
    cpu = time.thread_time_ns
    rss_start = current_rss_mb()
    for i, u in enumerate(raws):
        c0, t0 = cpu(), perf()
        sel = engine.select(u)  # first call on the set just prepared, caches cold
        t1, c1 = perf(), cpu()
        engine.select(u)  # the same call again: warm caches, cached score terms
        t1b = perf()
        select_again_ns[i] = t1b - t1
        c1b = cpu()
        rec = engine.observe_and_prepare(u, sel, contexts[i])
        t2, c2 = perf(), cpu()
        select_ns[i] = t1 - t0
        observe_ns[i] = t2 - t1b
        select_cpu_ns[i] = c1 - c0
        observe_cpu_ns[i] = c2 - c1b
        memory_weights[i] = max(engine.memory_weight)
        trusted[i] = rec.trusted_fraction[list(dims)]
        conf[i] = rec.conf_median[list(dims)]
        n_rfs[i] = rec.front_n_rfs[list(dims)]
        if (i + 1) % 5000 == 0:
            print(f"  {i + 1} ticks, rss {current_rss_mb():.1f} MB", file=sys.stderr)
    rss_end = current_rss_mb()

    return {
        "select_ns": select_ns,
        "observe_ns": observe_ns,
        "select_cpu_ns": select_cpu_ns,
        "select_again_ns": select_again_ns,
        "observe_cpu_ns": observe_cpu_ns,
        "trusted": trusted,
        "conf": conf,
        "n_rfs": n_rfs,
        "memory_weights": memory_weights,
        "rss_start": rss_start,
        "rss_end": rss_end,
    }


def _coverage(timed: dict[str, Any], dims: Any) -> dict[str, Any]:
    """Per adapted dimension: how much of the dense set the front model covers, over the run."""
    import numpy as np

    from intent.config import DIMENSIONS

    trusted, conf, n_rfs = timed["trusted"], timed["conf"], timed["n_rfs"]
    return {
        DIMENSIONS[d]: {
            "trusted_fraction_mean": round(float(trusted[:, j].mean()), 4),
            "trusted_fraction_min": round(float(trusted[:, j].min()), 4),
            "conf_median": round(float(np.median(conf[:, j])), 4),
            "front_n_rfs_mean": round(float(n_rfs[:, j].mean()), 2),
            "front_n_rfs_max": int(n_rfs[:, j].max()),
        }
        for j, d in enumerate(dims)
    }


def _result(
    args: argparse.Namespace,
    cfg: Any,
    backend: str,
    overrides: dict[str, Any],
    timed: dict[str, Any],
    memory_figures: dict[str, Any] | None,
) -> dict[str, Any]:
    """The benchmark's JSON: the workload, the per-tick figures, the coverage, the targets."""
    import numpy as np

    n = args.ticks
    dims = cfg.adapted_dims
    select_ns, observe_ns = timed["select_ns"], timed["observe_ns"]
    rss_start, rss_end = timed["rss_start"], timed["rss_end"]
    select_us = _stats(select_ns / 1e3)
    observe_us = _stats(observe_ns / 1e3)
    tick_us = _stats((select_ns + observe_ns) / 1e3)
    coverage = _coverage(timed, dims)
    observe_target = TARGET_OBSERVE_P99_US[args.dims]
    rss_growth = rss_end - rss_start
    return {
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
        "select_cpu_us": _stats(timed["select_cpu_ns"] / 1e3),
        # select_us is the first call on a freshly prepared set, right after the model update
        # ran in this same thread (caches cold); select_repeat_us repeats it with warm caches
        "select_repeat_us": _stats(timed["select_again_ns"] / 1e3),
        "observe_and_prepare_cpu_us": _stats(timed["observe_cpu_ns"] / 1e3),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "rss_start_mb": round(rss_start, 2),
        "rss_end_mb": round(rss_end, 2),
        "rss_growth_mb": round(rss_growth, 3),
        "coverage": coverage,
        # with --sim-seconds: the route memory over the long flight (fed directly), and its
        # weight over the timed engine ticks that follow it on the same course
        "route_memory": None
        if memory_figures is None
        else {
            **memory_figures,
            "p99_target_us": TARGET_MEMORY_TICK_P99_US,
            "rss_target_mb_per_hour": TARGET_MEMORY_RSS_MB_PER_HOUR,
            "timed_ticks_weight_mean": round(float(np.mean(timed["memory_weights"])), 4),
        },
        "targets": {
            "select_p99_us": TARGET_SELECT_P99_US,
            "observe_and_prepare_p99_us": observe_target,
            "rss_growth_mb": TARGET_RSS_GROWTH_MB,
            "select_met": select_us["p99"] <= TARGET_SELECT_P99_US,
            "observe_and_prepare_met": observe_us["p99"] <= observe_target,
            "rss_met": rss_growth <= TARGET_RSS_GROWTH_MB,
        },
        "machine": machine_info(numpy=np.__version__),
    }


def run(args: argparse.Namespace) -> int:
    """Run the workload; 0 on success, 2 for a bad workload or config."""

    from intent.engine import IntentEngine

    try:
        cfg, overrides = _config_from_args(args)
    except ValueError as exc:
        print(f"teleopd bench engine: {exc}", file=sys.stderr)
        return 2

    engine = IntentEngine(cfg, seed=args.seed)
    backend = engine._reward.queue.backend
    if backend != cfg.lwpr_backend:
        print(f"teleopd bench engine: backend {cfg.lwpr_backend} is unavailable", file=sys.stderr)
        return 1
    raws = pilot_signal(args.warmup + args.ticks, cfg.rate_hz, args.seed, args.dims)
    contexts = [None] * raws.shape[0]
    memory_figures = None
    if args.sim_seconds > 0.0:
        print(f"bench engine: {args.sim_seconds:g} s of course into the memory", file=sys.stderr)
        memory_figures, _, _ = _fill_memory(engine, args.sim_seconds, args.seed)
        # the timed ticks fly the course again from its start (the memory's first lap)
        contexts, course_sticks = course_flight(
            raws.shape[0], cfg.rate_hz, args.seed, cfg.yaw_rate_max_rad_s
        )
        raws = course_sticks
        if args.dims == 3:
            raws[:, 2] = pilot_signal(raws.shape[0], cfg.rate_hz, args.seed, 3)[:, 2]
    print(
        f"bench engine: N={cfg.n_primitives} k={cfg.queue_length} m={cfg.window} "
        f"dims={args.dims}, {args.warmup} warm-up + {args.ticks} timed ticks",
        file=sys.stderr,
    )
    for u, ctx in zip(raws[: args.warmup], contexts[: args.warmup], strict=True):
        engine.observe_and_prepare(u, engine.select(u), ctx)

    n = args.ticks
    dims = cfg.adapted_dims
    timed = _timed_ticks(engine, raws[args.warmup :], contexts[args.warmup :], n, dims)

    result = _result(args, cfg, backend, overrides, timed, memory_figures)
    select_us, observe_us = result["select_us"], result["observe_and_prepare_us"]
    rss_growth = result["rss_growth_mb"]
    print(
        f"select p50/p99 {select_us['p50']}/{select_us['p99']} us, observe_and_prepare "
        f"p50/p99 {observe_us['p50']}/{observe_us['p99']} us, rss growth {rss_growth:.2f} MB",
        file=sys.stderr,
    )
    print_result(result, compact=args.json)
    return 0
