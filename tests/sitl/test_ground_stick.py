"""The stick at the ground station against the real autopilots of ../shared/sitl (the `sitl` tier).

A simulated ground station (system 255, component 190, as QGroundControl) sends the simulated
pilot's stick as MANUAL_CONTROL to the autopilot's ground-station link; `teleopd sim` on the
companion link flies the lemniscate from what the autopilot forwards:

- PX4 v1.16 SITL instance N: ground-station UDP port 18570+N, companion link udpin 14540+N
  (system N+1); PX4 forwards the ground station's messages once the companion has sent its
  heartbeat (MAVSDK sends one from the start).
- ArduCopter SITL instance N: the ground station on serial 0 (TCP 5760+10N, which must have a
  client before the autopilot boots), the companion on serial 1 (TCP 5762+10N); ArduPilot's
  MAVLink routing forwards MANUAL_CONTROL addressed to the vehicle or broadcast to the other
  links (measured: every message arrived, fields intact).

Runs only when the `sitl` marker is selected (``-m sitl``) and the SITL folder is there
(``TELEOPD_SITL_DIR``, or ``../shared/sitl`` beside the repository); the instance numbers come
from ``TELEOPD_SITL_INSTANCE`` (default 6). ``bench.sitl.SitlAutopilot`` starts and stops the
autopilot without its watcher: the simulated ground station holds the ports the watcher takes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from bench.sitl import SitlAutopilot, SitlUnavailable

pytestmark = pytest.mark.sitl

REPO = Path(__file__).resolve().parents[2]
FLIGHT_S = 10


@pytest.fixture
def sitl(request):
    """Start ``start-sitl KIND INSTANCE`` (request.param = kind) without ``bench.sitl``'s
    watcher, whose ports the ground station here holds; yields the instance number."""
    expr = request.config.option.markexpr or ""
    if "sitl" not in expr or "not sitl" in expr:
        pytest.skip("sitl tier: select it with -m sitl")
    kind, instance = request.param, int(os.environ.get("TELEOPD_SITL_INSTANCE", "6"))
    try:
        ap = SitlAutopilot(kind, instance, watch=False).start()
    except SitlUnavailable as exc:  # no folder, or not this machine (start-sitl exit status 3)
        pytest.skip(str(exc))
    try:
        ap.wait_ready(60.0)  # PX4: ready about 5 s after start; ArduCopter boots on its client
        yield instance
    finally:
        ap.stop()


def fly(tmp_path: Path, *argv: str) -> dict:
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
            "wifi",
            "--duration",
            str(FLIGHT_S),
            "--json",
            "--quiet",
            *argv,
        ],
        capture_output=True,
        text=True,
        timeout=400,
        env=env,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def assert_flown_from_the_ground_stick(out: dict) -> None:
    ground = out["ground_stick"]
    assert ground["accepted"] > 0.8 * FLIGHT_S * 25 and ground["dropped_total"] == 0, ground
    assert ground["input_loss_exits"] == 0, ground
    # the stream flowed through the flight: its rate keeper skips the slots of a loop that fell
    # behind, and this tier runs two autopilots at once (on a busy CI box: 438 of 500 sent)
    assert out["setpoints_sent"] >= 0.7 * FLIGHT_S * 50, out
    assert 0.0 < out["path_rms_m"] < 3.0, out


@pytest.mark.parametrize("sitl", ["px4"], indirect=True)
def test_px4_forwards_the_ground_stick_and_teleopd_flies_from_it(sitl, tmp_path):
    n = sitl
    # the companion speaks as the vehicle's system (N + 1): PX4 forwards MANUAL_CONTROL addressed
    # to the vehicle only onto a link where it heard that system id (measured: with MAVSDK's
    # default system 1 against instance 6, system 7, not one message arrived; broadcast ones did)
    config = tmp_path / "sim.yaml"
    data = yaml.safe_load((REPO / "configs" / "sim.yaml").read_text())
    data.setdefault("link", {})["system_id"] = n + 1
    config.write_text(yaml.safe_dump(data))
    out = fly(
        tmp_path,
        "--config",
        str(config),
        "--autopilot",
        "px4",
        "--external",
        f"udpin://127.0.0.1:{14540 + n}",
        "--gcs-url",
        f"udp://127.0.0.1:{18570 + n}",
    )
    assert_flown_from_the_ground_stick(out)


def ignore_mavlink_overrides(port: int, result: dict) -> None:
    """As the README's field section says: RC_OPTIONS bit 1 (ignore MAVLink overrides), so that
    ArduCopter does not fly the ground station's MANUAL_CONTROL as RC (its centred throttle
    refused arming: 'Arm: Throttle too high'); set on serial 2 as soon as the autopilot boots."""
    from pymavlink import mavutil

    end = time.monotonic() + 90
    while time.monotonic() < end:
        try:
            conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=254)
            break
        except OSError:
            time.sleep(0.5)
    else:
        return
    try:
        if conn.wait_heartbeat(timeout=60) is None:
            return
        for _ in range(10):
            conn.mav.param_set_send(1, 1, b"RC_OPTIONS", 2, mavutil.mavlink.MAV_PARAM_TYPE_INT32)
            msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
            if msg is not None and msg.param_id == "RC_OPTIONS":
                result["RC_OPTIONS"] = int(msg.param_value)
                if result["RC_OPTIONS"] & 2:
                    return
    finally:
        conn.close()


@pytest.mark.parametrize("sitl", ["ardupilot"], indirect=True)
def test_arducopter_routes_the_ground_stick_and_teleopd_flies_from_it(sitl, tmp_path):
    import threading

    n = sitl
    param: dict = {}
    setter = threading.Thread(
        target=ignore_mavlink_overrides, args=(5763 + 10 * n, param), daemon=True
    )
    setter.start()
    out = fly(
        tmp_path,
        "--autopilot",
        "ardupilot",
        "--external",
        f"tcpout://127.0.0.1:{5762 + 10 * n}",
        "--gcs-url",
        f"tcp://127.0.0.1:{5760 + 10 * n}",
    )
    assert_flown_from_the_ground_stick(out)
    setter.join(timeout=5)
    assert param.get("RC_OPTIONS", 0) & 2  # and still routed to the companion (above)
