"""`teleopd warmup`: compile the LWPR kernels and write them to numba's cache (a deployment step).

Compilation belongs to the install, not to the first flight: ``make venv`` runs this, and the
field install runs it as the service user with the unit's ``NUMBA_CACHE_DIR`` (README, "Field
deployment"), so that ``teleopd run`` loads the kernels in about a second instead of compiling
them for a minute while the loop flies raw. Importing the kernel module compiles every
signature the engine uses (they are eager, one per entry point) or loads it from the cache;
then a small queue tick and LWPR update run through each entry point once.

Prints one JSON object: whether the kernel is available, the seconds it took, whether every
entry point came from the cache, and the cache directory. Exit 0 when the kernel is ready,
1 when it is not (numba missing or compilation failed: the engine would fall back to numpy).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any


def configure(parser: argparse.ArgumentParser) -> None:
    """``--json`` (the output is always one JSON object)."""
    parser.add_argument("--json", action="store_true", help="print one JSON object (always done)")


def warm() -> dict[str, Any]:
    """Compile or load the kernels and exercise every entry point once; the timings."""
    import numpy as np

    from daemon.kernelcache import load_report

    t0 = time.perf_counter()
    out = load_report()
    if not out["available"]:
        return out
    from intent.lwpr import LWPR
    from intent.model_queue import ModelQueue

    rng = np.random.default_rng(0)
    queue = ModelQueue(2, 3, groups=2)
    queue.tick(rng.uniform(-1, 1, (2, 4, 3)), rng.uniform(0, 1, (2, 4)), [np.zeros((5, 3))] * 2)
    queue.update(rng.uniform(-1, 1, (2, 4, 3)), rng.uniform(0, 1, (2, 4)))
    queue.predict_front(np.zeros((5, 3)), group=1)
    model = LWPR(2)
    model.update_batch(rng.uniform(-1, 1, (20, 2)), rng.uniform(0, 1, 20))
    model.predict_conf(np.zeros((3, 2)))
    out["seconds"] = round(time.perf_counter() - t0, 3)
    return out


def run(args: argparse.Namespace) -> int:
    """Warm the cache; one JSON object on stdout, a one-line summary on stderr."""
    result = warm()
    print(json.dumps(result))
    if not result["available"]:
        print(f"teleopd warmup: the LWPR kernel is unavailable: {result['error']}", file=sys.stderr)
        return 1
    how = "loaded from the cache" if result["from_cache"] else "compiled and cached"
    print(
        f"teleopd warmup: LWPR kernels {how} in {result['seconds']:.1f} s ({result['cache_dir']})",
        file=sys.stderr,
    )
    return 0
