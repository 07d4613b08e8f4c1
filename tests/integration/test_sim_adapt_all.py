"""`teleopd sim --config configs/sim-adapt-all.yaml` flies the mock end to end with the engine
adapting all three axes: real daemon, real MAVSDK, the mock autopilot over loopback,
the simulated three-axis pilot on the climbing figure-eight. One short flight (2 s offboard)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from daemon.config import REPO_CONFIGS, load_config
from daemon.flightlog import read_flight_log

# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.integration, pytest.mark.slow, pytest.mark.load_tolerant]
REPO = Path(__file__).resolve().parents[2]


def _off_grid(values: np.ndarray, step: float) -> bool:
    """Whether any value lies off the grid of ``step`` (a library level is on it)."""
    return bool(np.any(np.abs(values / step - np.round(values / step)) > 1e-6))


def test_sim_with_adapt_all_flies_the_mock_and_selects_dense_speed_and_climb(tmp_path):
    shipped = REPO_CONFIGS / "sim-adapt-all.yaml"
    assert load_config(shipped).engine.adapt == "all"
    cfg = yaml.safe_load(shipped.read_text())
    cfg["log"]["dir"] = str(tmp_path / "logs")
    cfg["worker"]["mode"] = "thread"
    cfg["sim"]["takeoff_alt_m"] = 1.0
    config = tmp_path / "sim.yaml"
    config.write_text(yaml.safe_dump(cfg))
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "sim", "--config", str(config), "--duration", "2"]
        + ["--json", "--quiet"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["setpoints_sent"] >= 50  # 2 s of the 50 Hz offboard stream, less start-up
    assert np.isfinite(summary["path_rms_m"])
    (log,) = sorted((tmp_path / "logs").glob("flight-*.csv.gz"))
    _, rows = read_flight_log(log)
    offboard = [r for r in rows if r["state"].startswith("OFFBOARD")]
    assert len(offboard) >= 50
    sel = np.array([[float(r["sel_speed"]), float(r["sel_climb"])] for r in offboard])
    stick_climb = np.array([float(r["stick_climb"]) for r in offboard])
    # the pilot carries intent on climb, and the selection comes from the dense sets of speed
    # and climb (101 values), not from the 11 library levels (steps of 0.2) of adapt: yaw
    assert np.ptp(stick_climb) > 0.05
    assert _off_grid(sel[:, 0], 0.2) and _off_grid(sel[:, 1], 0.2)
