"""The fault scenarios 1-11 and 13 against the real daemon, real MAVSDK
and the PX4 mock.

Each test runs the scenario function of ``bench.faults`` (the same code
``teleopd bench faults`` times) and asserts what the vehicle received (the mock's setpoint
record) and what the daemon decided (its per-tick rows, as the flight log gets them).
Behaviour only: the time bounds (detection within 1.5 s, exit within 2 s, ...) are the
benchmark's ``passed`` verdict, reported there with the measured milliseconds.
Scenario 13 (a foreign component on the link) runs on both mock flavours. Scenarios 14-17 fly
the stick at the ground station (``joystick.source: mavlink``, ``bench/faults_gcs.py``).
Scenarios 1 and 9 use an SDL virtual joystick through the real pygame path; for 9 the
non-finite values are injected right below pygame (the reader's ``raw_filter`` seam), since SDL
itself only carries int16. Scenario 12 (bad configs) is ``test_bad_configs.py``; its
"nothing connects" half is ``test_12_...`` here.
"""

from __future__ import annotations

import asyncio
import math

import pytest

from bench import faults
from daemon.config import build_section
from daemon.joystick import JoystickReader
from lab import faultrig
from tests.support.virtual_joystick import VirtualJoystick

pytestmark = [pytest.mark.faults, pytest.mark.integration]


class VirtualStickControl:
    """Drives an SDL virtual joystick in stick units (speed, yaw, climb), default axis map."""

    AXES = (
        (3, -1.0),
        (0, 1.0),
        (1, -1.0),
    )  # (SDL axis, sign): speed axis 3 inverted, yaw 0, climb 1 inverted

    def __init__(self, joystick: VirtualJoystick, reader: JoystickReader, inject: dict) -> None:
        self.joystick = joystick
        self.reader = reader
        self.inject = inject
        self.axes = [0.0] * joystick.naxes

    def set(self, speed: float, yaw: float, climb: float) -> None:
        """Move the stick; a non-finite value is injected below pygame instead."""
        for (axis, sign), value in zip(self.AXES, (speed, yaw, climb), strict=True):
            if math.isfinite(value):
                self.inject[axis] = None
                self.axes[axis] = sign * value
                if self.joystick.attached:
                    self.joystick.set_axis(axis, sign * value)
            else:
                self.inject[axis] = value

    def press(self, action: str = "engage") -> None:
        """Hold the engage button for its hold time (released by the event loop)."""
        button = self.reader.cfg.engage_button
        self.joystick.set_button(button, True)
        hold = self.reader.cfg.engage_hold_s + 0.15
        asyncio.get_running_loop().call_later(
            hold, lambda: self.joystick.attached and self.joystick.set_button(button, False)
        )

    def unplug(self) -> None:
        """Detach: SDL raises a device-removed event."""
        self.joystick.detach()

    def plug(self) -> None:
        """Attach again, with the axes where the hand left them."""
        self.joystick.attach(axes=list(self.axes))


@pytest.fixture
def virtual_stick():
    """(reader, control) over a fresh virtual stick; NaN/inf go in through ``raw_filter``."""
    inject: dict[int, float | None] = {}

    def below_pygame(axis: int, value: float) -> float:
        injected = inject.get(axis)
        return value if injected is None else injected

    with VirtualJoystick(naxes=4, nbuttons=4, name="teleopd fault stick") as joystick:
        cfg = build_section("joystick", {})
        reader = JoystickReader(cfg, centre_tolerance=0.05, raw_filter=below_pygame)
        yield reader, VirtualStickControl(joystick, reader, inject)


async def test_1_joystick_unplug_hovers_then_hands_over_and_replug_needs_centre_and_engage(
    virtual_stick,
):
    reader, control = virtual_stick
    r = await faults.joystick_unplug(stick=reader, stick_control=control)
    d = r["details"]
    assert d["first_tick_after_unplug"] == "hover"  # the very next tick commands hover
    assert d["failsafe_mode"] == "HOLD"
    assert r["recover_ms"] >= 1000.0  # offboard is stopped, and not before input_loss_s = 1 s
    assert not d["resumed_off_centre"] and not d["resumed_centred_without_engage"]
    assert r["bad_setpoints"] == 0


async def test_2_slow_worker_ticks_fly_raw_counted_without_gaps():
    r = await faults.worker_slow()
    d = r["details"]
    assert d["deadline_misses"] >= 25 and d["raw_when_missed"]
    assert r["recover_ms"] is not None  # assistance resumed
    assert r["bad_setpoints"] == 0
    assert d["stream"]["ticks_without_setpoint"] == 0  # no gap: every tick sent


