"""A field config cannot carry the lab's fault hooks: `teleopd run` and `teleopd check-config`
refuse a ``faults:`` section with exit 2 and one line naming the key, before anything connects
(the lab hands faults to the service as an object: ``lab.faultplan``)."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from daemon.config import SIM_CONFIG_PATH, ConfigError, config_from_mapping

REPO = Path(__file__).resolve().parents[2]


def _config_with_faults(tmp_path: Path, port: int) -> Path:
    """The sim config, its link pointed at ``port`` (where the test listens), plus a faults:
    section."""
    data = yaml.safe_load(SIM_CONFIG_PATH.read_text())
    data["link"]["url"] = f"udpout://127.0.0.1:{port}"
    data["log"]["dir"] = str(tmp_path / "logs")
    data["faults"] = {"loop_stall_at_tick": 10, "loop_stall_ms": 500.0}
    path = tmp_path / "field.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("command", ["run", "check-config"])
def test_a_faults_section_exits_2_with_one_line_before_anything_connects(command, tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as autopilot:
        autopilot.bind(("127.0.0.1", 0))  # where the daemon's MAVLink would arrive
        autopilot.settimeout(1.0)
        path = _config_with_faults(tmp_path, autopilot.getsockname()[1])
        argv = ["run", "--config", str(path)] if command == "run" else ["check-config", str(path)]
        proc = subprocess.run(
            [sys.executable, "-m", "daemon.cli", *argv],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
        with pytest.raises(TimeoutError):  # not one datagram: the link never connected
            autopilot.recv(4096)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "config key faults" in lines[0] and "lab-only hook" in lines[0]
    assert proc.stdout == ""
    assert not (tmp_path / "logs").exists()  # no flight log was opened


def test_the_config_loader_names_the_section_as_lab_only():
    data = yaml.safe_load(SIM_CONFIG_PATH.read_text())
    data["faults"] = {}  # even an empty one: the key itself is refused
    with pytest.raises(ConfigError, match=r"^config key faults: a lab-only hook"):
        config_from_mapping(data)
