"""`teleopd bench engine`: one JSON object on stdout with both halves' timings, RSS and coverage."""

import json
import math

from daemon.cli import main


def test_bench_engine_prints_one_json_object_with_timings_and_coverage(capsys):
    code = main(["bench", "engine", "--json", "--ticks", "30", "--warmup", "10", "--k", "4"])
    out = capsys.readouterr()
    assert code == 0
    result = json.loads(out.out)
    assert result["benchmark"] == "engine" and result["workload"]["k"] == 4
    for half in ("select_us", "observe_and_prepare_us", "tick_us"):
        stats = result[half]
        assert 0 < stats["p50"] <= stats["p99"] <= stats["max"]
    assert math.isfinite(result["rss_growth_mb"])
    assert 0.0 <= result["coverage"]["yaw"]["trusted_fraction_mean"] <= 1.0
    assert "select p50/p99" in out.err


def test_bench_engine_three_dims_reports_every_dimension(capsys):
    code = main(
        [
            "bench",
            "engine",
            "--json",
            "--ticks",
            "5",
            "--warmup",
            "2",
            "--dims",
            "3",
            "--primitives",
            "21",
            "--set",
            "train_samples=4",
        ]
    )
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and set(result["coverage"]) == {"speed", "yaw", "climb"}
    assert result["workload"]["overrides"] == {"train_samples": 4}


def test_bench_engine_bad_workload_is_a_usage_error(capsys):
    assert main(["bench", "engine", "--primitives", "100"]) == 2
    assert "engine.n_primitives" in capsys.readouterr().err
    assert main(["bench", "engine", "--set", "nonsense=1"]) == 2


def test_bench_engine_reports_the_route_memory_after_a_long_flight(capsys):
    code = main(
        [
            "bench",
            "engine",
            "--json",
            "--ticks",
            "40",
            "--warmup",
            "5",
            "--k",
            "4",
            "--sim-seconds",
            "120",
            "--set",
            "memory_max_samples=400",
        ]
    )
    out = capsys.readouterr()
    assert code == 0
    memory = json.loads(out.out)["route_memory"]
    assert memory["ticks"] == 6000 and memory["samples_stored"] > 400
    assert memory["samples_held"] == memory["max_samples"] == 400 and memory["under_cap"]
    assert 0 < memory["observe_us"]["p50"] <= memory["observe_us"]["p99"]
    assert memory["weight_used_share"] > 0.5  # a repeated course: the memory is used
    assert memory["timed_ticks_weight_mean"] > 0.0