async def test_3_worker_exception_and_kill_restart_and_assistance_resumes():
    r = await faults.worker_crash()
    d = r["details"]
    assert d["restarts"] >= 2
    assert d["exception"]["recover_ms"] is not None and d["kill"]["recover_ms"] is not None
    assert set(d["states_after"]) <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
    assert r["bad_setpoints"] == 0
    assert d["stream"]["ticks_without_setpoint"] == 0  # no gap: every tick sent


async def test_4_loop_stall_watchdog_hovers_stops_offboard_and_starves_systemd():
    r = await faults.loop_stall()
    d = r["details"]
    assert d["watchdog_trips"] >= 1
    assert r["detect_ms"] is not None  # a hover setpoint arrived while the loop was blocked
    assert d["mock_mode_after"] != "OFFBOARD"
    assert d["sd_watchdog_during_stall"] == 0 and d["sd_watchdog_total"] > 0


async def test_5_link_loss_detected_failsafe_reconnects_without_reentering_offboard():
    r = await faults.link_loss()
    d = r["details"]
    assert r["detect_ms"] is not None and r["recover_ms"] is not None  # FAILSAFE, then CONNECTED
    assert not d["reentered_offboard"] and d["setpoints_after_reconnect"] == 0


async def test_6_lossy_link_flight_continues_in_offboard_without_failsafe():
    r = await faults.lossy_link()
    d = r["details"]
    assert set(d["states"]) <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"} and d["offboard_held"], (
        d["exit_events"],
        d["link_events"],
    )
    assert d["received_fraction"] < 0.95  # the loss was real
    assert r["bad_setpoints"] == 0
    assert d["stream"]["ticks_without_setpoint"] == 0  # no gap: every tick sent


async def test_8_refused_offboard_and_rc_switch_are_noticed_released_and_logged():
    r = await faults.offboard_refused()
    d = r["details"]
    assert d["rc_switch_logged"] and d["sent_after_release"] == 0
    assert d["mock_mode_after"] == "POSCTL"


async def test_9_stick_at_and_beyond_limits_stuck_and_non_finite_never_a_bad_setpoint(
    virtual_stick,
):
    reader, control = virtual_stick
    r = await faults.stick_limits(stick=reader, stick_control=control)
    d = r["details"]
    assert r["bad_setpoints"] == 0 and d["received"] > 0
    assert d["nonfinite_ticks"] > 0  # the NaN/inf really arrived below pygame
    assert d["full_yaw_rate_rad_s"] >= 0.9 * d["yaw_cap_rad_s"]  # full authority at full deflection
    assert set(d["states"]) <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
    assert d["stream"]["ticks_without_setpoint"] == 0  # no gap: every tick sent


@pytest.mark.slow
async def test_10_sigterm_stops_offboard_flushes_and_exits_0_sigkill_leaves_a_readable_log():
    r = await faults.signals()
    term, kill = r["details"]["SIGTERM"], r["details"]["SIGKILL"]
    service = r["details"]["SIGTERM_service"]
    assert service["offboard_left_ms"] is not None and service["mock_mode_after"] != "OFFBOARD"
    assert service["log_complete_to_last_tick"]
    assert term["exit_code"] == 0
    assert term["offboard_left_ms"] is not None
    assert term["log_contiguous_from_0"] and term["log_complete_to_summary"]
    assert kill["log_contiguous_from_0"] and kill["log_rows"] > 0
    assert r["bad_setpoints"] == 0


async def test_11_log_disk_full_flight_continues_warned_and_degraded():
    r = await faults.log_disk_full()
    d = r["details"]
    assert set(d["states"]) <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
    assert d["warned"] and d["rows_dropped"] > 0
    assert r["detect_ms"] is not None and r["recover_ms"] is not None
    assert d["stream"]["ticks_without_setpoint"] == 0  # no gap: every tick sent


@pytest.mark.slow
@pytest.mark.load_tolerant  # exit codes and packets counted, nothing timed
async def test_12_broken_configs_exit_2_before_anything_connects():
    """A few corpus files through `teleopd run` as a process; a UDP listener: nothing connects."""
    r = await faults.bad_configs(limit=4)
    d = r["details"]
    assert d["files"] == 4 and d["failures"] == [] and d["packets_to_autopilot"] == 0


