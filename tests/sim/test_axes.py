"""Per-axis figures on synthetic signals, the three-axis verdict, and the CLI flag."""

from __future__ import annotations

import argparse
import types

import numpy as np
import pytest

from lab.commands.experiment import _load, configure
from sim.axes import (
    adapt_all_vs_yaw,
    axis_alphas,
    axis_latency,
    axis_trial_metrics,
    judge_3d,
    targets_3d,
)

DT_S = 0.02


def _trial(cmd_axes, *, intended=None, selected=None, distance=None, height=None):
    n = cmd_axes.shape[0]
    return types.SimpleNamespace(
        dt_s=DT_S,
        cmd_axes=cmd_axes,
        intended_stick=np.zeros((n, 3)) if intended is None else intended,
        selected=np.zeros((n, 3)) if selected is None else selected,
        distance_3d_m=np.zeros(n) if distance is None else distance,
        height_error_m=np.zeros(n) if height is None else height,
    )


def test_each_axis_is_scored_with_its_own_alpha_from_raw():
    t = np.arange(1000) * DT_S
    smooth = np.column_stack([0.5 + 0.1 * np.sin(t), np.sin(0.5 * t), 0.3 * np.sin(0.3 * t)])
    rng = np.random.default_rng(0)
    # the raw speed axis is noisy at the speed scale (0.02 m/s), the climb axis at 0.05 m/s
    noisy = smooth + rng.normal(0.0, 1.0, smooth.shape) * np.array([0.02, 0.1, 0.05])
    alphas = axis_alphas([_trial(noisy)], DT_S)
    assert alphas["speed"] < alphas["climb"] < alphas["yaw"]
    height = np.full(1000, 0.2)
    m_raw = axis_trial_metrics(_trial(noisy, height=height, distance=2 * height), alphas)
    m_smooth = axis_trial_metrics(_trial(smooth), alphas)
    assert m_smooth["jse_speed"] < m_raw["jse_speed"]
    assert m_smooth["jse_climb"] < m_raw["jse_climb"]
    assert m_smooth["jse_sum"] < m_raw["jse_sum"]
    assert m_raw["height_rms_m"] == pytest.approx(0.2) and m_raw["path_rms_3d_m"] == pytest.approx(
        0.4
    )


def test_latency_per_axis_times_each_axis_s_own_steps():
    n = 100
    intended = np.zeros((n, 3))
    intended[20:, 2] = 0.5  # a climb step at tick 20; speed and yaw never step
    selected = np.zeros((n, 3))
    selected[20:, 2] = np.minimum(0.5, 0.1 * np.arange(1, n - 19))  # 90 % (0.45) at tick 24
    lat = axis_latency([_trial(np.zeros((n, 3)), intended=intended, selected=selected)], 0.1)
    assert lat["climb"] == {"median": 4.0, "steps": 1}
    assert lat["speed"] == {"median": None, "steps": 0}


def _summary(adaptive_sum: float, adaptive_rms: float) -> dict:
    def cond(jse: float, rms: float, trials: int = 10) -> dict:
        return {
            "jse_speed": [jse] * trials,
            "jse_cmd": [jse] * trials,
            "jse_climb": [jse] * trials,
            "jse_sum": [adaptive_sum if jse < 0.5 else 3 * jse] * trials,
            "path_rms_3d_m": [rms] * trials,
            "height_rms_m": [rms] * trials,
        }

    conditions = {"raw": cond(0.5, 0.10), "adaptive": cond(0.3, adaptive_rms)}
    sweeps = {"lpf": [{"params": {"weight": 0.9}, "jse_sum": 1.0, "path_rms_3d_m": 0.105}]}
    summary = {"conditions": conditions, "sweeps": sweeps}
    summary["pareto_3d"] = judge_3d(conditions, sweeps)
    return summary


def test_the_three_axis_target_needs_every_axis_below_raw_and_no_dominating_setting():
    met = targets_3d(_summary(adaptive_sum=0.9, adaptive_rms=0.108))
    assert met["jse_wins_vs_raw"] == {"speed": 10, "yaw": 10, "climb": 10}
    assert met["path_rms_3d_ratio_vs_raw"] == pytest.approx(1.08)
    assert met["dominated_by"] == 0 and met["met"]
    # the lpf setting has less JSE summed over the axes and less 3-D path error: dominated
    dominated = targets_3d(_summary(adaptive_sum=1.2, adaptive_rms=0.108))
    assert dominated["dominated_by"] == 1 and not dominated["met"]
    too_far = targets_3d(_summary(adaptive_sum=0.9, adaptive_rms=0.12))  # x1.2 raw's path
    assert not too_far["met"]


def test_adapt_all_against_adapt_yaw_is_paired_per_axis():
    summary = _summary(0.9, 0.108)
    conds = summary["conditions"]
    assert adapt_all_vs_yaw(conds) is None  # no adaptive_yaw flown
    conds["adaptive_yaw"] = {**conds["raw"], "jse_cmd": [0.3] * 10}
    out = adapt_all_vs_yaw(conds)
    assert out["jse_speed"]["wins"] == 10 and out["jse_yaw"]["wins"] == 0
    assert out["jse_climb"]["ratio"] == pytest.approx(0.6)


def test_the_adapt_flag_sets_the_engine_and_rejects_other_values():
    parser = argparse.ArgumentParser()
    configure(parser)
    cfg = _load(parser.parse_args(["climbing_lemniscate", "--adapt", "all"]))
    assert cfg.engine.adapt == "all" and cfg.engine.adapted_dims == (0, 1, 2)
    assert cfg.path == "climbing_lemniscate"
    assert _load(parser.parse_args(["gate_slalom"])).engine.adapt == "yaw"
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["--adapt", "speed"])
    assert exc.value.code == 2
