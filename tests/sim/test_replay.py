"""Replay on synthetic fixture logs: the pilot-log CSV layout and the daemon's gzip flight log."""

from __future__ import annotations

import gzip
import json
import math

import numpy as np
import pytest

from daemon.cli import main
from intent.config import EngineConfig
from sim.conditions import resolve_conditions
from sim.replay import read_stick_log, replay_log, resample


def _pilot_csv(path, seconds: float = 6.0, hz: float = 10.0) -> None:
    rng = np.random.default_rng(7)
    t = 100.0 + np.arange(0.0, seconds, 1.0 / hz)
    roll = np.clip(0.6 * np.sin(2 * math.pi * 0.3 * t) + 0.05 * rng.standard_normal(t.size), -1, 1)
    lines = ["t_s,roll,pitch,yaw,throttle"]
    lines += [f"{a:.3f},{r:.4f},0.0000,0.0000,0.5000" for a, r in zip(t, roll, strict=True)]
    path.write_text("\n".join(lines) + "\n")


def _flight_log_gz(path, seconds: float = 4.0, hz: float = 50.0) -> None:
    """Like the daemon's log: one gzip member per block of rows, and a torn final member."""
    t = np.arange(0.0, seconds, 1.0 / hz)
    yaw = 0.5 * np.sign(np.sin(2 * math.pi * 0.5 * t))
    rows = [f"{a:.4f},0.4,{y:.3f},0.0,ASSISTED\n" for a, y in zip(t, yaw, strict=True)]
    blocks = [b"t_s,stick_speed,stick_yaw,stick_climb,mode\n"]
    blocks += ["".join(rows[i : i + 50]).encode() for i in range(0, len(rows), 50)]
    data = b"".join(gzip.compress(b) for b in blocks)
    torn = gzip.compress(b"9.0000,0.4,0.900,0.0,ASSISTED\n")[:-9]
    path.write_bytes(data + torn)


def test_resample_is_linear_interpolation_on_the_tick():
    t, v = resample(np.array([0.0, 0.1, 0.2]), np.array([0.0, 1.0, 0.0]), 0.02)
    np.testing.assert_allclose(t, np.arange(11) * 0.02, atol=1e-12)
    np.testing.assert_allclose(v, [0, 0.2, 0.4, 0.6, 0.8, 1.0, 0.8, 0.6, 0.4, 0.2, 0.0], atol=1e-9)


def test_replay_of_a_pilot_log_column(tmp_path):
    log = tmp_path / "pilot.csv"
    _pilot_csv(log)
    conds = resolve_conditions(["lpf", "adaptive"])
    replay = replay_log(log, conds, EngineConfig(), column="roll")
    s = replay.summary
    assert s["column"] == "roll" and s["ticks"] == replay.t_s.size
    assert list(s["conditions"]) == ["raw", "lpf", "adaptive"]  # raw added as the baseline
    for c in s["conditions"].values():
        assert all(math.isfinite(v) for v in c.values())
        assert 0.0 <= c["jse"] <= 1.0 and 0.0 <= c["changed_fraction"] <= 1.0
        assert c["max_deviation"] >= c["rms_deviation"] >= 0.0
    # raw is the nearest dense primitive: within half a grid step (0.01) of the input
    assert s["conditions"]["raw"]["max_deviation"] <= 0.01 + 1e-9
    assert "adaptive" in replay.belief