async def test_7_autopilot_reboot_detected_back_to_connected_nothing_reaches_the_rebooted_mock():
    """Neither the daemon nor MAVSDK's own resend of the last offboard setpoint reaches the
    rebooted autopilot: on the release the daemon ends MAVSDK's stream too.

    ``setpoints_after_detection`` counts, from the mock's setpoint record, what arrived later than
    0.1 s (packets in flight) after the daemon left offboard.
    """
    r = await faults.autopilot_reboot()
    d = r["details"]
    assert d["boot_count"] >= 2
    assert r["detect_ms"] is not None and r["recover_ms"] is not None  # released, then CONNECTED
    assert "setpoint_stream_released" in d["events"]
    assert d["setpoints_after_detection"] == 0  # the mock's record: nothing after the grace
    assert d["daemon_rows_sending_after"] == 0
    assert d["mock_mode_after"] != "OFFBOARD"
    assert r["passed"]


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
async def test_13_foreign_component_changes_nothing_and_cannot_mask_a_dead_autopilot(autopilot):
    """A second sender on the autopilot's system id (component 191) sends banked ATTITUDE,
    far-away positions, on-ground EXTENDED_SYS_STATE and HEARTBEATs with another mode, disarmed:
    the daemon's telemetry stays the autopilot's, offboard holds, no bad setpoint; then with the
    autopilot frozen and the foreigner still beating, FAILSAFE comes and the link recovers."""
    r = await faults.foreign_component_on(autopilot)
    d = r["details"]
    assert d["foreign_messages_dropped"] > 0  # the foreigner was heard, and not believed
    assert set(d["dropped_by_sender"]) >= {"1/191 ATTITUDE", "1/191 HEARTBEAT"}
    assert d["states"] == ["OFFBOARD_ASSIST"] and d["events"] == []
    assert d["telemetry_modes"] == ["OFFBOARD"] and d["telemetry_armed"] == [True]
    assert d["max_attitude_error_rad"] <= faults.FOREIGN_ATTITUDE_TOL_RAD
    assert d["max_position_error_m"] <= faults.FOREIGN_POSITION_TOL_M
    assert r["bad_setpoints"] == 0
    assert d["stream"]["ticks_without_setpoint"] == 0
    assert r["detect_ms"] is not None and r["recover_ms"] is not None  # FAILSAFE, then back


# 14-17: the stick at the ground station (bench/faults_gcs.py): MANUAL_CONTROL through a radio
# model to the mock's ground-station port, forwarded to the companion link
async def test_14_radio_loss_burst_hovers_at_the_loss_threshold_and_needs_centre_and_engage():
    result = await faults.SCENARIOS["gcs_radio_loss"]()
    d = result["details"]
    lost_ms = d["mavlink_lost_s"] * 1e3
    for hover_ms in d["hover_after_last_message_ms"]:  # hover within one tick of the threshold
        assert lost_ms - 5.0 <= hover_ms <= lost_ms + 1.5 * faultrig.TICK_MS
    assert d["stale_before_hover"] and d["counters"]["stale_episodes"] >= 2
    # 1 s burst: hovering in offboard until the pilot, centred, held engage again
    assert d["state_before_engage"] == "FAILSAFE" and not d["left_offboard_in_1s_burst"]
    # 2.5 s burst: offboard stopped input_loss_s after the hover; off-centre engage refused
    assert 1000.0 <= d["offboard_stopped_after_hover_ms"] <= 1500.0
    assert not d["resumed_off_centre"]
    assert result["bad_setpoints"] == 0 and result["passed"], result


async def test_15_heavy_jitter_flies_on_assisted_without_input_loss():
    result = await faults.SCENARIOS["gcs_heavy_jitter"]()
    d = result["details"]
    assert d["states"] == ["OFFBOARD_ASSIST"] and d["stream"]["ok"]
    assert d["counters"]["lost_episodes"] == 0 and d["reordered"] > 0
    assert result["bad_setpoints"] == 0 and result["passed"], result


async def test_16_a_second_ground_station_is_dropped_counted_and_never_flown():
    result = await faults.SCENARIOS["gcs_second_station"]()
    d = result["details"]
    assert d["dropped"]["foreign_sender 254/190"] > 0
    assert d["dropped"]["foreign_sender 255/191"] > 0
    assert d["worst_stick_error"] <= 2e-3 and d["states"] == ["OFFBOARD_ASSIST"]
    assert result["bad_setpoints"] == 0 and result["passed"], result


async def test_17_invalid_and_out_of_range_values_never_a_bad_setpoint():
    result = await faults.SCENARIOS["gcs_malformed"]()
    d = result["details"]
    assert d["invalid_axes_flown_centred"] and d["counters"]["invalid_axis_messages"] > 0
    assert d["malformed_dropped"] > 0 and result["detect_ms"] is not None
    assert result["bad_setpoints"] == 0 and result["passed"], result
