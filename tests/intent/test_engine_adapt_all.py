"""``adapt: all`` keeps the axes apart: a centred climb stick, whose value the
full-authority rule decides, must not reset the yaw belief; the yaw axis then selects as it
does when yaw alone is adapted."""

from __future__ import annotations

import numpy as np

from intent.config import EngineConfig
from intent.engine import IntentEngine


def _yaw_selection(adapt: str, yaw: np.ndarray) -> np.ndarray:
    engine = IntentEngine(EngineConfig(speed_max_m_s=1.25, adapt=adapt), 0)
    out = []
    for u_yaw in yaw:
        u = np.array([0.4, u_yaw, 0.0])  # steady speed, climb centred (the authority rule's 0)
        selection = engine.select(u)
        engine.observe_and_prepare(u, selection)
        out.append(selection.stick[1])
    return np.array(out)


def test_a_centred_climb_stick_does_not_freeze_the_yaw_belief_under_adapt_all():
    rng = np.random.default_rng(1)
    t = np.arange(120) * 0.02
    yaw = 0.6 * np.sin(1.3 * t) + 0.05 * rng.standard_normal(t.size)  # a rising turn, noisy
    all_axes, yaw_only = _yaw_selection("all", yaw), _yaw_selection("yaw", yaw)
    # the selection follows the turn (a frozen belief held it near 0.28 while the stick rose)
    assert np.max(np.abs(all_axes[40:] - yaw[40:])) < 0.2
    assert np.mean(np.abs(all_axes - yaw_only)) < 0.02
