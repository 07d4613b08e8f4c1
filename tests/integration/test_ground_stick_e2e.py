"""`teleopd sim --stick mavlink` end to end, both mock flavours: the simulated pilot at a simulated
ground station, MANUAL_CONTROL through the radio model to the mock's ground-station port, the
mock forwarding it to the companion link, the real daemon (real MAVSDK) flying the lemniscate
from it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# their assertions (files, order, counts, what was flown) hold beside another test's load: they
# run on the general worker, off the real-time one's critical path (tests/conftest.py)
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]


@pytest.mark.parametrize("autopilot, radio", [("px4", "sik"), ("ardupilot", "wifi")])
def test_sim_flies_the_lemniscate_from_the_ground_stations_stick(autopilot, radio, tmp_path):
    env = {**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "daemon.cli",
            "sim",
            "--stick",
            "mavlink",
            "--radio",
            radio,
            "--autopilot",
            autopilot,
            "--duration",
            "8",
            "--json",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    ground = out["ground_stick"]
    assert ground["radio"] == radio
    # the stick reached the daemon only through the autopilot's forwarding, and all of it counted
    assert ground["accepted"] > 0.8 * 8 * 25 and ground["dropped_total"] == 0
    assert ground["input_loss_exits"] == 0
    # flown in offboard from it: every tick a setpoint, and the path followed
    assert out["setpoints_sent"] >= 0.9 * 8 * 50
    assert 0.0 < out["path_rms_m"] < 1.0
    assert out["speed_ratio"] is not None and 0.7 < out["speed_ratio"] < 1.3
