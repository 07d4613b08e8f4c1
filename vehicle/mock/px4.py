"""PX4 flavour of the mock, after the PX4 v1.16 SIH capture:
modes, heartbeat, offboard rules, failsafes.

Heartbeat: type 2, autopilot 12; base_mode 29 disarmed (157 armed) in Hold/Takeoff/Land,
129 in Offboard; custom_mode = main_mode << 16 | sub_mode << 24. DO_SET_MODE is
acknowledged twice, as PX4 does. Offboard is refused unless a setpoint arrived in
the last 0.5 s; in Offboard, setpoints older than COM_OF_LOSS_T trigger COM_OBL_RC_ACT
(no RC here, so the manual choices fall back to Hold, as PX4 without RC).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.mock import controller as nav
from vehicle.mock.core import (
    ACCEPTED,
    DENIED,
    IGNORE_THRUST,
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
    PARAM_INT32,
    PARAM_REAL32,
    SEV_CRITICAL,
    SEV_INFO,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    AutopilotCore,
    Param,
    float_bits_from_int,
    int_from_float_bits,
)
from vehicle.state import RateSetpoint

# name -> (main_mode, sub_mode)
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "READY": (4, 1),
    "TAKEOFF": (4, 2),
    "HOLD": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
_MODE_BY_NUMBERS = {v: k for k, v in PX4_MODES.items()}
MANUAL_MODES = ("MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED")
OFFBOARD_FRESH_S = 0.5  # PX4 accepts Offboard only with a setpoint this recent
OBL_ACTIONS = {
    0: "POSCTL",
    1: "ALTCTL",
    2: "MANUAL",
    3: "RTL",
    4: "LAND",
    5: "HOLD",
    6: "HOLD",
    7: "DISARM",
}


def px4_custom_mode(mode: str) -> int:
    """The HEARTBEAT custom_mode of a PX4 mode name."""
    main, sub = PX4_MODES[mode]
    return (main << 16) | (sub << 24)


class Px4Autopilot(AutopilotCore):
    """PX4 v1.16 as seen from MAVSDK:
    streams at PX4's default rates, Commander's mode and arming rules.
    """

    flavour = "px4"
    mav_autopilot = mavlink.MAV_AUTOPILOT_PX4
    capabilities = 59647
    param_count = 908
    # msg id -> Hz, as in the capture (PX4's onboard/normal stream set)
    default_streams_hz = {
        0: 1.0,
        1: 5.0,
        24: 8.0,
        30: 100.0,
        31: 50.0,
        32: 30.0,
        33: 50.0,
        74: 10.0,
        105: 50.0,
        147: 0.5,
        230: 1.0,
        242: 0.5,
        245: 5.0,
        331: 30.0,
    }
    request_only = frozenset({148})

    def _init_params(self) -> None:
        for p in (
            Param("MIS_TAKEOFF_ALT", 2.5, PARAM_REAL32),
            Param("COM_OF_LOSS_T", 1.0, PARAM_REAL32),
            Param("COM_OBL_RC_ACT", 0, PARAM_INT32),
            Param("MPC_THR_HOVER", 0.49, PARAM_REAL32),
            Param("MPC_TKO_SPEED", 1.5, PARAM_REAL32),
            Param("MPC_LAND_SPEED", 0.7, PARAM_REAL32),
            Param("COM_DISARM_LAND", 2.0, PARAM_REAL32),
            Param("COM_DISARM_PRFLT", 10.0, PARAM_REAL32),
        ):
            self.params[p.name] = p

    def _build_generators(self):
        gens = super()._build_generators()
        gens[230] = self._msg_estimator_status
        gens[115] = self._msg_hil_state_quaternion  # SIH's ground truth, only when asked for
        return gens

    def _encode_param_value(self, p: Param) -> float:
        return float_bits_from_int(int(p.value)) if p.mav_type == PARAM_INT32 else float(p.value)

    def _decode_param_set(self, p: Param, raw: float, mav_type: int) -> float:
        if p.mav_type == PARAM_INT32:
            return float(int_from_float_bits(raw) if mav_type == PARAM_INT32 else int(raw))
        return float(raw)

    def _on_boot(self, now_s: float) -> None:
        self.mode = "HOLD"
        self.mode_entered_s = now_s
        self.failsafe_active = False

    @property
    def flight_mode(self) -> str:
        return self.mode

    def _accepts_setpoints(self) -> bool:
        return self.mode == "OFFBOARD"

    def enter_mode(self, mode: str) -> None:
        """Switch mode (no checks: callers have checked), capturing a hold point where needed."""
        if mode in ("HOLD", "POSCTL", "ALTCTL", "LAND", "RTL") or mode != self.mode:
            self.capture_hold()
        self.mode = mode
        self.mode_entered_s = self.now_s
        if mode != "OFFBOARD":
            self.failsafe_active = False

    # ---------------------------------------------------------------- commands
    def _cmd_set_mode(self, p: list[float]) -> None:
        base, main, sub = int(p[0]), int(p[1]), int(p[2]) if math.isfinite(p[2]) else 0
        cmd = mavlink.MAV_CMD_DO_SET_MODE
        if not base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self._ack_twice(cmd, DENIED)
            return
        if main != 4:
            sub = 0
        mode = _MODE_BY_NUMBERS.get((main, sub))
        result = self._mode_change_result(mode)
        if result == ACCEPTED:
            if mode != self.mode:
                self.enter_mode(mode)
        else:
            name = mode.capitalize() if mode else "mode"
            self.statustext(SEV_CRITICAL, f"Switching to {name} is currently not available\t")
        self._ack_twice(cmd, result)

    def _ack_twice(self, command: int, result: int) -> None:
        # PX4 answers DO_SET_MODE twice (Commander and the mavlink receiver), see the capture.
        self.ack(command, result)
        self.ack(command, result)

    def _mode_change_result(self, mode: str | None) -> int:
        if mode is None or mode in MANUAL_MODES or mode in ("MISSION", "READY"):
            return TEMPORARILY_REJECTED
        if mode == "OFFBOARD":
            fresh = self.now_s - self.last_setpoint_s <= OFFBOARD_FRESH_S
            if self.faults.refuse_offboard or not fresh:
                return TEMPORARILY_REJECTED
        if mode == "TAKEOFF" and (not self.armed or not self.estimator_ready):
            return TEMPORARILY_REJECTED
        if not self.estimator_ready and mode in ("HOLD", "LAND", "RTL", "OFFBOARD"):
            return TEMPORARILY_REJECTED
        return ACCEPTED

    def _cmd_arm(self, arm: bool, force: bool) -> None:
        cmd = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
        if arm:
            if self.armed:
                self.ack(cmd, ACCEPTED)
                return
            if not self.estimator_ready and not force:
                self.ack(cmd, TEMPORARILY_REJECTED)
                self.statustext(
                    SEV_CRITICAL, "Arming denied: Resolve system health failures first\t"
                )
                return
            self.set_armed(True)
            self.ack(cmd, ACCEPTED)
            self.statustext(SEV_INFO, "Armed by external command\t")
            return
        if not self.armed:
            self.ack(cmd, ACCEPTED)
            return
        if not self._on_ground() and not force:
            self.ack(cmd, DENIED)
            self.statustext(SEV_CRITICAL, "Disarming denied: not landed\t")
            return
        self.set_armed(False)
        self.ack(cmd, ACCEPTED)
        self.statustext(SEV_INFO, "Disarmed by external command\t")
        self.enter_mode("HOLD")

    def _cmd_takeoff(self, altitude_m: float) -> None:
        cmd = mavlink.MAV_CMD_NAV_TAKEOFF
        if not self.armed or not self.estimator_ready:
            self.ack(cmd, TEMPORARILY_REJECTED)
            return
        self.ack(cmd, ACCEPTED)
        if math.isfinite(altitude_m) and altitude_m > 0:
            target = float(altitude_m) - self.config.home_alt_m
        else:
            target = self.param("MIS_TAKEOFF_ALT")
            self.statustext(SEV_INFO, f"Using default takeoff altitude: {target:.1f} m\t")
        self.takeoff_target_m = max(target, 1.0)
        self.enter_mode("TAKEOFF")

    def _cmd_land(self) -> None:
        cmd = mavlink.MAV_CMD_NAV_LAND
        if not self.armed:
            self.ack(cmd, TEMPORARILY_REJECTED)
            return
        self.ack(cmd, ACCEPTED)
        self.statustext(SEV_INFO, "Landing at current position\t")
        self.enter_mode("LAND")

    def _cmd_rtl(self) -> None:
        cmd = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
        if not self.armed:
            self.ack(cmd, TEMPORARILY_REJECTED)
            return
        self.ack(cmd, ACCEPTED)
        self.enter_mode("RTL")

    # ---------------------------------------------------------------- runtime controls
    def rc_switch(self, mode: str = "POSCTL") -> None:
        """The pilot flips the RC mode switch: PX4 leaves Offboard for the selected mode at once."""
        if mode not in PX4_MODES:
            raise ValueError(f"mode must be one of {sorted(PX4_MODES)}, got {mode!r}")
        self.enter_mode(mode)

    # ---------------------------------------------------------------- flying
    def _control(self) -> RateSetpoint:
        s = self.state
        g = self.gains
        hover = self.hover_thrust
        mode = self.mode
        if mode == "OFFBOARD" and self.last_setpoint is not None and not self.failsafe_active:
            sp = self.last_setpoint
            p, q, r = self.setpoint_rates(sp)
            thrust = hover if sp.type_mask & IGNORE_THRUST else min(max(sp.thrust, 0.0), 1.0)
            return RateSetpoint(p, q, r, thrust)
        if mode == "TAKEOFF":
            target = np.array([self.hold_pos_ned[0], self.hold_pos_ned[1], -self.takeoff_target_m])
            return nav.position_control(
                s, target, self.hold_yaw_rad, hover, g, climb_limit_m_s=self.param("MPC_TKO_SPEED")
            )
        if mode == "LAND":
            speed = self.param("MPC_LAND_SPEED")
            vel = np.array([0.0, 0.0, speed])
            vel[:2] = g.pos_p * (self.hold_pos_ned[:2] - s.pos_ned_m[:2])
            yaw_rate = g.yaw_p * nav.wrap_pi(self.hold_yaw_rad - s.yaw_rad)
            return nav.velocity_control(s, vel, yaw_rate, hover, g)
        if mode == "RTL":
            target = np.array([0.0, 0.0, self.hold_pos_ned[2]])
            if math.hypot(*(s.pos_ned_m[:2])) < 0.5:
                self.enter_mode("LAND")
            return nav.position_control(s, target, self.hold_yaw_rad, hover, g)
        # HOLD, POSCTL, ALTCTL (sticks centred), and the Offboard failsafe fallback
        if self._on_ground() and mode == "HOLD":
            return RateSetpoint(0.0, 0.0, 0.0, 0.0)
        return nav.position_control(s, self.hold_pos_ned, self.hold_yaw_rad, hover, g)

    def _update_logic(self, now_s: float) -> None:
        alt = self.altitude_m()
        flying = self.armed and not self._on_ground()
        # landed state machine: 1 on ground -> 3 takeoff -> 2 in air -> 4 landing -> 1
        if not self.armed or (self._on_ground() and self.landed_for_s() > 0.3):
            if self.in_air:
                self.statustext(SEV_INFO, "Landing detected\t")
            self.in_air = False
            self.landed_state = LANDED_ON_GROUND
        elif flying and alt > 0.3:
            if not self.in_air:
                self.statustext(SEV_INFO, "Takeoff detected\t")
            self.in_air = True
        if self.in_air:
            self.landed_state = {"TAKEOFF": LANDED_TAKEOFF, "LAND": LANDED_LANDING}.get(
                self.mode, LANDED_IN_AIR
            )

        if self.mode == "TAKEOFF" and alt >= self.takeoff_target_m - 0.1:
            self.enter_mode("HOLD")
            self.hold_pos_ned[2] = -self.takeoff_target_m
        if self.mode == "OFFBOARD" and not self.failsafe_active:
            if now_s - self.last_setpoint_s > self.param("COM_OF_LOSS_T"):
                self._offboard_loss()
        # auto-disarm: COM_DISARM_LAND after landing, COM_DISARM_PRFLT if never took off
        if self.armed and not self.in_air:
            armed_for = now_s - self.armed_time_s
            landed_for = self.landed_for_s()
            if self._ever_flew_since_arm() and landed_for >= self.param("COM_DISARM_LAND"):
                self._auto_disarm("Disarmed by landing\t")
            elif not self._ever_flew_since_arm() and armed_for >= self.param("COM_DISARM_PRFLT"):
                self._auto_disarm("Disarmed by auto preflight disarming\t")
        if self.in_air:
            self._flew_since_arm = True

    def _ever_flew_since_arm(self) -> bool:
        return getattr(self, "_flew_since_arm", False)

    def set_armed(self, armed: bool) -> None:
        super().set_armed(armed)
        self._flew_since_arm = False

    def _auto_disarm(self, text: str) -> None:
        self.set_armed(False)
        self.statustext(SEV_INFO, text)
        self.enter_mode("HOLD")

    def _offboard_loss(self) -> None:
        action = OBL_ACTIONS.get(int(self.param("COM_OBL_RC_ACT")), "HOLD")
        if action in MANUAL_MODES:
            action = "HOLD"  # no RC on this vehicle: PX4 falls back to Hold
        self.statustext(SEV_WARNING, "Failsafe activated: offboard control lost\t")
        if action == "DISARM":
            self.set_armed(False)
            self.enter_mode("HOLD")
        else:
            self.enter_mode(action)
        self.statustext(SEV_INFO, f"Failsafe mode: {action.capitalize()}\t")

    # ---------------------------------------------------------------- telemetry
    def _msg_heartbeat(self, now_s: float):
        mode = self.mode
        if mode == "OFFBOARD":
            base = 1
        elif mode in ("POSCTL",):
            base = 89
        elif mode in ("ALTCTL", "STABILIZED", "MANUAL", "ACRO"):
            base = 81
        else:
            base = 29
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if not self.estimator_ready:
            status = mavlink.MAV_STATE_UNINIT
        else:
            status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        return self._mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, self.mav_autopilot, base, px4_custom_mode(mode), status, 3
        )

    def _msg_sys_status(self, now_s: float):
        if self.estimator_ready:
            present, enabled, health = 50348079, 50413615, 320915519
        else:
            present, enabled, health = 50348047, 50413583, 52463679
        mv = self._battery_voltage_mv()
        return self._mav.sys_status_encode(
            present, enabled, health, 117, mv, -100, 96, 0, 0, 0, 0, 0, 0, 0, 0, 1
        )

    def _msg_estimator_status(self, now_s: float):
        flags = 895 if self.estimator_ready else 229
        return self._mav.estimator_status_encode(
            int((now_s - self.boot_time_s) * 1e6),
            flags,
            0.09,
            0.03,
            0.02,
            0.14,
            float("nan"),
            float("nan"),
            0.29,
            0.30,
        )

    def _msg_autopilot_version(self, now_s: float):
        return self._mav.autopilot_version_encode(
            self.capabilities,
            17826047,
            17826047,
            101854463,
            1,
            [0, 0, 0, 142, 24, 75, 96, 133],
            [0, 0, 0, 142, 24, 75, 96, 133],
            [0] * 8,
            0,
            0,
            5283920058631409231,
            [0] * 18,
        )