def test_cli_reads_the_daemons_gzip_flight_log(tmp_path, capsys):
    log = tmp_path / "flight-0001.csv.gz"
    _flight_log_gz(log)
    cols = read_stick_log(log)
    assert {"t_s", "stick_speed", "stick_yaw", "stick_climb"} <= set(cols)
    assert "mode" not in cols  # a non-numeric column is skipped
    assert cols["t_s"].size == 200 and cols["t_s"][-1] < 4.0  # the torn last block is left out
    code = main(["replay", str(log), "--json", "--conditions", "raw,lpf", "--plot", str(tmp_path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["column"] == "stick_yaw"
    assert set(summary["conditions"]) == {"raw", "lpf"}
    assert (tmp_path / "replay_flight-0001.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_sweeps_and_aggregates_several_logs(tmp_path, capsys):
    logs = []
    for i, seconds in enumerate((5.0, 7.0)):
        logs.append(tmp_path / f"pilot{i}.csv")
        _pilot_csv(logs[-1], seconds=seconds)
    code = main(
        ["replay", *map(str, logs), "--column", "roll", "--conditions", "raw,lpf,alpha_beta"]
        + ["--column-for", "pilot1*=pitch", "--sweep", "--json"]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert [s["column"] for s in summary["logs"]] == ["roll", "pitch"]
    families = summary["logs"][0]["sweeps"]
    assert set(families) == {"lpf", "one_euro", "alpha_beta"} and len(families["alpha_beta"]) == 20
    agg = summary["aggregate"]
    assert agg["logs"] == 2 and set(agg["conditions"]) == {"raw", "lpf", "alpha_beta"}
    for name, c in agg["conditions"].items():
        per_log = [s["conditions"][name]["jse"] for s in summary["logs"]]
        assert c["mean_jse"] == pytest.approx(np.mean(per_log))
        assert 0 <= c["jse_below_raw"] <= 2
        # the verdict is exactly the sweep points that are better on both axes
        expected = [
            p
            for p in agg["sweeps"]
            if p["mean_jse"] < c["mean_jse"] and p["mean_rms_deviation"] < c["mean_rms_deviation"]
        ]
        assert c["dominated_by"] == expected
    assert agg["conditions"]["raw"]["jse_below_raw"] == 0
    assert "mean over 2 logs" in err
    assert main(["replay", str(logs[0]), "--column-for", "nocolumn"]) == 2
    assert "GLOB=COLUMN" in capsys.readouterr().err


def test_cli_rejects_a_missing_column(tmp_path, capsys):
    log = tmp_path / "pilot.csv"
    _pilot_csv(log)
    assert main(["replay", str(log), "--column", "rudder", "--conditions", "raw"]) == 2
    assert "rudder" in capsys.readouterr().err
    with pytest.raises(ValueError, match="t_s"):
        bad = tmp_path / "bad.csv"
        bad.write_text("time,yaw\n0,0\n1,0\n")
        read_stick_log(bad)


def _state_csv(path, seconds: float = 6.0, hz: float = 25.0) -> None:
    """A pilot log's sibling vehicle-state file: flying north-east at 1 m/s, turning slowly."""
    t = 100.0 + np.arange(0.0, seconds, 1.0 / hz)
    lines = ["t_s,roll_deg,pitch_deg,yaw_deg,p_rads,q_rads,r_rads,vn_ms,ve_ms,vd_ms,alt_m"]
    for a in t:
        yaw_deg = (170.0 + 10.0 * (a - 100.0) + 180.0) % 360.0 - 180.0  # wraps through 180
        lines.append(f"{a:.4f},1.0,-2.0,{yaw_deg:.3f},0.01,0.02,0.1745,0.6,0.8,0.0,3.0")
    path.write_text("\n".join(lines) + "\n")


def test_replay_reads_a_pilot_logs_state_file_as_the_engines_context(tmp_path):
    from sim.replay import read_context, read_stick_log, state_file_for

    log = tmp_path / "pilot.csv"
    _pilot_csv(log)
    assert state_file_for(log) == tmp_path / "pilot__state.csv"
    grid = np.arange(100.0, 105.0, 0.02)
    assert read_context(log, read_stick_log(log), grid) is None  # no state file: no context
    _state_csv(tmp_path / "pilot__state.csv")
    ctx = read_context(log, read_stick_log(log), grid)
    assert len(ctx) == grid.size
    last = ctx[-1]
    # north/east integrated from the velocity, down from the altitude
    assert last.pos_ned_m[0] == pytest.approx(0.6 * (grid[-1] - grid[0]), rel=1e-6)
    assert last.pos_ned_m[1] == pytest.approx(0.8 * (grid[-1] - grid[0]), rel=1e-6)
    assert last.pos_ned_m[2] == pytest.approx(-3.0)
    assert last.body_rates_rad_s == pytest.approx((0.01, 0.02, 0.1745))
    yaw = np.unwrap([c.yaw_rad for c in ctx])  # the wrap through 180 degrees interpolates right
    np.testing.assert_allclose(np.diff(yaw), math.radians(10.0) * 0.02, atol=1e-6)
    assert all(-math.pi <= c.yaw_rad <= math.pi for c in ctx)
    replay = replay_log(log, resolve_conditions(["adaptive"]), EngineConfig(), column="roll")
    assert replay.summary["context"] is True
    off = replay_log(
        log, resolve_conditions(["adaptive"]), EngineConfig(), column="roll", use_context=False
    )
    assert off.summary["context"] is False


def test_replay_reads_the_flight_logs_vehicle_columns_as_the_context(tmp_path):
    from sim.replay import read_context

    t = np.arange(0.0, 2.0, 0.02)
    columns = {
        "t_s": t,
        "stick_yaw": np.zeros(t.size),
        "veh_n_m": 2.0 * t,
        "veh_e_m": -t,
        "veh_d_m": np.full(t.size, -2.0),
        "veh_vn_m_s": np.full(t.size, 2.0),
        "veh_ve_m_s": np.full(t.size, -1.0),
        "veh_vd_m_s": np.zeros(t.size),
        "veh_yaw_rad": np.full(t.size, 0.5),
        "veh_r_rad_s": np.full(t.size, 0.25),
    }
    ctx = read_context(tmp_path / "flight.csv.gz", columns, t)
    assert ctx[50].pos_ned_m == pytest.approx((2.0 * t[50], -t[50], -2.0))
    assert ctx[50].vel_ned_m_s == (2.0, -1.0, 0.0) and ctx[50].yaw_rad == 0.5
    assert ctx[50].body_rates_rad_s == (0.0, 0.0, 0.25)  # the rates absent from old logs read 0
