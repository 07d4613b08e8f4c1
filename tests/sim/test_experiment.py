"""A short closed-loop experiment through the real CLI: JSON structure, finite numbers, PNGs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from daemon.cli import main
from sim.conditions import resolve_conditions
from sim.experiment import ExperimentConfig
from sim.paths import make_path
from sim.pilot import profile
from sim.runner import TrialSetup, check_feasible, run_trial

SHORT = {
    "trials": 2,
    "path": {"name": "circle", "radius_m": 0.4},
    "pilot": {"profile": "novice"},
    "conditions": ["raw", "lpf", "adaptive"],
    "sweep": {
        "lpf_weight": [0.5, 0.9],
        "one_euro_min_cutoff_hz": [1.0],
        "one_euro_beta": [0.5],
        "alpha_beta_alpha": [0.1, 0.4],
        "alpha_beta_beta": [0.01],
    },
}


def _finite(x) -> bool:
    return x is None or (isinstance(x, float | int) and math.isfinite(x))


@pytest.mark.slow
def test_short_experiment_writes_json_and_figures(tmp_path, capsys):
    config = tmp_path / "exp.yaml"
    config.write_text(yaml.safe_dump({"experiment": SHORT}))
    plots = tmp_path / "fig"
    code = main(
        ["experiment", "--config", str(config), "--sweep", "--json", "--plot", str(plots),
         "--jobs", "1"]
    )  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert set(summary["conditions"]) == {"raw", "lpf", "adaptive"}
    for c in summary["conditions"].values():
        for key in ("jse_cmd", "jse_stick", "path_rms_m", "lap_s"):
            assert len(c[key]) == 2 and all(_finite(v) for v in c[key])
        assert all(0.0 <= v <= 1.0 for v in c["jse_cmd"] + c["jse_stick"])
    assert set(summary["intent_change_latency_ticks"]) == {"raw", "lpf", "adaptive"}
    assert [r["params"]["weight"] for r in summary["sweeps"]["lpf"]] == [0.5, 0.9]
    assert len(summary["sweeps"]["one_euro"]) == 1
    assert [r["params"] for r in summary["sweeps"]["alpha_beta"]] == [
        {"alpha": 0.1, "beta": 0.01},
        {"alpha": 0.4, "beta": 0.01},
    ]
    for rows in summary["sweeps"].values():
        assert all(_finite(r["jse_cmd"]) and _finite(r["path_rms_m"]) for r in rows)
    assert "adaptive" in summary["pareto"] and summary["targets"]["trials"] == 2
    for c in summary["conditions"].values():  # the per-axis figures too
        for key in ("jse_speed", "jse_climb", "jse_sum", "path_rms_3d_m", "height_rms_m"):
            assert len(c[key]) == 2 and all(_finite(v) for v in c[key])
    assert "adaptive" in summary["pareto_3d"] and summary["targets_3d"]["trials"] == 2
    names = ("fig4_jse_per_trial.png", "fig2_time_series.png", "pareto.png")
    for name in (*names, "fig2_axes.png", "pareto_3d.png"):
        data = (plots / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert "Pareto front" in err and "union front of every sweep" in err


def test_runner_is_deterministic_and_flies_the_path():
    setup = TrialSetup(make_path("circle", radius_m=0.4), profile("expert"))
    cond = resolve_conditions(["raw"])[0]
    a = run_trial(setup, cond, seed=3)
    b = run_trial(setup, cond, seed=3)
    np.testing.assert_array_equal(a.stick, b.stick)
    np.testing.assert_array_equal(a.pos_ned_m, b.pos_ned_m)
    assert a.completed and a.lap_s < 2.0 * setup.path.length_m / setup.pilot.speed_m_s
    assert float(np.sqrt(np.mean(a.distance_m**2))) < 0.15  # the pilot does fly the circle
    assert np.all(np.isfinite(a.cmd_yaw_rate_rad_s))


def test_runner_refuses_a_path_the_range_cannot_fly(tmp_path, capsys):
    setup = TrialSetup(make_path("circle", radius_m=0.2), profile("novice"))
    with pytest.raises(ValueError, match="cannot be flown"):
        check_feasible(setup)
    config = tmp_path / "tight.yaml"
    config.write_text(yaml.safe_dump({"path": {"name": "circle", "radius_m": 0.2}}))
    assert main(["experiment", "--config", str(config), "--trials", "1"]) == 2
    assert "cannot be flown" in capsys.readouterr().err
    assert main(["experiment", "--config", str(tmp_path / "missing.yaml")]) == 2


def test_experiment_config_rejects_unknown_keys_by_name():
    with pytest.raises(ValueError, match="experiment.trails"):
        ExperimentConfig.from_mapping({"trails": 3})
    with pytest.raises(ValueError, match="pilot.tremor"):
        ExperimentConfig.from_mapping({"pilot": {"tremor": 1.0}})
    with pytest.raises(ValueError, match="engine"):
        ExperimentConfig.from_mapping({"condition_defs": {"x": {"engine": {"betta": 1}}}})
    with pytest.raises(ValueError, match="condition='nope'"):
        ExperimentConfig.from_mapping({"conditions": ["raw", "nope"]})
