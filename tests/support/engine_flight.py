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


def assert_full_authority(engine: Any, speed_stick: float = 0.2) -> None:
    """The authority rule on the engine's next selection: a full (or all but full) yaw stick
    selects the extreme primitive, a centred one (within half a grid step) selects zero."""
    cfg = engine.config
    half = 1.0 / (cfg.n_primitives - 1)
    for side in (-1.0, 1.0):
        for u in (side, side * (1.0 - 0.9 * half)):
            s = engine.select(np.array([speed_stick, u, 0.0]))
            assert s.stick[1] == side and s.action[1] == side * cfg.yaw_rate_max_rad_s
    assert engine.select(np.array([speed_stick, 0.4 * half, 0.0])).stick[1] == 0.0
    assert engine.select(np.array([speed_stick, 0.0, 0.0])).action[1] == 0.0
