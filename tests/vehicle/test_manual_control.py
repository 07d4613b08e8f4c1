"""MANUAL_CONTROL parsing and mapping against hand-built messages (pymavlink packs them as a
ground station would, MAVLink 1 and 2), in both autopilots' throttle conventions."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.manual_control import (
    AXIS_INVALID,
    GroundStation,
    MalformedManualControl,
    encode_fields,
    invalid_axes,
    parse_manual_control,
    qgc_axes,
    stick_axes,
    throttle_to_climb,
    z_range_for,
)


def wire_fields(mav2: bool = True, **values: int) -> dict:
    """A MANUAL_CONTROL packed and decoded by pymavlink, as MAVLink-direct's fields dict."""
    args = {"target": 1, "x": 0, "y": 0, "z": 500, "r": 0, "buttons": 0, "buttons2": 0}
    args.update(values)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    msg = mavlink.MAVLink_manual_control_message(
        args["target"],
        args["x"],
        args["y"],
        args["z"],
        args["r"],
        args["buttons"],
        args["buttons2"],
        0,
    )
    packed = msg.pack(mav)
    decoded = mavlink.MAVLink(None).parse_char(packed)
    fields = decoded.to_dict()
    fields.pop("mavpackettype")
    if not mav2:
        fields.pop("buttons2")  # a MAVLink 1 sender: the extension is absent
    return fields


def test_full_deflection_maps_to_speed_yaw_climb_in_qgc_conventions() -> None:
    msg = parse_manual_control(255, 190, wire_fields(x=1000, y=-400, z=1000, r=-1000))
    assert (msg.system_id, msg.component_id, msg.target_system) == (255, 190, 1)
    for autopilot in ("px4", "ardupilot"):
        z_range = z_range_for(autopilot, "auto")
        assert z_range == "zero_to_1000"
        assert stick_axes(msg, z_range) == (1.0, -1.0, 1.0)
    centred = parse_manual_control(255, 190, wire_fields(x=0, z=500, r=0))
    assert stick_axes(centred, "zero_to_1000") == (0.0, 0.0, 0.0)
    bottom = parse_manual_control(255, 190, wire_fields(z=0))
    assert stick_axes(bottom, "zero_to_1000")[2] == -1.0


def test_symmetric_throttle_is_the_mavlink_range_with_centre_zero() -> None:
    assert throttle_to_climb(0, "symmetric") == 0.0
    assert throttle_to_climb(-1000, "symmetric") == -1.0
    assert throttle_to_climb(250, "zero_to_1000") == -0.5
    assert z_range_for("px4", "symmetric") == "symmetric"
    with pytest.raises(ValueError, match="z_range 'upside'"):
        z_range_for("px4", "upside")


@pytest.mark.parametrize("speed, yaw, climb", [(0.0, 0.0, 0.0), (0.5, -0.25, 0.8), (-1, 1, -1)])
def test_the_simulated_ground_station_encodes_what_the_reader_maps_back(speed, yaw, climb) -> None:
    x, y, z, r = qgc_axes(speed, yaw, climb)
    fields = encode_fields(x, y, z, r, buttons=0, target_system=1)
    back = stick_axes(parse_manual_control(255, 190, fields), "zero_to_1000")
    assert back == pytest.approx((speed, yaw, climb), abs=2e-3)
    assert qgc_axes(float("nan"), float("inf"), float("nan")) == (0, 0, 500, 0)


def test_invalid_axes_read_centred_and_are_named() -> None:
    msg = parse_manual_control(
        255, 190, wire_fields(x=AXIS_INVALID, y=AXIS_INVALID, z=AXIS_INVALID, r=300)
    )
    assert invalid_axes(msg) == ("x", "y", "z")
    assert stick_axes(msg, "zero_to_1000") == (0.0, 0.3, 0.0)  # not -1 climb for an invalid z


@pytest.mark.parametrize(
    "change, field",
    [
        ({"x": 1001}, "x"),
        ({"r": -32768}, "r"),
        ({"z": 20000}, "z"),
        ({"x": 1.5}, "x"),
        ({"y": None}, "y"),
        ({"buttons": -1}, "buttons"),
        ({"target": 300}, "target"),
        ({"x": float("nan")}, "x"),
        ({"z": True}, "z"),
    ],
)
def test_malformed_and_out_of_range_values_are_refused_naming_the_field(change, field) -> None:
    fields = {**wire_fields(), **change}
    with pytest.raises(MalformedManualControl, match=f"MANUAL_CONTROL.{field}"):
        parse_manual_control(255, 190, fields)
    missing = wire_fields()
    missing.pop("x")
    with pytest.raises(MalformedManualControl, match="MANUAL_CONTROL.x"):
        parse_manual_control(255, 190, missing)


def test_buttons_and_the_mavlink2_extension_form_32_bits() -> None:
    msg = parse_manual_control(255, 190, wire_fields(buttons=0b101, buttons2=0b10))
    assert msg.buttons == 0b101 | (0b10 << 16)
    assert [b for b in range(32) if msg.pressed(b)] == [0, 2, 17]
    assert not msg.pressed(-1) and not msg.pressed(32)
    mav1 = parse_manual_control(255, 190, wire_fields(mav2=False, buttons=0x8000))
    assert [b for b in range(32) if mav1.pressed(b)] == [15]
    assert encode_fields(0, 0, 500, 0, buttons=(1 << 17) | 1, target_system=6)["buttons2"] == 2


def test_only_the_configured_ground_station_for_this_vehicle_counts() -> None:
    station = GroundStation(system_id=255, component_id=190)
    ok = parse_manual_control(255, 190, wire_fields(target=6))
    broadcast = parse_manual_control(255, 190, wire_fields(target=0))
    assert station.verdict(ok, 6) is None and station.verdict(broadcast, 6) is None
    assert station.verdict(ok, 1) == "other_target"
    assert station.verdict(parse_manual_control(254, 190, wire_fields()), 1) == "foreign_sender"
    assert station.verdict(parse_manual_control(255, 191, wire_fields()), 1) == "foreign_sender"
    any_component = GroundStation(system_id=255, component_id=0)
    assert any_component.verdict(parse_manual_control(255, 191, wire_fields()), 1) is None
