"""The simulator's ground truth (vehicle/truth.py): real pymavlink messages parsed into the
estimate's frames and units, the mock's own truth streams, and the link reading them apart from
its telemetry (real MAVSDK against the mock over loopback).
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tests.support.mock_autopilot import SimulatedMock, connected_link, fly_to_hover, running_mock
from vehicle.link import LinkConfig
from vehicle.state import euler_to_quaternion
from vehicle.stream_rates import truth_streams
from vehicle.truth import (
    EARTH_RADIUS_M,
    GeodeticOrigin,
    ned_from_geodetic,
    truth_from_message,
)

ORIGIN = GeodeticOrigin(47.397742, 8.545594, 488.0)  # PX4 SIH's home (Zurich)
SET_INTERVAL = 511
#: a point 12 m north, -7 m east (west) and 3 m above the origin, on PX4's sphere
NORTH_M, EAST_M, UP_M = 12.0, -7.0, 3.0


def _degrees_at(north_m: float, east_m: float, radius_m: float) -> tuple[float, float]:
    lat = ORIGIN.lat_deg + math.degrees(north_m / radius_m)
    lon = ORIGIN.lon_deg + math.degrees(east_m / (radius_m * math.cos(math.radians(lat))))
    return lat, lon


def _roundtrip(msg) -> dict:
    """Pack and decode with pymavlink, as the message crosses the wire; its fields as a dict
    (MAVSDK's MAVLink-direct hands the link the same names, arrays as lists)."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    decoded = mav.parse_buffer(msg.pack(mav))[0]
    return decoded.to_dict()


YAW_RAD = math.radians(30.0)


def _hil_state(roll=0.05, pitch=-0.1, yaw=YAW_RAD) -> dict:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    lat, lon = _degrees_at(NORTH_M, EAST_M, EARTH_RADIUS_M["px4"])
    msg = mav.hil_state_quaternion_encode(
        123_456_789,
        list(euler_to_quaternion(roll, pitch, yaw)),
        0.1,
        -0.2,
        0.3,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round((ORIGIN.alt_m + UP_M) * 1000)),
        125,  # cm/s
        -50,
        -20,
        0,
        0,
        0,
        0,
        -1000,
    )
    return _roundtrip(msg)


def _sim_state(lat_int: bool = True) -> dict:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    lat, lon = _degrees_at(NORTH_M, EAST_M, EARTH_RADIUS_M["ardupilot"])
    q = euler_to_quaternion(0.02, 0.03, math.radians(-120.0))
    msg = mav.sim_state_encode(
        *q,
        0.02,
        0.03,
        math.radians(-120.0),
        0.0,
        0.0,
        -9.8,
        0.01,
        0.02,
        -0.4,
        lat,
        lon,
        ORIGIN.alt_m + UP_M,
        0.0,
        0.0,
        1.5,
        -0.25,
        0.1,
        int(round(lat * 1e7)) if lat_int else 0,
        int(round(lon * 1e7)) if lat_int else 0,
    )
    return _roundtrip(msg)


# ---------------------------------------------------------------------------- parsing
def test_hil_state_quaternion_in_the_estimates_frames_and_units() -> None:
    truth = truth_from_message("HIL_STATE_QUATERNION", _hil_state(), ORIGIN, "px4", 5.0)
    assert truth is not None and truth.position_known and truth.source == "HIL_STATE_QUATERNION"
    s = truth.state
    # degE7 and mm onto the origin: NED metres to the 1e-7 degree step (1.1 cm)
    np.testing.assert_allclose(s.pos_ned_m, [NORTH_M, EAST_M, -UP_M], atol=0.012)
    np.testing.assert_allclose(s.vel_ned_m_s, [1.25, -0.5, -0.2], atol=1e-9)  # cm/s -> m/s
    assert (s.roll_rad, s.pitch_rad, s.yaw_rad) == pytest.approx(
        (0.05, -0.1, math.radians(30.0)), abs=1e-6
    )
    assert (s.roll_rate_rad_s, s.pitch_rate_rad_s, s.yaw_rate_rad_s) == pytest.approx(
        (0.1, -0.2, 0.3), abs=1e-6
    )
    assert s.timestamp_s == pytest.approx(123.456789)  # PX4's boot time, as ATTITUDE's
    assert truth.received_s == 5.0


