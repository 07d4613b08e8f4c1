"""First-run messages (daemon/firstrun.py): a stick that is not there (with what SDL does see,
on an SDL virtual joystick), a stick never centred, a link on which nothing answers (named
port, what to check; `teleopd run` as a process), a vehicle that will not arm (the mock
autopilot's own STATUSTEXT reason, both flavours, real MAVSDK)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.firstrun import (
    arm_or_explain,
    link_failure_message,
    never_centred_message,
    new_texts,
    no_joystick_message,
)
from daemon.joystick import JoystickReader, describe_joysticks
from lab.flight import not_ready_reason
from tests.support.mock_autopilot import connected_link, running_mock
from tests.support.virtual_joystick import VirtualJoystick
from vehicle.link import VehicleError

REPO = Path(__file__).resolve().parents[2]


def test_no_joystick_lists_what_sdl_sees():
    cfg = load_config(SIM_CONFIG_PATH)
    assert "SDL sees no joystick at all" in no_joystick_message(0, [])
    with VirtualJoystick(name="a pad that is not the one"):
        wanted = dataclasses.replace(cfg.joystick, device="the configured stick")
        reader = JoystickReader(wanted)
        assert not reader.connected
        message = no_joystick_message(wanted.device, describe_joysticks())
        reader.close()
    assert "'the configured stick'" in message and "'a pad that is not the one'" in message
    assert "joystick.device" in message


def test_a_stick_never_centred_is_named_with_its_axes():
    cfg = load_config(SIM_CONFIG_PATH)
    with VirtualJoystick(naxes=4, attach=False) as stick:
        stick.attach(axes=[0.0, 0.0, 0.0, -0.7])  # the speed stick held forward from the start
        reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
        sample = reader.poll(0.0)
        reader.close()
    assert sample.connected and not sample.usable
    message = never_centred_message(sample.stick, cfg.control.centre_tolerance)
    assert "never centred" in message and f"speed {sample.stick[0]:+.2f}" in message
    assert sample.stick[0] > 0.6 and "yaw" not in message.split("now ")[1].split(")")[0]
    row = {
        "stick_connected": True,
        "stick_usable": False,
        "stick_speed": sample.stick[0],
        "stick_yaw": sample.stick[1],
        "stick_climb": sample.stick[2],
        "armed": True,
    }
    assert not_ready_reason(cfg, row, link=None) == message


def test_link_messages_name_the_port_and_what_to_check(tmp_path):
    missing = link_failure_message("serial:///dev/ttyNOPE0:921600", "cannot open", 30.0)
    assert "serial port /dev/ttyNOPE0 does not exist" in missing
    port = tmp_path / "ttyFAKE"
    port.write_bytes(b"")
    silent = link_failure_message(f"serial://{port}:57600", "no autopilot on ...", 30.0)
    assert f"serial port {port} at 57600 baud" in silent and "SERIALn_BAUD" in silent
    udp = link_failure_message("udpin://0.0.0.0:14540", "no autopilot on udpin://...", 10.0)
    assert "UDP 0.0.0.0:14540 within 10 s" in udp and "(no autopilot" not in udp


def test_run_against_a_missing_serial_port_says_which_port(tmp_path):
    cfg = yaml.safe_load((REPO / "configs" / "px4-x500.yaml").read_text())
    cfg["link"]["url"] = "serial:///dev/ttyTELEOPDTEST9:921600"
    cfg["log"]["dir"] = str(tmp_path / "logs")
    cfg["joystick"].pop("calibration_file")
    path = tmp_path / "teleopd.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "run", "--config", str(path)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 1
    assert "serial port /dev/ttyTELEOPDTEST9 does not exist" in proc.stderr


def test_new_texts_survive_the_links_bounded_list():
    assert new_texts(["a", "b"], ["a", "b", "c"]) == ["c"]
    assert new_texts(["a", "b", "c"], ["b", "c", "d", "e"]) == ["d", "e"]
    assert new_texts([], ["x"]) == ["x"]
    assert new_texts(["a"], ["a"]) == []


@pytest.mark.integration
@pytest.mark.parametrize(
    ("autopilot", "reason"),
    [("px4", "Arming denied: Resolve system health failures"), ("ardupilot", "Need Position")],
)
async def test_a_refused_arming_passes_the_autopilots_reason_through(autopilot, reason):
    with running_mock(autopilot, ekf_ready_s=120.0) as mock:
        async with connected_link(mock, healthy=False) as link:
            with pytest.raises(VehicleError) as refused:
                await arm_or_explain(link)
    assert refused.value.reason.startswith("the vehicle will not arm")
    assert reason in refused.value.reason
