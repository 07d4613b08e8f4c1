"""How the SITL tier finds, starts and stops the autopilots (bench.sitl), with stand-in
``start-sitl`` scripts in a temporary folder: no real autopilot, so this runs in ``make test``
(no ``sitl`` marker). The real ones are flown in test_real_autopilots.py."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from bench.sitl import (
    SITL_DIR_ENV,
    SitlAutopilot,
    SitlError,
    SitlUnavailable,
    booted,
    find_sitl_dir,
    ports,
    process_group_alive,
)
from tests.sitl.conftest import INSTANCE_BASE_ENV, instance_number


def stand_in(tmp_path: Path, body: str) -> Path:
    folder = tmp_path / "sitl"
    folder.mkdir()
    script = folder / "start-sitl"
    script.write_text("#!/bin/bash\n" + body + "\n")
    script.chmod(0o755)
    return folder


def test_the_folder_comes_from_the_environment_or_beside_the_repo(tmp_path):
    folder = stand_in(tmp_path, "exit 0")
    assert find_sitl_dir({SITL_DIR_ENV: str(folder)}) == folder.resolve()
    with pytest.raises(SitlUnavailable, match=rf"no start-sitl in \${SITL_DIR_ENV}="):
        find_sitl_dir({SITL_DIR_ENV: str(tmp_path / "nowhere")})


def test_ports_follow_the_instance_and_px4_speaks_as_system_n_plus_1():
    assert ports("px4", 2) == {
        "client_url": "udpin://127.0.0.1:14542",
        "watch": "udpout:127.0.0.1:18572",
        "system_id": 3,
    }
    assert ports("ardupilot", 1)["client_url"] == "tcpout://127.0.0.1:5772"
    assert ports("ardupilot", 1)["system_id"] == 1
    with pytest.raises(ValueError, match="expected one of px4, ardupilot"):
        ports("inav", 0)


def test_instance_is_the_base_plus_the_worker_index():
    assert instance_number({}) == 0
    assert instance_number({INSTANCE_BASE_ENV: "2", "PYTEST_XDIST_WORKER": "gw1"}) == 3
    with pytest.raises(pytest.UsageError, match=f"{INSTANCE_BASE_ENV}='-1' is not allowed"):
        instance_number({INSTANCE_BASE_ENV: "-1"})


def test_exit_status_3_is_unavailable_with_its_message(tmp_path):
    folder = stand_in(tmp_path, 'echo "start-sitl: this machine is riscv64" >&2; exit 3')
    ap = SitlAutopilot("px4", 0, folder)
    with pytest.raises(SitlUnavailable, match="this machine is riscv64"):
        ap.start()
    ap.stop()
    assert not ap.tmp.exists()


def test_an_autopilot_that_will_not_start_is_an_error_naming_its_output(tmp_path):
    folder = stand_in(tmp_path, 'echo "px4: cannot bind 14580" >&2; exit 1')
    ap = SitlAutopilot("px4", 0, folder)
    with pytest.raises(SitlError, match="exited with status 1: px4: cannot bind 14580"):
        ap.start()
    ap.stop()


def test_one_that_starts_but_never_speaks_is_an_error_too(tmp_path):
    folder = stand_in(tmp_path, "sleep 30")
    ap = SitlAutopilot("px4", 0, folder).start()
    try:
        with pytest.raises(SitlError, match="sent no heartbeat on udpout:127.0.0.1:18570"):
            ap.wait_heartbeat(timeout_s=1.0)
    finally:
        ap.stop()


def test_stop_ends_the_whole_process_group_and_removes_the_temp_folder(tmp_path):
    """A script whose child ignores SIGTERM (as a hung autopilot would): stop() still leaves no
    process and no folder behind."""
    folder = stand_in(
        tmp_path, 'bash -c "trap \'\' TERM; sleep 60" & echo $! > "$TMPDIR/child"; wait'
    )
    ap = SitlAutopilot("ardupilot", 3, folder).start()
    deadline = time.monotonic() + 5.0
    while not (ap.tmp / "child").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    child = int((ap.tmp / "child").read_text())
    pgid = os.getpgid(ap.proc.pid)
    assert pgid == ap.proc.pid != os.getpgid(0)  # a group of its own
    ap.stop()
    deadline = time.monotonic() + 5.0  # (the SIGKILLed child is reaped by init, not by us)
    while process_group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not process_group_alive(pgid)
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)
    assert not ap.tmp.exists()


def test_booted_stops_every_autopilot_it_started_when_one_does_not_answer(tmp_path):
    """Two stand-ins that never speak (instance 97: ports nobody's real autopilot uses): the
    heartbeat wait fails, and neither process group nor temp folder is left behind."""
    started_file = tmp_path / "started"
    folder = stand_in(tmp_path, f'echo "$$ $TMPDIR" >> "{started_file}"; sleep 60')
    with pytest.raises(SitlError, match="sent no heartbeat"):
        with booted(["px4", "px4"], 97, folder, heartbeat_timeout_s=0.5):
            pytest.fail("the body ran although no autopilot answered")
    lines = started_file.read_text().splitlines()
    assert len(lines) == 2  # both were started before the wait
    groups = [int(line.split()[0]) for line in lines]
    deadline = time.monotonic() + 5.0
    while any(process_group_alive(g) for g in groups) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(process_group_alive(g) for g in groups)
    assert not any(Path(line.split(maxsplit=1)[1]).exists() for line in lines)
