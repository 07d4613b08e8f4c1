"""Test helper of the intent engine (owned by the engine part): fly an engine over raw sticks.

from tests.support.engine_flight import fly
selections, records = fly(engine, raws)   # raws (n, 3) stick units
"""

from __future__ import annotations

from typing import Any

import numpy as np


def fly(engine: Any, raws: np.ndarray) -> tuple[list, list]:
    """Run the engine's two halves (select, then observe_and_prepare) on each raw action;
    return the selections and the records."""
    sels, recs = [], []
    for u in raws:
        sels.append(engine.select(u))
        recs.append(engine.observe_and_prepare(u, sels[-1]))
    return sels, recs
