"""The inference worker loads the compiled LWPR kernels off the control loop: from numba's cache,
or, on a cold cache, compiling them while the loop flies raw (submissions refused, polls never
blocking), then answering as usual."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from daemon.config import build_section
from daemon.worker import InferenceWorker
from intent.config import EngineConfig
from intent.selector import Selector

PERIOD_S = 0.02


def _worker(mode: str, backend: str = "numba") -> InferenceWorker:
    return InferenceWorker(
        EngineConfig(lwpr_backend=backend),
        build_section("worker", {"mode": mode, "restart_after_misses": 10000}),
        period_s=PERIOD_S,
    )


def _fly(worker: InferenceWorker, ticks: int, wait_s: float) -> dict:
    """Tick at PERIOD_S: poll, submit; until ready (at most ``wait_s``), then ``ticks`` more."""
    selector = Selector(EngineConfig())
    out = {"refused": 0, "answers": [], "notices": [], "longest_poll_s": 0.0, "ready_after": None}
    t_end = time.monotonic() + wait_s
    tick = 0
    after = 0
    while time.monotonic() < t_end and after < ticks:
        now = time.monotonic()
        t0 = time.perf_counter()
        out["answers"] += worker.poll(now, 0.5)
        out["longest_poll_s"] = max(out["longest_poll_s"], time.perf_counter() - t0)
        out["notices"] += worker.take_notices()
        raw = np.array([0.2, 0.3 * np.sin(tick / 5), 0.0])
        accepted = worker.submit(tick, raw, selector.raw(raw), now)
        if worker.ready:
            out["ready_after"] = out["ready_after"] or tick
            after += 1
        elif not accepted:
            out["refused"] += 1
        tick += 1
        time.sleep(PERIOD_S)
    return out


def test_warm_cache_loads_the_kernels_and_says_so():
    worker = _worker("thread")
    worker.start()
    try:
        out = _fly(worker, 10, wait_s=60)
    finally:
        worker.stop()
    assert out["notices"] == ["kernel_ready"]
    assert worker.kernel_state == "numba" and worker.kernel_report["from_cache"] is True
    assert len(out["answers"]) >= 2


def test_the_numpy_backend_loads_no_kernels():
    worker = _worker("inline", backend="numpy")
    worker.start()
    try:
        out = _fly(worker, 3, wait_s=20)
    finally:
        worker.stop()
    assert out["notices"] == [] and worker.kernel_state == ""
    assert len(out["answers"]) >= 2


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_cold_cache_compiles_in_the_worker_while_the_loop_flies_raw(tmp_path, monkeypatch):
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))  # inherited by the spawned worker
    worker = _worker("process")
    worker.start()
    try:
        out = _fly(worker, 10, wait_s=900)
    finally:
        worker.stop()
    assert out["notices"] == ["kernel_compiling", "kernel_ready"]
    assert worker.kernel_state == "numba" and worker.kernel_report["from_cache"] is False
    assert worker.kernel_report["cache_dir"] == str(cache) and any(cache.rglob("*.nbi"))
    assert worker.restarts == 0
    # raw while compiling: every submission refused, and the loop's poll never waited on it
    assert out["refused"] >= 25 and out["longest_poll_s"] < 0.1
    assert len(out["answers"]) >= 2  # then assisted: the engine answers


def test_the_control_process_never_loads_the_kernels():
    """The flight log's engine columns are probed in the control process: on the numpy
    backend, so that a cold cache can never compile there (the worker loads the kernels)."""
    code = (
        "import sys\n"
        "from daemon.app import engine_columns\n"
        "from intent.config import EngineConfig\n"
        "assert engine_columns(EngineConfig(lwpr_backend='numba'))\n"
        "assert 'numba' not in sys.modules and 'intent.lwpr_kernel' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
