"""The lab's simulated ground station (``lab.simgcs``): a real local stick as the hand behind it,
and `teleopd sim --gcs-url` checked before anything flies."""

from __future__ import annotations

import pytest

from daemon.config import build_section
from daemon.ground_stick import GroundStickReader
from tests.daemon.test_ground_stick import Clock, fields


def test_a_real_local_stick_is_sent_as_qgc_would_unshaped_with_its_buttons_as_bits():
    """`teleopd sim --stick mavlink --joystick`: the hand behind the simulated ground station is
    an SDL stick (virtual here), calibrated and inverted as configured, no deadzone or expo (the
    daemon's reader applies those once), its buttons as MANUAL_CONTROL bits."""
    from lab.simgcs import UsbHand
    from tests.support.virtual_joystick import VirtualJoystick
    from vehicle.manual_control import parse_manual_control

    with VirtualJoystick(naxes=4, nbuttons=4, name="teleopd gcs stick") as pad:
        cfg = build_section(
            "joystick", {"source": "mavlink", "device": "teleopd gcs stick", "mapping": "raw"}
        )
        hand = UsbHand(cfg)
        assert hand.connected
        pad.set_axis(3, -0.5)  # SDL forward is negative: speed +0.5 after the configured invert
        pad.set_axis(0, 0.04)  # inside the deadzone: still sent (the reader applies it)
        pad.set_button(0, True)
        pad.set_button(2, True)
        stick, buttons = hand(0.0)
        assert stick[0] == pytest.approx(0.5, abs=2e-3) and stick[1] == pytest.approx(
            0.04, abs=2e-3
        )
        assert buttons == 0b101
        clock = Clock()
        reader = GroundStickReader(cfg, 0.05, 1, "px4", clock=clock)
        reader.offer(255, 190, fields(*stick, buttons=buttons), clock.t)
        flown = reader.poll(0.0).stick
        assert flown[0] == pytest.approx((0.5 - 0.05) / 0.95, abs=3e-3) and flown[1] == 0.0
        assert parse_manual_control(255, 190, fields(*stick, buttons=buttons)).pressed(2)


def test_a_bad_ground_station_url_is_a_usage_error_naming_the_forms():
    from daemon.config import ConfigError
    from lab.flight import resolve_config
    from lab.simgcs import parse_ground_url
    from tests.lab.test_sim_command import sim_args

    assert parse_ground_url(18576) == ("udp://127.0.0.1:18576", "udp", ("127.0.0.1", 18576))
    assert parse_ground_url("tcp://127.0.0.1:5820")[1] == "tcp"
    with pytest.raises(ConfigError, match="--gcs-url: ground-station URL 'serial:/dev/x'"):
        resolve_config(sim_args("--stick", "mavlink", "--gcs-url", "serial:/dev/x"))
