"""ArduCopter flavour of the mock, after the ArduCopter 4.7-dev SITL capture.

HEARTBEAT autopilot 3; custom_mode STABILIZE 0, ALT_HOLD 2, GUIDED 4, LOITER 5, RTL 6,
LAND 9, BRAKE 17; base_mode 81/89 disarmed (209/217 armed), the GUIDED flag clear in
STABILIZE and while GUIDED flies attitude targets. Nothing is streamed until asked
(SET_MESSAGE_INTERVAL). GUIDED takes SET_ATTITUDE_TARGET (ignored silently in other
modes); the thrust field is a climb-rate demand (0.5 holds; (t - 0.5) * 2 * WPNAV_SPEED_UP
or _DN) unless GUID_OPTIONS bit 3 (8) makes it raw throttle; after GUID_TIMEOUT without
targets the vehicle levels and holds altitude. Arming is refused in BRAKE and LAND and
before the position estimate is ready; LAND disarms on touchdown.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.dynamics import QuadrotorParams
from vehicle.mock import controller as nav
from vehicle.mock.core import (
    ACCEPTED,
    FAILED,
    IGNORE_THRUST,
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
    PARAM_INT8,
    PARAM_INT32,
    PARAM_REAL32,
    SEV_CRITICAL,
    SEV_INFO,
    UNSUPPORTED,
    AutopilotCore,
    Param,
)
from vehicle.mock.record import ReceivedSetpoint
from vehicle.state import RateSetpoint

AP_MODES: dict[str, int] = {
    "STABILIZE": 0,
    "ALT_HOLD": 2,
    "GUIDED": 4,
    "LOITER": 5,
    "RTL": 6,
    "LAND": 9,
    "BRAKE": 17,
}
_MODE_BY_NUMBER = {v: k for k, v in AP_MODES.items()}
ARMABLE_MODES = ("STABILIZE", "ALT_HOLD", "GUIDED", "LOITER")
GUID_OPTION_THRUST_IS_THROTTLE = 8


class ArduCopterAutopilot(AutopilotCore):
    """ArduCopter SITL as MAVSDK sees it over TCP."""

    flavour = "ardupilot"
    mav_autopilot = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    capabilities = 64495
    param_count = 1349
    default_streams_hz = {0: 1.0}  # stream rates 0: only the heartbeat until asked
    request_only = frozenset({148})

    def _init_params(self) -> None:
        for p in (
            Param("GUID_OPTIONS", 0, PARAM_INT32),
            Param("GUID_TIMEOUT", 3.0, PARAM_REAL32),
            Param("WPNAV_SPEED_UP", 250.0, PARAM_REAL32),
            Param("WPNAV_SPEED_DN", 150.0, PARAM_REAL32),
            Param("MOT_THST_HOVER", 0.39, PARAM_REAL32),
            Param("DISARM_DELAY", 10, PARAM_INT8),
            Param("FS_GCS_ENABLE", 0, PARAM_INT8),
            Param("LAND_SPEED", 50.0, PARAM_REAL32),
            Param("PILOT_TKOFF_ALT", 0.0, PARAM_REAL32),
        ):
            self.params[p.name] = p

    def dynamics_params(self) -> QuadrotorParams:
        """SITL's quad as its step capture shows it: ``QuadrotorParams.arducopter_sitl()`` (drag,
        roll/pitch/yaw response with the yaw overshoot; see docs/vehicle-math.md)."""
        return dataclasses.replace(
            QuadrotorParams.arducopter_sitl(), physics_hz=max(self.config.physics_hz, 200.0)
        )

    def _build_generators(self):
        gens = super()._build_generators()
        gens[193] = self._msg_ekf_status_report
        gens[108] = self._msg_sim_state  # SITL's ground truth, only when asked for
        del gens[331]  # ArduCopter does not send ODOMETRY over this link
        del gens[105]
        return gens

    def _param_index(self, index: int) -> int:
        return 65535  # ArduPilot answers by-name reads with index 65535, as in the capture

    def _on_boot(self, now_s: float) -> None:
        self.mode = "STABILIZE"
        self.guided_angle = False  # GUIDED flying attitude targets
        self.guided_timed_out = False

    @property
    def flight_mode(self) -> str:
        return self.mode

    def _accepts_setpoints(self) -> bool:
        return self.mode == "GUIDED" and self.armed

    def _on_setpoint(self, item: ReceivedSetpoint) -> None:
        if self._accepts_setpoints():
            self.guided_angle = True
            self.guided_timed_out = False
        else:
            self.last_setpoint = None  # ignored silently outside GUIDED

    def enter_mode(self, mode: str) -> None:
        """Switch mode and capture the hold point."""
        self.capture_hold()
        changed = mode != self.mode
        self.mode = mode
        self.guided_angle = False
        self.guided_timed_out = False
        self.last_setpoint = None
        if changed:  # ArduCopter announces a mode change with an immediate HEARTBEAT
            self.send(self._msg_heartbeat(self.now_s))

    # ---------------------------------------------------------------- commands
    def _cmd_set_mode(self, p: list[float]) -> None:
        cmd = mavlink.MAV_CMD_DO_SET_MODE
        base = int(p[0])
        mode = (
            _MODE_BY_NUMBER.get(int(p[1]))
            if base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            else None
        )
        if mode is None:
            self.ack(cmd, UNSUPPORTED)
            return
        if mode == "GUIDED" and self.faults.refuse_offboard:
            self.ack(cmd, FAILED)
            return
        if mode in ("GUIDED", "LOITER", "BRAKE", "RTL") and not self.estimator_ready:
            self.ack(cmd, FAILED)
            return
        if mode != self.mode:
            self.enter_mode(mode)
        self.ack(cmd, ACCEPTED)

    def _cmd_arm(self, arm: bool, force: bool) -> None:
        cmd = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
        if arm:
            if self.armed:
                self.ack(cmd, ACCEPTED)
                return
            if not force:
                reason = None
                if self.mode not in ARMABLE_MODES:
                    reason = f"Arm: {self.mode} mode not armable"
                elif not self.estimator_ready:
                    reason = "Arm: Need Position Estimate"
                if reason is not None:
                    self.ack(cmd, FAILED)
                    self.statustext(SEV_CRITICAL, reason)
                    return
            self.set_armed(True)
            self.ack(cmd, ACCEPTED)
            self.statustext(SEV_INFO, "Arming motors")
            return
        if not self.armed:
            self.ack(cmd, ACCEPTED)
            return
        if not self._on_ground() and not force:
            self.ack(cmd, FAILED)
            return
        self._disarm()
        self.ack(cmd, ACCEPTED)

    def _disarm(self) -> None:
        self.set_armed(False)
        self.statustext(SEV_INFO, "Disarming motors")

    def _cmd_takeoff(self, altitude_m: float) -> None:
        cmd = mavlink.MAV_CMD_NAV_TAKEOFF
        if self.mode != "GUIDED" or not self.armed or self.in_air:
            self.ack(cmd, FAILED)
            return
        alt = altitude_m if math.isfinite(altitude_m) and altitude_m > 0 else 2.5
        self.takeoff_target_m = float(alt)
        self.taking_off = True
        self.capture_hold()
        self.ack(cmd, ACCEPTED)

    def _cmd_land(self) -> None:
        self.ack(mavlink.MAV_CMD_NAV_LAND, ACCEPTED)
        if self.mode != "LAND":
            self.enter_mode("LAND")

    def _cmd_rtl(self) -> None:
        self.ack(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, ACCEPTED)
        self.enter_mode("RTL")

    def rc_switch(self, mode: str = "LOITER") -> None:
        """The pilot flips the RC mode switch out of GUIDED."""
        if mode not in AP_MODES:
            raise ValueError(f"mode must be one of {sorted(AP_MODES)}, got {mode!r}")
        self.enter_mode(mode)

    # ---------------------------------------------------------------- flying
    def _throttle_to_collective(self, throttle: float) -> float:
        # The mock airframe hovers at its own hover thrust; map MOT_THST_HOVER onto it.
        return min(max(throttle, 0.0), 1.0) * self.hover_thrust / self.param("MOT_THST_HOVER")

    def _control(self) -> RateSetpoint:
        s, g, hover = self.state, self.gains, self.hover_thrust
        mode = self.mode
        if mode == "GUIDED":
            if getattr(self, "taking_off", False):
                target = np.array(
                    [self.hold_pos_ned[0], self.hold_pos_ned[1], -self.takeoff_target_m]
                )
                return nav.position_control(
                    s, target, self.hold_yaw_rad, hover, g, climb_limit_m_s=1.0
                )
            if self.guided_angle and self.last_setpoint is not None and not self.guided_timed_out:
                return self._guided_attitude(self.last_setpoint)
            if self.guided_timed_out:
                # GUID_TIMEOUT: level, no yaw, hold altitude (climb rate 0)
                p, q, r = nav.attitude_to_rates(s, 0.0, 0.0, 0.0, g)
                return RateSetpoint(p, q, r, nav.climb_rate_thrust(s, 0.0, hover, g))
            if self._on_ground():
                return RateSetpoint(0.0, 0.0, 0.0, 0.0)
            return nav.position_control(s, self.hold_pos_ned, self.hold_yaw_rad, hover, g)
        if mode == "LAND":
            speed = self.param("LAND_SPEED") / 100.0 if self.altitude_m() < 10.0 else 1.5
            vel = np.array([0.0, 0.0, speed])
            vel[:2] = g.pos_p * (self.hold_pos_ned[:2] - s.pos_ned_m[:2])
            return nav.velocity_control(s, vel, 0.0, hover, g)
        if mode == "RTL":
            target = np.array([0.0, 0.0, min(self.hold_pos_ned[2], -15.0)])
            if math.hypot(*(s.pos_ned_m[:2])) < 0.5:
                self.enter_mode("LAND")
            return nav.position_control(s, target, self.hold_yaw_rad, hover, g)
        if self._on_ground():
            return RateSetpoint(0.0, 0.0, 0.0, 0.0)
        # BRAKE, LOITER, ALT_HOLD, STABILIZE with centred sticks: stop and hold
        return nav.position_control(s, self.hold_pos_ned, self.hold_yaw_rad, hover, g)

    def _guided_attitude(self, sp: ReceivedSetpoint) -> RateSetpoint:
        s, g, hover = self.state, self.gains, self.hover_thrust
        p, q, r = self.setpoint_rates(sp)
        if sp.type_mask & IGNORE_THRUST:
            thrust = nav.climb_rate_thrust(s, 0.0, hover, g)
        elif int(self.param("GUID_OPTIONS")) & GUID_OPTION_THRUST_IS_THROTTLE:
            thrust = self._throttle_to_collective(sp.thrust)
        else:
            t = min(max(sp.thrust, 0.0), 1.0)
            speed = self.param("WPNAV_SPEED_UP") if t >= 0.5 else self.param("WPNAV_SPEED_DN")
            climb_m_s = (t - 0.5) * 2.0 * speed / 100.0
            thrust = nav.climb_rate_thrust(s, climb_m_s, hover, g)
        return RateSetpoint(p, q, r, thrust)

    def _update_logic(self, now_s: float) -> None:
        alt = self.altitude_m()
        if not self.armed or (self._on_ground() and self.landed_for_s() > 0.3):
            self.in_air = False
            self.landed_state = LANDED_ON_GROUND
        elif self.armed and not self._on_ground() and alt > 0.3:
            self.in_air = True
        if self.in_air:
            if self.mode == "LAND":
                self.landed_state = LANDED_LANDING
            elif getattr(self, "taking_off", False):
                self.landed_state = LANDED_TAKEOFF
            else:
                self.landed_state = LANDED_IN_AIR
        if getattr(self, "taking_off", False) and (
            alt >= self.takeoff_target_m - 0.15 or self.mode != "GUIDED"
        ):
            self.taking_off = False
            self.capture_hold()
        if self.mode == "GUIDED" and self.guided_angle and not self.guided_timed_out:
            if now_s - self.last_setpoint_s > self.param("GUID_TIMEOUT"):
                self.guided_timed_out = True
        if self.armed and not self.in_air:
            if self.mode == "LAND" and self.landed_for_s() > 0.4:
                self._disarm()  # LAND disarms on touchdown
            elif self.landed_for_s() >= self.param(
                "DISARM_DELAY"
            ) and now_s - self.armed_time_s >= self.param("DISARM_DELAY"):
                self._disarm()

    def set_armed(self, armed: bool) -> None:
        super().set_armed(armed)
        self.taking_off = False

    # ---------------------------------------------------------------- telemetry
    def _msg_heartbeat(self, now_s: float):
        guided_flag = self.mode in ("GUIDED", "BRAKE", "LAND", "LOITER", "RTL") and not (
            self.mode == "GUIDED" and self.guided_angle
        )
        base = 81 | (mavlink.MAV_MODE_FLAG_GUIDED_ENABLED if guided_flag else 0)
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if now_s - self.boot_time_s < min(self.config.ekf_ready_s, 2.0):
            status = mavlink.MAV_STATE_BOOT
        elif self.armed and self.in_air:
            status = mavlink.MAV_STATE_ACTIVE
        else:
            status = mavlink.MAV_STATE_STANDBY
        return self._mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, self.mav_autopilot, base, AP_MODES[self.mode], status, 3
        )

    def _msg_sys_status(self, now_s: float):
        if self.estimator_ready:
            present, enabled, health = 1399979055, 1398930479, 1467087919
        else:
            present, enabled, health = 1399979055, 1380031535, 1196530735
        mv = int(self.config.battery_cells * 4200) if self.config.battery_cells else 12600
        return self._mav.sys_status_encode(
            present, enabled, health, 0, mv, 0, 100, 0, 0, 0, 0, 0, 0, 0, 0, 0
        )

    def _msg_ekf_status_report(self, now_s: float):
        flags = 831 if self.estimator_ready else 167
        return self._mav.ekf_status_report_encode(flags, 0.0, 0.0024, 0.0003, 0.045, 0.0, 0.0)

    def _gps_fix_type(self) -> int:
        return 6

    def _vtol_state(self) -> int:
        return 3

    def _msg_battery_status(self, now_s: float):
        mv = int(self.config.battery_cells * 4200)
        return self._mav.battery_status_encode(
            0, 0, 0, 32767, [mv] + [65535] * 9, 0, 0, 0, 100, 0, 1, [0] * 4, 0, 0
        )

    def _msg_autopilot_version(self, now_s: float):
        return self._mav.autopilot_version_encode(
            self.capabilities,
            67567616,
            0,
            0,
            0,
            [99, 52, 101, 49, 57, 48, 54, 101],
            [0] * 8,
            [0] * 8,
            0,
            0,
            0,
            [51, 100, 49, 50, 49, 57, 99, 55, 99, 52, 99, 53, 52, 48, 52, 97, 97, 0],
        )
