"""Least privilege: exposure score, what the sandbox still allows, file modes, no secrets.

``systemd-analyze security --offline=yes`` must rate ``systemd/teleopd.service`` at most 2.0
("OK") where the binary exists, while the unit still lets the daemon read joysticks (input
devices, netlink hot-plug) and talk UDP/TCP to the autopilot. Flight logs are created
0750/0640 whatever the umask; the shipped configs and the fault corpus hold no secrets.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from daemon.config import build_section
from daemon.flightlog import FlightLog

pytestmark = pytest.mark.faults

REPO = Path(__file__).resolve().parents[2]
UNIT = REPO / "systemd" / "teleopd.service"
ANALYZE = shutil.which("systemd-analyze")


def directives(path: Path) -> dict[str, list[str]]:
    """Every ``Key=value`` of a unit file, repeated keys kept in order (comments skipped)."""
    out: dict[str, list[str]] = {}
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith(("#", ";", "[")) or "=" not in line:
            continue
        key, _, value = line.partition("=")
        out.setdefault(key.strip(), []).append(value.strip())
    return out


@pytest.mark.skipif(ANALYZE is None, reason="systemd-analyze is not installed here")
def test_exposure_score_is_ok() -> None:
    """The overall exposure level printed by systemd-analyze is at most 2.0."""
    run = subprocess.run(
        [ANALYZE, "security", "--offline=yes", str(UNIT)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    text = run.stdout + run.stderr
    match = re.search(r"Overall exposure level for \S+: (\d+(?:\.\d+)?)", text)
    assert match, text[-2000:]
    assert float(match.group(1)) <= 2.0, text[-2000:]


def test_sandbox_still_allows_joysticks_and_the_autopilot_link() -> None:
    """Hardening that would break the daemon in the field is absent; the needed holes are there."""
    d = directives(UNIT)
    families = " ".join(d.get("RestrictAddressFamilies", [])).split()
    assert {"AF_INET", "AF_UNIX", "AF_NETLINK"} <= set(
        families
    )  # UDP/TCP, sd_notify, udev hot-plug
    assert not any(f.startswith("~") for f in families)
    assert "char-input rw" in d.get("DeviceAllow", [])
    assert "input" in " ".join(d.get("SupplementaryGroups", [])).split()
    assert d.get("PrivateNetwork", ["no"])[-1] == "no"
    assert "localhost" in " ".join(d.get("IPAddressAllow", []))
    assert d["Type"] == ["notify"] and d.get("WatchdogSec")
    assert d.get("NoNewPrivileges") == ["yes"] and d.get("ProtectSystem") == ["strict"]
    assert d.get("User", ["root"])[-1] != "root"
    assert d.get("UMask", ["0022"])[-1] in ("0027", "0077")


def test_flight_log_modes_are_0750_and_0640_whatever_the_umask(tmp_path: Path) -> None:
    """Directory 0750, files 0640, even when the process umask would allow world access."""
    cfg = build_section("log", {"dir": str(tmp_path / "a" / "logs"), "flush_every_ticks": 1})
    old = os.umask(0)
    try:
        log = FlightLog(cfg, stamp="modes")
        log.append({"t_s": 0.0, "tick": 0})
        log.close()
    finally:
        os.umask(old)
    assert (tmp_path / "a" / "logs").stat().st_mode & 0o777 == 0o750
    files = list((tmp_path / "a" / "logs").glob("flight-*.csv.gz"))
    assert files and all(p.stat().st_mode & 0o777 == 0o640 for p in files)


SECRET = re.compile(
    r"(?i)(password|passwd|secret|token|api[_-]?key|private[_-]?key|signing[_-]?key|credential)"
    r"|-----BEGIN [A-Z ]*PRIVATE KEY-----|AKIA[0-9A-Z]{16}"
)


def test_configs_and_unit_hold_no_secrets() -> None:
    """No secret-looking keys or values in the shipped configs, the fault corpus or the unit."""
    paths = sorted((REPO / "configs").glob("*.yaml")) + sorted(
        (REPO / "tests/faults/configs").glob("*.yaml")
    )
    paths += [UNIT]
    assert len(paths) > 30
    hits = []
    for path in paths:
        text = path.read_bytes().decode("utf-8", errors="replace")
        for line_no, line in enumerate(text.splitlines(), 1):
            if SECRET.search(line):
                hits.append(f"{path.relative_to(REPO)}:{line_no}: {line.strip()[:80]}")
    assert hits == []
