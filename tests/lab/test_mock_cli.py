"""`teleopd mock-vehicle`: fault flags parsed and validated; the command runs and stops cleanly."""

from __future__ import annotations

import subprocess
import sys

import pytest

from lab.commands.mock_vehicle import parse_faults


def test_fault_flags_and_scheduled_events() -> None:
    flags, events = parse_faults(
        [
            "drop_to_vehicle=0.1",
            "latency_s=0.02",
            "refuse_offboard=1",
            "reboot_at=9",
            "freeze_at=5:3",
        ]
    )
    assert flags == {"drop_to_vehicle": 0.1, "latency_s": 0.02, "refuse_offboard": True}
    assert events == [(5.0, "freeze", 3.0), (9.0, "reboot", 0.0)]


@pytest.mark.parametrize("item", ["bogus=1", "drop_to_vehicle", "latency_s=fast", "freeze_at=x:1"])
def test_bad_fault_items_are_rejected(item) -> None:
    with pytest.raises(ValueError, match="--fault"):
        parse_faults([item])


def _teleopd(*args: str) -> subprocess.CompletedProcess:
    code = "import sys; from daemon.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=60, check=False
    )


def test_command_runs_with_a_scheduled_fault_and_exits_zero() -> None:
    done = _teleopd(
        "mock-vehicle",
        "--url",
        "udpin://127.0.0.1:0",
        "--duration",
        "1.5",
        "--status-s",
        "0.5",
        "--fault",
        "freeze_at=0.5:0.5",
    )
    assert done.returncode == 0, done.stderr
    assert "fault freeze at" in done.stderr and "mode=HOLD" in done.stderr


def test_bad_arguments_exit_2() -> None:
    assert _teleopd("mock-vehicle", "--fault", "bogus=1").returncode == 2
