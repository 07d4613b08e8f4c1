"""The systemd unit: `systemd-analyze verify` accepts it and its security exposure is at most 1.4
(OK), with the runtime directory for the live status."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

UNIT = Path(__file__).resolve().parents[2] / "systemd" / "teleopd.service"
ANALYZE = shutil.which("systemd-analyze")
pytestmark = pytest.mark.skipif(ANALYZE is None, reason="systemd-analyze is not installed")


def _installed_copy(tmp_path: Path) -> Path:
    """The unit with ExecStart pointing at this checkout's teleopd (the install path does not exist
    here)."""
    teleopd = Path(sys.executable).with_name("teleopd")
    text = UNIT.read_text().replace("/opt/teleopd/.venv/bin/teleopd", str(teleopd))
    copy = tmp_path / "teleopd.service"
    copy.write_text(text)
    return copy


def test_unit_verifies(tmp_path):
    proc = subprocess.run(
        [ANALYZE, "verify", str(_installed_copy(tmp_path))],
        capture_output=True,
        text=True,
        timeout=60,
    )
    problems = [line for line in proc.stderr.splitlines() if "teleopd.service" in line]
    assert proc.returncode == 0 and not problems, proc.stderr


def test_unit_security_exposure_is_ok(tmp_path):
    proc = subprocess.run(
        [ANALYZE, "security", "--offline=yes", str(_installed_copy(tmp_path))],
        capture_output=True,
        text=True,
        timeout=60,
    )
    match = re.search(
        r"Overall exposure level for teleopd.service: ([0-9.]+)", proc.stdout + proc.stderr
    )
    assert match, proc.stdout + proc.stderr
    assert float(match.group(1)) <= 1.4


def test_unit_keeps_what_the_daemon_needs():
    text = UNIT.read_text()
    for needed in (
        "Type=notify",
        "WatchdogSec=",
        "Restart=on-failure",
        "User=teleopd",
        "DeviceAllow=char-input rw",
        "AF_INET",
        "AF_UNIX",
        "ProtectSystem=strict",
        "NoNewPrivileges=yes",
        "PrivateTmp=yes",
        "RuntimeDirectory=teleopd",
        "RuntimeDirectoryMode=0750",
        "CPUQuota=50%",  # the budget the README explains; a short period: short waits
        "CPUQuotaPeriodSec=10ms",
    ):
        assert needed in text
