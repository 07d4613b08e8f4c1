"""``teleopd experiment --jobs N``: trials on N processes give exactly what one process gives."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from daemon.cli import main
from sim.conditions import resolve_conditions
from sim.parallel import Task, check_jobs, default_jobs, fly_tasks
from sim.paths import make_path
from sim.pilot import profile
from sim.runner import TrialSetup

SMALL = {
    "trials": 2,
    "path": {"name": "circle", "radius_m": 0.4},
    "pilot": {"profile": "novice"},
    "conditions": ["raw", "lpf", "adaptive"],
    "sweep": {
        "lpf_weight": [0.5, 0.9],
        "one_euro_min_cutoff_hz": [1.0],
        "one_euro_beta": [0.5],
        "alpha_beta_alpha": [0.2],
        "alpha_beta_beta": [0.01],
    },
}


REPO = Path(__file__).resolve().parents[2]


def _run_cli(tmp_path, capsys, jobs: int) -> tuple[str, list[str]]:
    config = tmp_path / "small.yaml"
    config.write_text(yaml.safe_dump({"experiment": SMALL}))
    # a process of its own, as a user runs it: a pool forked from this test runner's process
    # (its threads, the native threads earlier tests left) is not what the command does
    done = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "experiment", "--config", str(config), "--sweep",
         "--json", "--jobs", str(jobs)],
        cwd=REPO, capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    code, out, err = done.returncode, done.stdout, done.stderr
    assert code == 0, err
    summary = json.loads(out)
    wall_s = summary["setup"].pop("wall_s")
    assert wall_s > 0.0
    # the table, without the progress bar's lines and the wall time (they are the clock's)
    table = [line for line in err.splitlines() if not line.startswith(("[", "wall time"))]
    return json.dumps(summary, indent=1), table


@pytest.mark.slow
def test_jobs_two_prints_what_jobs_one_prints(tmp_path, capsys):
    one_json, one_table = _run_cli(tmp_path, capsys, 1)
    two_json, two_table = _run_cli(tmp_path, capsys, 2)
    assert two_json == one_json  # same numbers, same keys, same order
    assert two_table == one_table
    summary = json.loads(one_json)
    assert list(summary["conditions"]) == ["raw", "lpf", "adaptive"]
    assert len(summary["conditions"]["adaptive"]["jse_cmd"]) == 2
    assert [r["params"]["weight"] for r in summary["sweeps"]["lpf"]] == [0.5, 0.9]
    # two trials of one condition differ from one another: each has its own seed
    assert len(set(summary["conditions"]["raw"]["jse_cmd"])) == 2


def test_fly_tasks_keeps_the_tasks_order_and_each_seed():
    setups = [
        TrialSetup(make_path("circle", radius_m=0.4), profile("expert")),
        TrialSetup(make_path("circle", radius_m=0.5), profile("novice")),
    ]
    raw, lpf = resolve_conditions(["raw", "lpf"])
    tasks = [Task(i % 2, (raw, lpf)[i % 3 == 0], 10 + i, f"t{i}") for i in range(5)]
    seen: list[tuple[int, str]] = []
    parallel = fly_tasks(setups, tasks, jobs=2, progress=lambda d, n, w: seen.append((d, w)))
    serial = fly_tasks(setups, tasks, jobs=1)
    assert [r.seed for r in parallel] == [10, 11, 12, 13, 14]
    assert [r.condition for r in parallel] == [t.condition.name for t in tasks]
    for a, b in zip(parallel, serial, strict=True):
        np.testing.assert_array_equal(a.stick, b.stick)
        np.testing.assert_array_equal(a.cmd_yaw_rate_rad_s, b.cmd_yaw_rate_rad_s)
        np.testing.assert_array_equal(a.distance_m, b.distance_m)
    assert [d for d, _ in seen] == [1, 2, 3, 4, 5]  # one report per finished task, in order
    assert [w for _, w in seen] == ["t0", "t1", "t2", "t3", "t4"]


def test_jobs_default_to_the_cores_and_bad_jobs_are_refused(tmp_path, capsys):
    assert default_jobs() == len(os.sched_getaffinity(0))
    assert check_jobs(3) == 3
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ValueError, match="jobs=.*whole number >= 1"):
            check_jobs(bad)
    code = main(["experiment", "circle", "--trials", "1", "--jobs", "0"])
    assert code == 2
    assert "jobs=0 is not allowed" in capsys.readouterr().err