def test_sim_state_in_the_estimates_frames_and_units() -> None:
    for lat_int in (True, False):  # degE7 integers, else the float degrees
        truth = truth_from_message("SIM_STATE", _sim_state(lat_int), ORIGIN, "ardupilot", 7.5)
        assert truth is not None
        s = truth.state
        tolerance = 0.012 if lat_int else 0.6  # a float32 latitude is good to about 0.5 m
        np.testing.assert_allclose(s.pos_ned_m[:2], [NORTH_M, EAST_M], atol=tolerance)
        assert s.pos_ned_m[2] == pytest.approx(-UP_M, abs=1e-3)
        np.testing.assert_allclose(s.vel_ned_m_s, [1.5, -0.25, 0.1], atol=1e-6)
        assert s.yaw_rad == pytest.approx(math.radians(-120.0), abs=1e-6)
        assert s.yaw_rate_rad_s == pytest.approx(-0.4, abs=1e-6)
        assert s.timestamp_s == 7.5  # SIM_STATE has no time: the arrival's


def test_no_origin_no_position_but_the_rest() -> None:
    truth = truth_from_message("HIL_STATE_QUATERNION", _hil_state(), None, "px4", 1.0)
    assert truth is not None and not truth.position_known
    assert np.all(np.isnan(truth.state.pos_ned_m))
    assert truth.state.vel_ned_m_s[0] == pytest.approx(1.25)


def test_bad_messages_are_dropped_whole() -> None:
    fields = _hil_state()
    fields["vx"] = None
    assert truth_from_message("HIL_STATE_QUATERNION", fields, ORIGIN, "px4", 0.0) is None
    fields = _hil_state()
    fields["attitude_quaternion"] = [0.0, 0.0, 0.0, 0.0]  # not a rotation
    assert truth_from_message("HIL_STATE_QUATERNION", fields, ORIGIN, "px4", 0.0) is None
    fields = _sim_state()
    fields["vn"] = float("nan")
    assert truth_from_message("SIM_STATE", fields, ORIGIN, "ardupilot", 0.0) is None
    with pytest.raises(ValueError, match="truth message 'ATTITUDE'.*HIL_STATE_QUATERNION"):
        truth_from_message("ATTITUDE", {}, ORIGIN, "px4", 0.0)


def test_origin_from_gps_global_origin() -> None:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    fields = _roundtrip(mav.gps_global_origin_encode(473977420, 85455940, 488000, 0))
    origin = GeodeticOrigin.from_gps_global_origin(fields)
    assert origin is not None
    assert (origin.lat_deg, origin.lon_deg, origin.alt_m) == pytest.approx(
        (ORIGIN.lat_deg, ORIGIN.lon_deg, ORIGIN.alt_m)
    )
    assert GeodeticOrigin.from_gps_global_origin({"latitude": 1}) is None
    assert (
        GeodeticOrigin.from_gps_global_origin({"latitude": 95e7, "longitude": 0, "altitude": 0})
        is None
    )


def test_projection_agrees_with_flat_earth_near_the_origin() -> None:
    radius = EARTH_RADIUS_M["px4"]
    for north, east in ((0.0, 0.0), (30.0, 0.0), (0.0, -45.0), (-20.0, 25.0)):
        lat, lon = _degrees_at(north, east, radius)
        n, e, d = ned_from_geodetic(lat, lon, ORIGIN.alt_m - 1.5, ORIGIN, radius)
        assert (n, e, d) == pytest.approx((north, east, 1.5), abs=2e-4)


