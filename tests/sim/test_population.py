"""``teleopd experiment --population``: sets of courses x pilots x seeds, judged on the fronts."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from daemon.cli import main
from sim.experiment import ExperimentConfig, run_experiment
from sim.population import PopulationConfig, judge_set, run_population

SMALL = Path(__file__).resolve().parents[2] / "configs" / "population-small.yaml"
EXAMPLE = SMALL.with_name("population.yaml")
LPF_ONLY = {"lpf_weight": [0.5, 0.9], "one_euro_min_cutoff_hz": [], "alpha_beta_alpha": []}
TINY_SWEEP = {
    "lpf_weight": [0.5, 0.9],
    "one_euro_min_cutoff_hz": [1.0],
    "one_euro_beta": [0.5],
    "alpha_beta_alpha": [0.2],
    "alpha_beta_beta": [0.01],
}


def _load(path: Path) -> dict:
    return yaml.safe_load(path.read_text())["population"]


@pytest.mark.slow
def test_small_population_through_the_cli():
    # a process of its own, as a user runs it (a pool forked from the test runner's process, with
    # the native threads earlier tests left in it, once hung in CI)
    done = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "experiment", "--population", str(SMALL), "--json",
         "--jobs", "2"],
        cwd=SMALL.parents[1], capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    code, out, err = done.returncode, done.stdout, done.stderr
    assert code == 0, err
    summary = json.loads(out)
    sets = summary["sets"]
    assert [(s["course"], s["pilot"]) for s in sets] == [
        ("circle", "novice"),
        ("circle", "shaky"),
        ("random_short", "novice"),
        ("random_short", "shaky"),
    ]
    assert summary["setup"]["engine_conditions"] == ["adaptive"]
    assert summary["setup"]["views"] == ["all"]  # no sessions: one view
    for s in sets:
        judged = s["all"]["mean"]
        front = judged["union_front"]
        assert front and all(f["filter"] in ("lpf", "one_euro", "alpha_beta") for f in front)
        rms = [f["path_rms_m"] for f in front]
        jse = [f["jse_cmd"] for f in front]
        assert rms == sorted(rms) and jse == sorted(jse, reverse=True)  # a front
        a = judged["conditions"]["adaptive"]
        if a["front_jse_at_path_rms"] is not None:
            expected = (a["jse_cmd"] - a["front_jse_at_path_rms"]) / a["front_jse_at_path_rms"]
            assert math.isclose(a["jse_excess_over_front"], expected)
        for setting in a["dominated_by"]:
            assert setting.split("(")[0] in ("lpf", "one_euro", "alpha_beta")
    verdict = summary["population"]["all"]["verdict"]["adaptive"]["mean"]
    dominated = sum(bool(s["all"]["mean"]["conditions"]["adaptive"]["dominated_by"]) for s in sets)
    assert verdict["sets"] == 4 and verdict["sets_dominated"] == dominated
    means = summary["population"]["all"]["means"]
    assert set(verdict["best_per_family"]) == {"lpf", "one_euro", "alpha_beta"}
    for row in verdict["settings_better_in_both_geomeans"]:
        m = means[row["setting"]]
        assert m["geomean_jse_cmd"] < means["adaptive"]["geomean_jse_cmd"]
        assert m["geomean_path_rms_m"] < means["adaptive"]["geomean_path_rms_m"]
    assert "population geometric means" in err and "adaptive: dominated on" in err


def test_population_means_are_geometric_means_of_the_sets_ratios_to_raw():
    # two sets of one trial each, flown through run_population and checked against the
    # set experiments run on their own
    d = {
        "trials": 1,
        "seed_streams": [5],
        "courses": {"circle": {"name": "circle", "radius_m": 0.5}},
        "pilots": ["novice", "hurried"],
        "conditions": ["raw", "adaptive"],
        "sweep": LPF_ONLY,
    }
    population = run_population(PopulationConfig.from_mapping(d), jobs=1)
    ratios = []
    for pset in population.config.sets:
        alone = run_experiment(pset.config, sweep=True).summary
        c = alone["conditions"]
        ratios.append(c["adaptive"]["jse_cmd"][0] / c["raw"]["jse_cmd"][0])
    means = population.summary["population"]["all"]["means"]["adaptive"]
    assert math.isclose(means["geomean_jse_cmd"], math.sqrt(ratios[0] * ratios[1]))
    assert math.isclose(means["median_over_sets_jse_cmd"], float(np.median(ratios)))
    assert population.config.sets[1].config.pilot.speed_m_s == 0.6  # the hurried profile


def test_sessions_report_the_first_lap_apart_from_the_later_laps():
    d = {
        "trials": 2,
        "laps": 2,
        "carry_state": True,
        "seed_streams": [0],
        "courses": {
            "circle": {"name": "circle", "radius_m": 0.5},
            "random": {"name": "random_course", "seed": 4, "length_m": 2.0},
        },
        "pilots": ["novice"],
        "conditions": ["raw", "adaptive"],
        "sweep": LPF_ONLY,
    }
    cfg = PopulationConfig.from_mapping(d)
    assert [s.config.laps for s in cfg.sets] == [2, 1]  # an open course flies one lap
    population = run_population(cfg, jobs=2)
    summary = population.summary
    assert summary["setup"]["views"] == ["all", "first_lap", "later_laps"]
    circle = population.experiments[0]
    first, second = circle.results["adaptive"]
    assert first.laps == 2 and first.completed and np.any(first.lap_index == 1)
    adaptive = circle.summary["conditions"]["adaptive"]
    # the session's first lap is the first trial's first lap; the second trial is all later
    assert adaptive["jse_cmd_first_lap"][0] is not None
    assert adaptive["jse_cmd_first_lap"][1] is None
    assert all(v is not None for v in adaptive["jse_cmd_later_laps"])
    for view in ("first_lap", "later_laps"):
        judged = summary["sets"][0][view]["mean"]
        assert "adaptive" in judged["conditions"] and judged["union_front"]
    # the random course is one lap a trial: with the state carried, trial 2 is a later lap
    random_set = population.experiments[1].summary["conditions"]["adaptive"]
    assert random_set["jse_cmd_first_lap"][0] is not None
    assert random_set["jse_cmd_later_laps"][0] is None
    # a carried engine is not a fresh one: trial 2 differs from trial 2 flown fresh
    fresh = run_experiment(
        ExperimentConfig.from_mapping(
            {"trials": 2, "laps": 2, "path": d["courses"]["circle"], "conditions": ["adaptive"]}
        )
    )
    assert not np.array_equal(fresh.results["adaptive"][1].selected, second.selected)
    np.testing.assert_array_equal(fresh.results["adaptive"][0].selected, first.selected)


def test_bad_population_files_exit_2_naming_the_key(tmp_path, capsys):
    cases = {
        "trails": ({"trails": 3}, "population.trails"),
        "streams": ({"seed_streams": [1, 1]}, "seed_streams"),
        "pilot": ({"pilots": ["nobody"]}, "profile='nobody'"),
        "course": ({"courses": {"x": {"name": "spiral"}}}, "path: value 'spiral'"),
        "laps": ({"laps": 0}, "population.laps"),
    }
    for name, (change, message) in cases.items():
        d = {**_load(SMALL), **change}
        file = tmp_path / f"{name}.yaml"
        file.write_text(yaml.safe_dump({"population": d}))
        assert main(["experiment", "--population", str(file)]) == 2, name
        assert message in capsys.readouterr().err, name
    code = main(["experiment", "--population", str(SMALL), "--trials", "3"])
    assert code == 2 and "--trials is not allowed" in capsys.readouterr().err


def test_the_example_population_is_at_least_4_courses_4_pilots_2_streams():
    cfg = PopulationConfig.from_mapping(_load(EXAMPLE))  # every set feasible, or ValueError
    assert len({s.course for s in cfg.sets}) >= 4
    assert len({s.pilot for s in cfg.sets}) >= 4
    assert len({s.stream for s in cfg.sets}) >= 2
    assert any(s.config.path == "random_course" for s in cfg.sets)


def test_judge_set_counts_a_setting_as_dominating_only_below_in_both():
    summary = {
        "setup": {"conditions": {"raw": "raw", "adaptive": "engine()"}},
        "conditions": {
            "raw": {"jse_cmd": [0.5], "path_rms_m": [0.05]},
            "adaptive": {"jse_cmd": [0.3, 0.3], "path_rms_m": [0.06, 0.06]},
        },
        "sweeps": {
            "lpf": [
                {"params": {"weight": 0.5}, "jse_cmd": 0.2, "path_rms_m": 0.05},  # dominates
                {"params": {"weight": 0.9}, "jse_cmd": 0.1, "path_rms_m": 0.09},  # lower JSE only
                {"params": {"weight": 0.1}, "jse_cmd": 0.4, "path_rms_m": 0.04},  # lower RMS only
            ]
        },
    }
    judged = judge_set(summary, "all", "mean")
    a = judged["conditions"]["adaptive"]
    assert a["dominated_by"] == ["lpf(weight=0.5)"]
    assert a["front_jse_at_path_rms"] == 0.2
    assert math.isclose(a["jse_excess_over_front"], 0.5)
    assert [f["params"]["weight"] for f in judged["union_front"]] == [0.1, 0.5, 0.9]


def test_laps_need_a_closed_path(capsys):
    cfg = ExperimentConfig.from_mapping({"laps": 2, "path": {"name": "slalom"}})
    with pytest.raises(ValueError, match="laps=2 needs a closed path"):
        cfg.trial_setup()
    assert main(["experiment", "slalom", "--laps", "2", "--carry-state"]) == 2
    assert "laps=2 needs a closed path" in capsys.readouterr().err
