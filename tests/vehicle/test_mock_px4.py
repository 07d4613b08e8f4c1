"""The PX4 flavour on a simulated clock:
heartbeat contents, ACKs, streams, parameters, offboard rules.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.support.mock_autopilot import SimulatedMock
from vehicle.mock.core import float_bits_from_int, int_from_float_bits
from vehicle.mock.px4 import px4_custom_mode

ARM, TAKEOFF, LAND, SET_MODE, REQUEST_MESSAGE, SET_INTERVAL = 400, 22, 21, 176, 512, 511
ACCEPTED, TEMPORARILY_REJECTED, UNSUPPORTED = 0, 1, 3


def heartbeat(sim: SimulatedMock):
    sim.take()
    sim.run(1.05)
    return sim.last("HEARTBEAT")


def airborne(altitude_m: float = 2.0) -> SimulatedMock:
    sim = SimulatedMock("px4")
    sim.core.set_param("MIS_TAKEOFF_ALT", altitude_m)
    sim.run(1.0)
    assert sim.command(ARM, 1.0)[0].result == ACCEPTED
    assert sim.command(TAKEOFF)[0].result == ACCEPTED
    sim.run(6.0)
    assert sim.core.flight_mode == "HOLD" and sim.core.in_air
    return sim


def test_custom_modes_match_the_capture() -> None:
    assert px4_custom_mode("HOLD") == 0x03040000
    assert px4_custom_mode("TAKEOFF") == 0x02040000
    assert px4_custom_mode("OFFBOARD") == 0x00060000
    assert px4_custom_mode("LAND") == 0x06040000


def test_heartbeat_per_state_as_captured() -> None:
    sim = SimulatedMock("px4")
    hb = heartbeat(sim)
    assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status) == (
        2,
        12,
        29,
        0x03040000,
        3,
    )
    sim.command(ARM, 1.0)
    sim.command(TAKEOFF)
    hb = heartbeat(sim)
    assert (hb.base_mode, hb.custom_mode, hb.system_status) == (157, 0x02040000, 4)
    sim.run(4.0)
    hb = heartbeat(sim)
    assert (hb.base_mode, hb.custom_mode) == (157, 0x03040000)
    sim.stream(0.2, thrust=sim.core.hover_thrust)
    acks = sim.command(SET_MODE, 129, 6, 0)
    assert [a.result for a in acks] == [ACCEPTED, ACCEPTED]  # PX4's double ACK
    sim.take()
    sim.stream(1.1, thrust=sim.core.hover_thrust)
    hb = sim.last("HEARTBEAT")
    assert (hb.base_mode, hb.custom_mode) == (129, 0x00060000)
    sim.command(LAND)
    hb = heartbeat(sim)
    assert (hb.base_mode, hb.custom_mode) == (157, 0x06040000)


def test_landed_state_sequence_and_auto_disarm() -> None:
    sim = SimulatedMock("px4")
    sim.core.set_param("MIS_TAKEOFF_ALT", 2.0)
    sim.run(1.0)
    sim.command(ARM, 1.0)
    sim.command(TAKEOFF)
    seen = []
    for _ in range(200):
        sim.run(0.1)
        state = sim.core.landed_state
        if not seen or seen[-1] != state:
            seen.append(state)
        if sim.core.flight_mode == "HOLD" and sim.core.in_air and LAND not in seen:
            sim.command(LAND)
            seen.append(LAND)
        if not sim.core.armed:
            break
    states = [s for s in seen if s != LAND]
    assert states == [1, 3, 2, 4, 1]
    assert not sim.core.armed and sim.core.flight_mode == "HOLD"
    texts = [t for _, _, t in sim.core.status_texts]
    assert any("Takeoff detected" in t for t in texts) and any(
        "Disarmed by landing" in t for t in texts
    )


def test_offboard_needs_a_recent_setpoint() -> None:
    sim = airborne()
    acks = sim.command(SET_MODE, 129, 6, 0)
    assert [a.result for a in acks] == [TEMPORARILY_REJECTED, TEMPORARILY_REJECTED]
    sim.setpoint(thrust=0.49)
    sim.run(0.6)  # older than 0.5 s: still refused
    assert sim.command(SET_MODE, 129, 6, 0)[0].result == TEMPORARILY_REJECTED
    assert sim.core.flight_mode == "HOLD"
    sim.setpoint(thrust=0.49)
    assert sim.command(SET_MODE, 129, 6, 0)[0].result == ACCEPTED
    assert sim.core.flight_mode == "OFFBOARD"


def test_refuse_offboard_fault() -> None:
    sim = airborne()
    sim.faults.set_refuse_offboard(True)
    sim.setpoint(thrust=0.49)
    assert sim.command(SET_MODE, 129, 6, 0)[0].result == TEMPORARILY_REJECTED
    sim.faults.set_refuse_offboard(False)
    sim.setpoint(thrust=0.49)
    assert sim.command(SET_MODE, 129, 6, 0)[0].result == ACCEPTED


def test_offboard_loss_after_com_of_loss_t_goes_to_com_obl_rc_act() -> None:
    sim = airborne()
    sim.core.set_param("COM_OF_LOSS_T", 2.0)
    sim.core.set_param("COM_OBL_RC_ACT", 4)  # Land
    sim.stream(0.2, thrust=sim.core.hover_thrust)
    sim.command(SET_MODE, 129, 6, 0)
    sim.stream(1.0, thrust=sim.core.hover_thrust)
    sim.run(1.9)
    assert sim.core.flight_mode == "OFFBOARD"
    sim.run(0.2)
    assert sim.core.flight_mode == "LAND"
    assert any("offboard control lost" in t for _, _, t in sim.core.status_texts)


def test_default_offboard_loss_action_is_hold_without_rc() -> None:
    sim = airborne()
    sim.stream(0.2, thrust=sim.core.hover_thrust)
    sim.command(SET_MODE, 129, 6, 0)
    sim.stream(0.5, thrust=sim.core.hover_thrust)
    sim.run(1.2)
    assert sim.core.flight_mode == "HOLD"


def test_rate_setpoints_fly_the_airframe_and_attitude_bit_is_honoured() -> None:
    sim = airborne()
    sim.stream(0.2, thrust=sim.core.hover_thrust)
    sim.command(SET_MODE, 129, 6, 0)
    sim.stream(2.0, yaw_rate_rad_s=math.radians(30.0), thrust=sim.core.hover_thrust)
    assert abs(sim.core.state.yaw_rate_rad_s - math.radians(30.0)) < math.radians(2.0)
    # bit 128 clear: the quaternion is the target (roll 10 degrees)
    half = math.radians(10.0) / 2
    q = (math.cos(half), math.sin(half), 0.0, 0.0)
    sim.stream(1.5, type_mask=0, q=q, thrust=sim.core.hover_thrust)
    assert abs(sim.core.state.roll_rad - math.radians(10.0)) < math.radians(1.5)


def test_request_message_interval_and_unsupported() -> None:
    sim = SimulatedMock("px4")
    sim.run(0.5)
    acks = sim.command(REQUEST_MESSAGE, 148)
    assert acks[0].result == ACCEPTED
    sim.run(0.01)
    assert sim.command(REQUEST_MESSAGE, 148)[0].result == ACCEPTED
    version = [m for m in sim.take() if m.get_type() == "AUTOPILOT_VERSION"]
    assert version == [] or version[0].capabilities == 59647
    assert sim.command(SET_INTERVAL, 30, 100_000)[0].result == ACCEPTED  # ATTITUDE 10 Hz
    sim.take()
    sim.run(2.0)
    assert 19 <= len(sim.take("ATTITUDE")) <= 21
    assert sim.command(SET_INTERVAL, 30, -1)[0].result == ACCEPTED
    sim.run(1.0)
    assert sim.take("ATTITUDE") == []
    assert sim.command(31010)[0].result == UNSUPPORTED


def test_default_streams_follow_px4_rates() -> None:
    sim = SimulatedMock("px4")
    sim.take()
    sim.run(2.0)
    counts: dict[str, int] = {}
    for m in sim.take():
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert 195 <= counts["ATTITUDE"] <= 202
    assert 98 <= counts["GLOBAL_POSITION_INT"] <= 102
    assert 2 <= counts["HEARTBEAT"] <= 3
    assert {
        "SYS_STATUS",
        "EXTENDED_SYS_STATE",
        "LOCAL_POSITION_NED",
        "ODOMETRY",
        "HIGHRES_IMU",
    } <= set(counts)


def test_params_read_and_set_with_px4_bytewise_ints() -> None:
    sim = SimulatedMock("px4")
    sim.deliver(sim.gcs.param_set_encode(1, 1, b"MIS_TAKEOFF_ALT", 5.0, 9))
    value = sim.take("PARAM_VALUE")[0]
    assert (value.param_id, value.param_value, value.param_type, value.param_count) == (
        "MIS_TAKEOFF_ALT",
        5.0,
        9,
        908,
    )
    sim.deliver(sim.gcs.param_set_encode(1, 1, b"COM_OBL_RC_ACT", float_bits_from_int(5), 6))
    value = sim.take("PARAM_VALUE")[0]
    assert int_from_float_bits(value.param_value) == 5 and sim.core.param("COM_OBL_RC_ACT") == 5
    sim.deliver(sim.gcs.param_request_read_encode(1, 1, b"MPC_THR_HOVER", -1))
    assert sim.take("PARAM_VALUE")[0].param_value == np.float32(0.49)
    sim.deliver(sim.gcs.param_request_read_encode(1, 1, b"NO_SUCH_PARAM", -1))
    assert sim.take("PARAM_VALUE") == []


def test_reboot_restarts_disarmed_with_new_boot_time() -> None:
    sim = airborne()
    sim.core.boot(sim.now_s)
    assert sim.core.boot_count == 2 and not sim.core.armed and sim.core.time_boot_ms == 0
    sim.run(0.5)
    assert sim.core.state.pos_ned_m[2] == 0.0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
            st.floats(allow_nan=True, allow_infinity=True, width=32),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_any_setpoint_keeps_the_simulation_finite(values) -> None:
    sim = SimulatedMock("px4", physics_hz=250.0)
    sim.run(0.6)
    sim.command(ARM, 1.0)
    sim.setpoint(thrust=0.5)
    sim.command(SET_MODE, 129, 6, 0)
    for rate, yaw, thrust in values:
        sim.setpoint(roll_rate_rad_s=rate, yaw_rate_rad_s=yaw, thrust=thrust)
        sim.run(0.05)
    s = sim.core.state
    assert s.is_finite()
    record = sim.record.snapshot()
    assert all(
        r.honoured == all(math.isfinite(v) for v in (r.roll_rate_rad_s, r.yaw_rate_rad_s, r.thrust))
        for r in record[1:]
    )


def test_rc_mode_switch_takes_the_vehicle_out_of_offboard() -> None:
    sim = airborne()
    sim.stream(0.2, thrust=sim.core.hover_thrust)
    sim.command(SET_MODE, 129, 6, 0)
    sim.stream(0.5, yaw_rate_rad_s=0.5, thrust=sim.core.hover_thrust)
    sim.core.rc_switch("POSCTL")
    sim.take()
    sim.stream(1.2, yaw_rate_rad_s=0.5, thrust=sim.core.hover_thrust)
    hb = sim.last("HEARTBEAT")
    assert (hb.base_mode, hb.custom_mode) == (128 | 89, px4_custom_mode("POSCTL"))
    assert not sim.record.snapshot()[-1].honoured
    sim.stream(3.0, yaw_rate_rad_s=0.5, thrust=sim.core.hover_thrust)
    assert abs(sim.core.state.yaw_rate_rad_s) < 0.05  # position mode holds heading
