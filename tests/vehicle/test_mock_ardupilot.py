"""The ArduCopter flavour on a simulated clock:
silent until asked, GUIDED rules, thrust meanings, arming rules.
"""

from __future__ import annotations

import math

from tests.support.mock_autopilot import SimulatedMock

ARM, TAKEOFF, LAND, SET_MODE, SET_INTERVAL = 400, 22, 21, 176, 511
ACCEPTED, FAILED = 0, 4
GUIDED, BRAKE, LAND_MODE, STABILIZE = 4, 17, 9, 0


def hovering(altitude_m: float = 3.0) -> SimulatedMock:
    sim = SimulatedMock("ardupilot")
    sim.run(1.0)
    assert sim.command(SET_MODE, 1, GUIDED)[0].result == ACCEPTED
    assert sim.command(ARM, 1.0)[0].result == ACCEPTED
    assert sim.command(TAKEOFF, 0, 0, 0, 0, 0, 0, altitude_m)[0].result == ACCEPTED
    sim.run(altitude_m / 1.0 + 3.0)
    assert abs(sim.core.altitude_m() - altitude_m) < 0.2
    return sim


def test_streams_nothing_but_heartbeat_until_asked() -> None:
    sim = SimulatedMock("ardupilot")
    sim.take()
    sim.run(2.0)
    assert {m.get_type() for m in sim.take()} == {"HEARTBEAT"}
    assert sim.command(SET_INTERVAL, 30, 50_000)[0].result == ACCEPTED  # ATTITUDE 20 Hz
    sim.run(1.0)
    assert 19 <= len(sim.take("ATTITUDE")) <= 21


def test_heartbeat_modes_and_flags_as_captured() -> None:
    sim = SimulatedMock("ardupilot")
    sim.run(3.0)
    hb = sim.last("HEARTBEAT")
    assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status) == (
        2,
        3,
        81,
        STABILIZE,
        3,
    )
    sim.take()
    sim.command(SET_MODE, 1, GUIDED)
    hb = sim.last("HEARTBEAT")  # sent at once on a mode change
    assert (hb.base_mode, hb.custom_mode) == (89, GUIDED)
    sim.command(ARM, 1.0)
    sim.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 2.0)
    sim.run(5.0)
    hb = sim.last("HEARTBEAT")
    assert (hb.base_mode, hb.custom_mode, hb.system_status) == (217, GUIDED, 4)
    sim.stream(1.5, thrust=0.5)
    hb = sim.last("HEARTBEAT")
    assert (hb.base_mode, hb.custom_mode) == (209, GUIDED)  # flying attitude targets
    sim.command(SET_MODE, 129, BRAKE)
    assert sim.last("HEARTBEAT").custom_mode == BRAKE


def test_arming_refused_before_estimator_ready_and_in_brake_and_land() -> None:
    sim = SimulatedMock("ardupilot", ekf_ready_s=5.0)
    sim.run(1.0)
    assert sim.command(ARM, 1.0)[0].result == FAILED
    assert sim.core.status_texts[-1][2] == "Arm: Need Position Estimate"
    sim.run(4.5)
    sim.command(SET_MODE, 1, BRAKE)
    assert sim.command(ARM, 1.0)[0].result == FAILED
    assert sim.core.status_texts[-1][2] == "Arm: BRAKE mode not armable"
    sim.command(SET_MODE, 1, LAND_MODE)
    assert sim.command(ARM, 1.0)[0].result == FAILED
    sim.command(SET_MODE, 1, GUIDED)
    assert sim.command(ARM, 1.0)[0].result == ACCEPTED
    assert sim.core.armed


def test_setpoints_ignored_outside_guided() -> None:
    sim = hovering()
    sim.command(SET_MODE, 1, BRAKE)
    sim.stream(1.0, yaw_rate_rad_s=math.radians(40.0), thrust=0.9)
    assert abs(sim.core.state.yaw_rate_rad_s) < math.radians(2.0)
    assert abs(sim.core.state.vel_ned_m_s[2]) < 0.2
    assert not any(r.honoured for r in sim.record.snapshot())


def test_climb_rate_thrust_meaning_by_default() -> None:
    sim = hovering()
    sim.stream(2.0, yaw_rate_rad_s=math.radians(20.0), thrust=0.5)
    assert abs(sim.core.state.vel_ned_m_s[2]) < 0.1  # 0.5 holds altitude
    assert abs(sim.core.state.yaw_rate_rad_s - math.radians(20.0)) < math.radians(2.0)
    sim.stream(2.0, thrust=0.6)
    assert abs(-sim.core.state.vel_ned_m_s[2] - 0.5) < 0.1  # (0.6 - 0.5) * 2 * 2.5 m/s
    sim.stream(2.0, thrust=0.4)
    assert abs(sim.core.state.vel_ned_m_s[2] - 0.3) < 0.1  # (0.4 - 0.5) * 2 * 1.5 m/s down


def test_raw_throttle_with_guid_options_8() -> None:
    sim = hovering()
    sim.deliver(sim.gcs.param_set_encode(1, 1, b"GUID_OPTIONS", 8.0, 6))
    value = sim.take("PARAM_VALUE")[0]
    assert (value.param_value, value.param_index, value.param_count) == (8.0, 65535, 1349)
    hover = sim.core.param("MOT_THST_HOVER")
    sim.stream(2.0, thrust=hover)
    assert abs(sim.core.state.vel_ned_m_s[2]) < 0.3
    sim.stream(1.0, thrust=hover + 0.08)
    assert sim.core.state.vel_ned_m_s[2] < -0.8  # more throttle: accelerating up, no altitude loop


def test_guid_timeout_then_level_hold() -> None:
    sim = hovering()
    sim.stream(
        0.5, roll_rate_rad_s=math.radians(5.0), yaw_rate_rad_s=math.radians(30.0), thrust=0.5
    )
    sim.run(2.8)  # old rates continue until GUID_TIMEOUT
    assert abs(sim.core.state.yaw_rate_rad_s - math.radians(30.0)) < math.radians(3.0)
    sim.run(1.5)
    s = sim.core.state
    assert abs(s.yaw_rate_rad_s) < math.radians(2.0) and abs(s.roll_rad) < math.radians(2.0)
    assert abs(s.vel_ned_m_s[2]) < 0.2


def test_land_disarms_on_touchdown_and_rearm_needs_guided() -> None:
    sim = hovering(2.0)
    assert sim.command(LAND)[0].result == ACCEPTED
    assert sim.core.flight_mode == "LAND"
    sim.run(8.0)
    assert not sim.core.armed and not sim.core.in_air
    assert any(t == "Disarming motors" for _, _, t in sim.core.status_texts)
    assert sim.command(ARM, 1.0)[0].result == FAILED  # LAND is not armable
    sim.command(SET_MODE, 1, GUIDED)
    assert sim.command(ARM, 1.0)[0].result == ACCEPTED
