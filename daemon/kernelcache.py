"""Where numba keeps the compiled LWPR kernels, whether they are there, and loading them.

Deployment concerns kept out of ``intent/`` (which stays pure): the cache directory comes from
``NUMBA_CACHE_DIR`` (the systemd unit sets it under ``CacheDirectory=``) or, without it,
numba's default, the ``__pycache__`` beside ``intent/lwpr_kernel.py``. ``teleopd warmup`` fills
it; the inference worker asks ``cache_is_warm()`` before it loads the kernels, so that a cold
cache (a compile of about a minute) is announced before it starts.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path
from typing import Any

#: the compiled entry points of intent.lwpr_kernel (numba writes one index file each)
ENTRY_POINTS = ("bank_learn", "bank_predict", "queue_tick")


def cache_dir() -> Path:
    """The root of numba's cache for the kernels: NUMBA_CACHE_DIR, else intent's __pycache__."""
    configured = os.environ.get("NUMBA_CACHE_DIR")
    if configured:
        return Path(configured)
    import intent

    return Path(intent.__file__).resolve().parent / "__pycache__"


def cache_is_warm() -> bool:
    """Whether every entry point has an index file in the cache (numba still recompiles an
    entry whose source changed since; ``load_report`` says what actually happened)."""
    root = cache_dir()
    if not root.is_dir():
        return False
    found = {p.name.split("-")[0] for p in root.rglob("lwpr_kernel.*.nbi")}
    return all(f"lwpr_kernel.{name}" in found for name in ENTRY_POINTS)


def load_report() -> dict[str, Any]:
    """Load (or compile) the kernels: available, error, seconds, from_cache, cache_dir, and
    the warnings the fallback gave."""
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from intent.lwpr_compiled import kernel_status

        status = kernel_status()
    report: dict[str, Any] = {
        "available": bool(status.get("available")),
        "error": status.get("error"),
        "cache_dir": str(cache_dir()),
        "warnings": [str(w.message) for w in caught],
        "from_cache": False,
    }
    if report["available"]:
        from intent import lwpr_kernel

        hits = [sum(getattr(lwpr_kernel, n).stats.cache_hits.values()) for n in ENTRY_POINTS]
        report["from_cache"] = all(hits)
        report["load_seconds"] = round(status["load_s"], 3)
    report["seconds"] = round(time.perf_counter() - t0, 3)
    return report
