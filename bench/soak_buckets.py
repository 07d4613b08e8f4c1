"""Per-bucket figures of the soak: what each stretch of simulated time cost, and why.

A bucket is a run of consecutive ticks. For each one the soak reports deadline misses, the
inference's wall and CPU percentiles, the front model's receptive-field count (the learner's
workload), the state machine's share of ASSIST ticks, and three views of the machine: the
1-minute load, the share of CPU time the hypervisor stole, and a fixed reference workload
(``ReferenceProbe``: the same engine tick from the same saved state, sampled every
``PROBE_EVERY_TICKS`` ticks through the bucket) whose CPU time changes only when the box
does. Inference CPU divided by the probe's is then the load-free cost of the soak's own work:
a trend there is the soak's (a leak or a workload change), a trend only in the raw figures is
the box's.
"""

from __future__ import annotations

import gc
import os
import time
from typing import Any

PROBE_WARMUP_TICKS = 40
#: one probe sample every this many ticks: ten in a 1000-tick bucket, enough for its median.
#: Each sample first restores the saved engine state, untimed but not free (about 0.15 s with
#: the predictive belief's 150-model noise queue), so sampling every 20 ticks, as before that
#: queue existed, made the probe most of the soak's run time.
PROBE_EVERY_TICKS = 100


def percentile(values: list[float], q: float) -> float:
    """The q-quantile of ``values`` by nearest rank (0 when empty)."""
    if not values:
        return 0.0
    s = sorted(values)
    return s[min(len(s) - 1, int(q * (len(s) - 1) + 0.5))]


def _live_objects() -> int:
    """Objects the garbage collector tracks after a full collection."""
    gc.collect()
    return len(gc.get_objects())


def cpu_jiffies() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs since boot from /proc/stat ((0, 0) where unreadable)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    steal = fields[7] if len(fields) > 7 else 0
    return steal, sum(fields[:8])


class ReferenceProbe:
    """One fixed engine tick (same saved state, same input, so the same work) timed in CPU.

    Its cost depends only on the machine, so its drift over the soak measures the box.
    """

    def __init__(self, engine_config: Any, seed: int) -> None:
        from bench.engine import pilot_signal
        from intent.engine import IntentEngine

        raws = pilot_signal(PROBE_WARMUP_TICKS + 1, engine_config.rate_hz, seed, 1)
        self.engine = IntentEngine(engine_config, seed=seed)
        for u in raws[:-1]:
            self.engine.observe_and_prepare(u, self.engine.select(u))
        self.state = self.engine.state_dict()
        self.raw = raws[-1]
        self.selection = self.engine.select(self.raw)

    def sample_us(self) -> float:
        """Thread-CPU microseconds of the fixed tick (the saved state is restored first)."""
        self.engine.load_state_dict(self.state)
        c0 = time.thread_time()
        self.engine.observe_and_prepare(self.raw, self.selection)
        return (time.thread_time() - c0) * 1e6


class BucketMeter:
    """Accumulates one bucket's ticks; ``close`` returns its figures and starts the next."""

    def __init__(self, deadline_us: float, probe: ReferenceProbe | None) -> None:
        self.deadline_us = deadline_us
        self.probe = probe
        self.buckets: list[dict[str, Any]] = []
        self._start()

    def _start(self) -> None:
        self.ticks = self.misses = self.assist = self.submitted = self.held = 0
        self.infer_wall_us: list[float] = []
        self.infer_cpu_us: list[float] = []
        self.tick_us: list[float] = []
        self.probe_us: list[float] = []
        self.front_rfs: list[int] = []
        self.trusted: list[float] = []
        self._wall0 = time.perf_counter()
        self._jiffies0 = cpu_jiffies()
        self._gc0 = sum(s["collections"] for s in gc.get_stats())

    def tick(
        self, miss: bool, assist: bool, submitted: bool, tick_us: float, held: bool = False
    ) -> None:
        """Count one control tick (``held``: the selector's hold rule kept the selection)."""
        self.ticks += 1
        self.held += bool(held)
        self.misses += bool(miss)
        self.assist += bool(assist)
        self.submitted += bool(submitted)
        self.tick_us.append(tick_us)
        if self.probe is not None and self.ticks % PROBE_EVERY_TICKS == 0:
            self.probe_us.append(self.probe.sample_us())

    def inference(self, cpu_us: float) -> None:
        """Count the CPU time of one submitted inference job."""
        self.infer_cpu_us.append(cpu_us)

    def answer(self, wall_us: float, record: Any) -> None:
        """Count one worker answer: its wall compute time and its record's model figures."""
        self.infer_wall_us.append(wall_us)
        if record is not None:
            self.front_rfs.append(int(record.front_n_rfs.sum()))
            self.trusted.append(float(record.trusted_fraction.max()))

    def close(self, sim_end_s: float, rss_mb: float, log_part: int) -> dict[str, Any]:
        """Finish the bucket: its figures (also appended to ``buckets``)."""
        steal0, total0 = self._jiffies0
        steal1, total1 = cpu_jiffies()
        n = max(1, self.ticks)
        cpu = self.infer_cpu_us
        cpu_p50 = percentile(cpu, 0.5)
        probe_us = percentile(self.probe_us, 0.5)
        rfs = self.front_rfs
        row = {
            "end_sim_s": round(sim_end_s, 1),
            "ticks": self.ticks,
            "misses_per_10k": round(1e4 * self.misses / n, 1),
            "cpu_over_deadline_per_10k": round(1e4 * sum(c > self.deadline_us for c in cpu) / n, 1),
            "assist_share": round(self.assist / n, 4),
            "submitted_share": round(self.submitted / n, 4),
            "held_share": round(self.held / n, 4),
            "infer_wall_us": {
                "p50": round(percentile(self.infer_wall_us, 0.5), 1),
                "p99": round(percentile(self.infer_wall_us, 0.99), 1),
            },
            "infer_cpu_us": {"p50": round(cpu_p50, 1), "p99": round(percentile(cpu, 0.99), 1)},
            "tick_us": {
                "p50": round(percentile(self.tick_us, 0.5), 1),
                "p99": round(percentile(self.tick_us, 0.99), 1),
            },
            "front_rfs_mean": round(sum(rfs) / len(rfs), 2) if rfs else 0.0,
            "front_rfs_max": max(rfs) if rfs else 0,
            "trusted_fraction_mean": (
                round(sum(self.trusted) / len(self.trusted), 4) if self.trusted else 0.0
            ),
            "probe_cpu_us": round(probe_us, 1),
            "infer_cpu_p50_over_probe": round(cpu_p50 / probe_us, 3) if probe_us > 0 else None,
            "wall_s": round(time.perf_counter() - self._wall0, 2),
            "load_1min": round(os.getloadavg()[0], 2),
            "steal_share": round((steal1 - steal0) / (total1 - total0), 4)
            if total1 > total0
            else 0.0,
            "rss_mb": round(rss_mb, 2),
            "gc_collections": sum(s["collections"] for s in gc.get_stats()) - self._gc0,
            # live objects: what is left after a collection (so garbage that another user of
            # this process, e.g. a test before the soak, leaves to the collector is not counted)
            "gc_tracked_objects": _live_objects(),
            "log_part": log_part,
        }
        self.buckets.append(row)
        self._start()
        return row
