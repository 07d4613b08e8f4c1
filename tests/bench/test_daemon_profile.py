"""`teleopd bench daemon --profile`: the per-part CPU split's shape and sanity (its parts add
up to the measured total), the tick profile's own accounting, the steps' and the quota's
refusals. No timing is asserted: a flight's figures are only checked against each other.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from bench.daemon_profile import split as profile_split
from bench.daemon_profile import take
from daemon.tickprofile import TICK_PARTS, TickProfile, thread_samples

REPO = Path(__file__).resolve().parents[2]


def _spin(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_tick_profile_charges_each_part_the_cpu_it_used() -> None:
    profile = TickProfile()
    for _ in range(3):
        profile.begin()
        _spin(0.002)
        profile.mark("stick")
        time.sleep(0.01)  # waiting is no CPU
        profile.mark("log")
        profile.end()
    ticks, parts = profile.snapshot()
    assert ticks == 3
    assert parts["stick"] >= 3 * 2_000_000  # ns
    assert parts["log"] < parts["stick"]
    assert set(parts) == set(TICK_PARTS)


def test_split_adds_the_parts_up_to_the_total_and_names_the_threads() -> None:
    profile = TickProfile()
    stop = threading.Event()
    busy = threading.Thread(target=lambda: [_spin(0.001) for _ in iter(stop.is_set, True)])
    busy.name = "teleopd-flightlog"
    busy.start()
    try:
        profile.begin()
        t0 = take(profile, worker_cpu_s=1.0, callback_tid=None)
        for _ in range(20):
            profile.begin()
            _spin(0.001)
            profile.mark("control_step")
            _spin(0.0005)
            profile.mark("setpoint_send")
            profile.end()
        _spin(0.005)  # the loop thread outside the ticks: asyncio's share
        time.sleep(0.3)
        t1 = take(profile, worker_cpu_s=1.2, callback_tid=None)
    finally:
        stop.set()
        busy.join()
    result = profile_split(t0, t1)
    parts = result["parts_cpu_fraction"]
    assert set(TICK_PARTS) | {"asyncio", "worker_process", "flightlog_writer"} <= set(parts)
    assert result["ticks"] == 20
    assert parts["control_step"] > parts["setpoint_send"] > 0
    assert parts["asyncio"] > 0 and parts["flightlog_writer"] > 0
    assert parts["worker_process"] == pytest.approx(0.2 / result["window_s"], rel=0.05)
    # the per-thread counters (schedstat) against the process's own (stat, 10 ms ticks)
    assert result["parts_sum_fraction"] == pytest.approx(result["total_cpu_fraction"], rel=0.25)
    assert any(k.startswith("flightlog_writer:") for k in result["per_thread_cpu_fraction"])


def test_thread_samples_name_python_threads() -> None:
    names = {s.name for s in thread_samples()}
    assert threading.current_thread().name in names


def test_the_quota_refusal_names_the_allowed_values() -> None:
    cmd = [sys.executable, "-m", "daemon.cli", "bench", "daemon", "--cpu-quota", "0"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "--cpu-quota 0.0 is not allowed" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.integration  # a real flight on the wall clock: the real-time worker
def test_a_profiled_flight_splits_its_cpu_into_parts_that_add_up() -> None:
    cmd = [sys.executable, "-m", "daemon.cli", "bench", "daemon", "--duration", "3", "--profile"]
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    prof = result["profile"]
    parts = prof["parts_cpu_fraction"]
    assert prof["ticks"] >= 100
    for name in TICK_PARTS:
        assert parts[name] >= 0.0
    for name in ("stick", "setpoint_send", "log", "worker_round_trip", "telemetry_callbacks"):
        assert parts[name] > 0.0, name  # each of them ran in the window
    assert parts["worker_process"] > 0.0 and parts["mavsdk_threads"] > 0.0
    assert set(prof["issue_parts_cpu_fraction"]) == {
        "stick",
        "telemetry",
        "worker_round_trip",
        "setpoint_send",
        "log",
        "asyncio",
    }
    total = prof["total_cpu_fraction"]
    assert prof["parts_sum_fraction"] == pytest.approx(total, rel=0.15)
    assert result["cpu_fraction"] == pytest.approx(total, rel=0.15)  # the bench's own count


def test_no_cgroup_cpu_controller_is_one_line_and_exit_3(monkeypatch, tmp_path, capsys) -> None:
    import argparse

    from bench import cpu_quota
    from bench import daemon as bench_daemon

    monkeypatch.setattr(cpu_quota, "_V2_ROOTS", (tmp_path / "v2",))
    monkeypatch.setattr(cpu_quota, "_V1_CPU", tmp_path / "v1")
    assert "no cgroup CPU controller" in cpu_quota.unavailable_reason()
    parser = argparse.ArgumentParser()
    bench_daemon.configure(parser)
    assert bench_daemon.run(parser.parse_args(["--cpu-quota", "0.25"])) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "teleopd: --cpu-quota: no cgroup CPU controller: neither cgroup v2 with the cpu "
        "controller delegated (cgroup.subtree_control) nor the v1 cpu hierarchy at "
        f"{tmp_path / 'v1'}"
    ]


def test_quota_group_is_made_and_removed_where_the_kernel_has_one() -> None:
    from bench import cpu_quota

    reason = cpu_quota.unavailable_reason()
    if reason is not None:
        pytest.skip(reason)
    quota = cpu_quota.CpuQuota(0.25).enter(move=False)
    try:
        assert quota.group is not None and quota.group.is_dir()
        assert quota.report()["quota_us"] == 2500 and quota.report()["period_us"] == 10_000
    finally:
        group = quota.group
        quota.close()
    assert not group.exists()
