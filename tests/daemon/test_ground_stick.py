"""The ground stick as a stick source: fresh, stale and lost by age; centred-before-counts and the
held engage bit, also after a loss; other senders and malformed messages dropped and counted."""

from __future__ import annotations

import pytest

from daemon.config import build_section
from daemon.ground_stick import GroundStickReader
from vehicle.manual_control import AXIS_INVALID, encode_fields, qgc_axes


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def fields(speed=0.0, yaw=0.0, climb=0.0, buttons=0, target=1) -> dict:
    return encode_fields(*qgc_axes(speed, yaw, climb), buttons=buttons, target_system=target)


def reader(clock: Clock, **joystick) -> GroundStickReader:
    cfg = build_section("joystick", {"source": "mavlink", "engage_button": 3, **joystick})
    return GroundStickReader(cfg, 0.05, vehicle_system_id=1, autopilot="px4", clock=clock)


def send(r: GroundStickReader, clock: Clock, sysid=255, compid=190, **kw) -> bool:
    return r.offer(sysid, compid, fields(**kw), clock.t)


def test_nothing_received_is_no_stick_and_a_centred_stick_then_counts() -> None:
    clock = Clock()
    r = reader(clock)
    s = r.poll(0.0)
    assert not s.connected and not s.usable and s.stick == (0.0, 0.0, 0.0)
    send(r, clock, speed=0.6)  # deflected first: present, not yet usable
    s = r.poll(0.02)
    assert s.connected and not s.usable and "plugged" in s.events
    assert s.stick[0] == pytest.approx(0.6 * 1 - 0.0, abs=0.06)  # deadzone 0.05 rescales
    send(r, clock)
    assert r.poll(0.04).usable
    send(r, clock, speed=0.6)
    assert r.poll(0.06).usable  # once seen centred, a deflection still counts


def test_stale_flies_the_last_value_with_buttons_released_and_lost_is_hover_input_loss() -> None:
    clock = Clock()
    r = reader(clock)
    send(r, clock)
    r.poll(0.0)
    send(r, clock, yaw=0.5, buttons=1 << 3)
    last = r.poll(0.02)
    clock.t += 0.25  # exactly the stale age: still fresh
    assert r.poll(0.27).stick == last.stick and r.counters.stale_ticks == 0
    clock.t += 0.02
    stale = r.poll(0.29)
    assert stale.connected and stale.stick == last.stick and "gcs_stick_stale" in stale.events
    assert r.counters.stale_ticks == 1 and r.counters.stale_episodes == 1
    clock.t += 0.23  # age 0.50: not yet lost
    assert r.poll(0.52).connected
    clock.t += 0.02  # age 0.52 > mavlink_lost_s: lost at this tick
    lost = r.poll(0.54)
    assert not lost.connected and lost.stick == (0.0, 0.0, 0.0) and "unplugged" in lost.events
    assert r.counters.lost_episodes == 1
    # back, deflected: present but not usable until centred again
    send(r, clock, yaw=0.5)
    back = r.poll(0.56)
    assert back.connected and not back.usable and "plugged" in back.events
    send(r, clock)
    assert r.poll(0.58).usable


def test_engage_needs_the_bit_held_for_engage_hold_s_on_a_usable_stick() -> None:
    clock = Clock()
    r = reader(clock)
    events = []
    for i in range(40):  # 25 Hz messages, 50 Hz polls, engage bit held from the start
        if i % 2 == 0:
            send(r, clock, buttons=1 << 3)
        events.append(r.poll(i * 0.02).events)
        clock.t += 0.02
    fired = [i for i, e in enumerate(events) if "engage" in e]
    assert fired == [25]  # 0.5 s after the press (usable from the first, centred message)
    # a stale gap releases the button: the hold starts again after it
    clock.t += 0.3
    assert "engage" not in r.poll(1.0).events


def test_engage_held_on_a_never_centred_stick_does_nothing() -> None:
    clock = Clock()
    r = reader(clock)
    for i in range(60):
        send(r, clock, speed=0.9, buttons=1 << 3)
        assert "engage" not in r.poll(i * 0.02).events
        clock.t += 0.02


def test_other_senders_targets_and_malformed_messages_are_dropped_and_counted() -> None:
    clock = Clock()
    r = reader(clock)
    assert send(r, clock)
    r.poll(0.0)
    assert not send(r, clock, sysid=254, speed=1.0)  # a second ground station
    assert not send(r, clock, compid=191, speed=1.0)  # another component of 255
    assert not send(r, clock, target=7, speed=1.0)  # for another vehicle
    assert not r.offer(255, 190, {**fields(), "x": 4000}, clock.t)
    assert not r.offer(255, 190, None, clock.t)
    assert r.poll(0.02).stick == (0.0, 0.0, 0.0)
    assert r.counters.dropped == {
        "foreign_sender 254/190": 1,
        "foreign_sender 255/191": 1,
        "other_target 255/190": 1,
        "malformed 255/190": 2,
    }
    assert send(r, clock, target=0)  # broadcast counts
    invalid = {**fields(), "x": AXIS_INVALID, "r": 500}
    assert r.offer(255, 190, invalid, clock.t)
    assert r.poll(0.04).stick == (0.0, pytest.approx(0.5 * 0 + (0.5 - 0.05) / 0.95), 0.0)
    assert r.counters.invalid_axis_messages == 1 and r.counters.accepted == 3


def test_a_message_reordered_behind_a_newer_one_does_not_replace_it() -> None:
    clock = Clock()
    r = reader(clock)
    r.offer(255, 190, fields(yaw=0.8), clock.t)
    r.offer(255, 190, fields(yaw=0.1), clock.t - 0.01)  # arrival stamped earlier
    assert r.poll(0.0).stick[1] > 0.7


def test_the_config_refuses_a_loss_threshold_not_above_the_stale_age() -> None:
    from daemon.config import ConfigError, config_from_mapping, default_mapping

    data = default_mapping()
    data.update(engine={}, setpoints={}, link={})
    data["joystick"].update(source="mavlink", mavlink_stale_s=0.5, mavlink_lost_s=0.5)
    with pytest.raises(ConfigError, match="joystick.mavlink_lost_s"):
        config_from_mapping(data)
    data["joystick"].update(source="radio")
    with pytest.raises(ConfigError, match="joystick.source"):
        config_from_mapping(data)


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