def test_truth_streams_plan() -> None:
    assert truth_streams("px4", 0.0) == ()
    assert truth_streams("unknown", 50.0) == ()
    px4 = truth_streams("px4", 50.0)
    assert [(r.msg_id, r.rate_hz) for r in px4] == [(115, 50.0)]
    assert [r.msg_id for r in truth_streams("ardupilot", 25.0)] == [108]
    with pytest.raises(ValueError, match="truth_rate_hz"):
        truth_streams("px4", float("nan"))
    with pytest.raises(ValueError, match=r"link\.truth_rate_hz: value -1"):
        LinkConfig(truth_rate_hz=-1.0)


# ---------------------------------------------------------------------------- the mock's truth
@pytest.mark.parametrize(
    ("autopilot", "msg_id", "name"),
    [
        ("px4", 115, "HIL_STATE_QUATERNION"),
        ("ardupilot", 108, "SIM_STATE"),
    ],
)
def test_mock_streams_its_dynamics_state_as_the_truth(autopilot, msg_id, name) -> None:
    """With PX4's estimate errors on, the mock's truth is its vehicle's own state, not the
    estimate it streams in LOCAL_POSITION_NED."""
    sim = SimulatedMock(autopilot, estimate_errors="px4_ekf2")
    sim.run(0.2)
    assert [a.result for a in sim.command(SET_INTERVAL, msg_id, 20_000.0)] == [0]
    sim.core.set_armed(True)
    sim.core.vehicle.reset(pos_ned_m=(3.0, -2.0, -4.0), yaw_rad=0.7, armed=True)
    sim.take()
    sim.run(0.5)
    msgs = sim.take(name)
    assert 20 <= len(msgs) <= 30  # 50 Hz
    origin = GeodeticOrigin.from_gps_global_origin(sim.core._msg_gps_global_origin(0.0).to_dict())
    truth = truth_from_message(name, _roundtrip(msgs[-1]), origin, autopilot, sim.now_s)
    true = sim.core.true_state
    # the mock's sphere (6378137 m) against the autopilot's: 0.1 % of a few metres
    np.testing.assert_allclose(truth.state.pos_ned_m, true.pos_ned_m, atol=0.02)
    np.testing.assert_allclose(truth.state.vel_ned_m_s, true.vel_ned_m_s, atol=0.006)
    assert truth.state.yaw_rad == pytest.approx(true.yaw_rad, abs=1e-4)


# ---------------------------------------------------------------------------- the link
@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
async def test_link_reads_the_truth_apart_from_its_telemetry(autopilot) -> None:
    with running_mock(autopilot, estimate_errors="px4_ekf2") as mock:
        async with connected_link(mock, truth_rate_hz=50.0) as link:
            assert link.rate_request_failures == []
            await fly_to_hover(link, mock, altitude_m=2.0)
            await link.wait_for(lambda t: link.truth is not None, 5.0, "the truth")
            await link.wait_for(lambda t: link.truth.position_known, 5.0, "the origin")
            count = link.truth_messages
            await asyncio.sleep(1.0)
            assert 35 <= link.truth_messages - count <= 65  # 50 Hz
            truth, estimate = link.truth, link.telemetry.state
            true = mock.core.true_state
            np.testing.assert_allclose(truth.state.pos_ned_m, true.pos_ned_m, atol=0.05)
            assert truth.state.yaw_rad == pytest.approx(true.yaw_rad, abs=0.02)
            # the estimate the daemon flies on is the mock's estimate, errors and all
            assert not np.allclose(estimate.pos_ned_m, truth.state.pos_ned_m, atol=1e-4)
        assert 115 not in link.streams_touched and 108 not in link.streams_touched


async def test_link_without_truth_asks_for_none() -> None:
    with running_mock("px4") as mock:
        async with connected_link(mock) as link:
            assert link.truth is None
            assert 115 not in mock.core.intervals_s
