"""The joystick reader on the real pygame path, driven by an SDL virtual joystick."""

from __future__ import annotations

import dataclasses
import json

import pytest

from daemon.config import build_section
from daemon.joystick import JoystickReader, describe_joysticks
from tests.support.virtual_joystick import VirtualJoystick


def _joystick_cfg(**overrides):
    return build_section("joystick", overrides)


@pytest.fixture
def stick():
    with VirtualJoystick(naxes=4, nbuttons=4, name="teleopd test stick") as s:
        yield s


def test_axes_map_invert_and_deadzone(stick):
    reader = JoystickReader(_joystick_cfg(), centre_tolerance=0.05)
    first = reader.poll(0.0)
    assert first.connected and first.usable and first.centred
    stick.set_axes(
        {3: -1.0, 0: 0.5, 1: 0.02}
    )  # right stick fully forward, yaw half right, climb in deadzone
    sample = reader.poll(0.02)
    speed, yaw, climb = sample.stick
    assert speed == pytest.approx(1.0, abs=1e-3)  # forward is negative in SDL; inverted to +1
    assert yaw == pytest.approx((0.5 - 0.05) / 0.95, abs=1e-3)  # PX4 deadzone rescale
    assert climb == 0.0
    assert not sample.centred


def test_expo_applies_px4_curve(stick):
    cfg = _joystick_cfg(yaw={"axis": 0, "invert": False, "deadzone": 0.0, "expo": 0.5})
    reader = JoystickReader(cfg)
    stick.set_axis(0, 0.5)
    assert reader.poll(0.0).stick[1] == pytest.approx(0.5 * 0.5 + 0.5 * 0.125, abs=1e-3)


def test_open_by_name_and_guid(stick):
    by_name = JoystickReader(_joystick_cfg(device="teleopd test stick"))
    assert by_name.connected
    guid = describe_joysticks()[0]["guid"]
    by_guid = JoystickReader(_joystick_cfg(device=str(guid).upper()))
    assert by_guid.connected
    missing = JoystickReader(_joystick_cfg(device="no such stick"))
    assert not missing.connected and not missing.poll(0.0).connected


def test_engage_needs_hold_assist_toggles_on_press(stick):
    reader = JoystickReader(_joystick_cfg())
    reader.poll(0.0)
    stick.set_button(0, True)
    assert "engage" not in reader.poll(0.1).events
    assert "engage" not in reader.poll(0.45).events
    assert "engage" in reader.poll(0.6).events
    assert "engage" not in reader.poll(0.8).events  # once per press
    stick.set_button(0, False)
    reader.poll(0.9)
    stick.set_button(1, True)
    assert "assist_toggle" in reader.poll(1.0).events
    assert "assist_toggle" not in reader.poll(1.02).events


def test_unplug_seen_at_next_poll_and_replug_needs_centre(stick):
    reader = JoystickReader(_joystick_cfg())
    assert reader.poll(0.0).usable
    stick.detach()
    gone = reader.poll(0.02)
    assert not gone.connected and "unplugged" in gone.events and gone.stick == (0.0, 0.0, 0.0)
    stick.attach(axes=[0.0, 0.0, 0.0, -0.8])  # replugged with the speed stick pushed
    back = reader.poll(0.04)
    assert back.connected and "plugged" in back.events and not back.usable
    stick.set_button(0, True)
    assert "engage" not in reader.poll(1.0).events  # not usable: buttons do not count
    stick.set_button(0, False)
    stick.set_axis(3, 0.0)
    assert reader.poll(1.1).usable


def test_gamecontroller_mapping_used_when_sdl_knows_the_stick():
    with VirtualJoystick(naxes=6, nbuttons=15, name="teleopd test pad", gamecontroller=True) as pad:
        reader = JoystickReader(_joystick_cfg(device="teleopd test pad", mapping="auto"))
        pad.set_axis(0, 0.6)
        assert reader.poll(0.0).stick[1] == pytest.approx((0.6 - 0.05) / 0.95, abs=2e-3)


def test_calibration_file_recentres(tmp_path, stick):
    cal = tmp_path / "cal.json"
    cal.write_text(
        json.dumps(
            {"name": "x", "guid": "y", "axes": {"0": {"min": -0.8, "centre": 0.1, "max": 0.9}}}
        )
    )
    cfg = dataclasses.replace(_joystick_cfg(), calibration_file=str(cal))
    reader = JoystickReader(cfg)
    stick.set_axis(0, 0.1)
    assert reader.poll(0.0).stick[1] == 0.0
    stick.set_axis(0, 0.9)
    assert reader.poll(0.1).stick[1] == pytest.approx(1.0, abs=1e-3)


def test_non_finite_raw_values_below_the_shaping_read_centred(stick):
    bad = {0: float("nan"), 3: float("inf")}
    reader = JoystickReader(_joystick_cfg(), raw_filter=lambda axis, value: bad.get(axis, value))
    stick.set_axis(1, -0.5)
    sample = reader.poll(0.0)
    assert sample.stick[0] == 0.0 and sample.stick[1] == 0.0 and "non_finite" in sample.events
    assert sample.stick[2] == pytest.approx((0.5 - 0.05) / 0.95, abs=1e-3)
