"""The flavour-independent part of the mock autopilot:
physics, parameters, streams, commands, telemetry.

`AutopilotCore` is driven by its owner with explicit times (`handle(msg, now_s)`,
`step(dt_s, now_s)`, `emit_due(now_s)`), so tests can run it on a simulated clock;
`vehicle.mock.runner.MockAutopilot` runs it on the real clock with a socket.
Encoded packets wait in `outbox` until the runner hands them to the radio.
PX4 and ArduCopter specifics live in `px4.py` and `ardupilot.py`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.dynamics import Quadrotor, QuadrotorParams
from vehicle.estimate import EstimateErrorParams, EstimateErrors
from vehicle.mock import controller as nav
from vehicle.mock.config import MockConfig
from vehicle.mock.faults import FaultState
from vehicle.mock.record import ReceivedSetpoint, ReceivedText, SetpointRecord
from vehicle.state import RateSetpoint, euler_to_quaternion, quaternion_to_euler

EARTH_RADIUS_M = 6_378_137.0

# MAV_RESULT
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
# MAV_LANDED_STATE
LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 1, 2, 3, 4
# MAV_SEVERITY
SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 4, 5, 6

# SET_ATTITUDE_TARGET type_mask bits
IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_YAW_RATE, IGNORE_THRUST, IGNORE_ATTITUDE = (
    1,
    2,
    4,
    64,
    128,
)

# MAV_PARAM_TYPE
PARAM_INT8, PARAM_INT32, PARAM_REAL32 = 2, 6, 9


class Param:
    """One autopilot parameter: name, value, MAVLink type."""

    __slots__ = ("name", "value", "mav_type")

    def __init__(self, name: str, value: float, mav_type: int) -> None:
        self.name, self.value, self.mav_type = name, value, mav_type


class AutopilotCore:
    """State shared by both flavours;
    subclasses define modes, the heartbeat and command semantics.
    """

    flavour = ""
    mav_autopilot = 0
    capabilities = 0
    param_count = 0
    default_streams_hz: dict[int, float] = {}
    request_only: frozenset[int] = frozenset()

    def __init__(
        self, config: MockConfig, faults: FaultState, record: SetpointRecord, now_s: float
    ) -> None:
        self.config = config
        self.faults = faults
        self.record = record
        self.outbox: list[bytes] = []
        self.sent_counts: dict[str, int] = {}
        self.status_texts: list[tuple[float, int, str]] = []
        # what the companion side sent us: its STATUSTEXTs and how its heartbeats introduce it
        self.received_texts: list[ReceivedText] = []
        self.peer_heartbeats: dict[tuple[int, int], int] = {}  # (system, component) -> MAV_TYPE
        self.gains = nav.HoldGains()
        self.params: dict[str, Param] = {}
        self._init_params()
        self._mav = mavlink.MAVLink(
            None, srcSystem=config.system_id, srcComponent=config.component_id
        )
        self.vehicle = Quadrotor(self.dynamics_params())
        self.estimate = EstimateErrors(self.estimate_params(), seed=config.seed)
        self.hover_thrust = float(self.vehicle.params.hover_thrust)
        self.boot_count = 0
        self.last_gcs_heartbeat_s: float | None = None
        self.gcs_address = (245, 190)
        self._generators: dict[int, Callable[[float], object]] = self._build_generators()
        self.boot(now_s)

    def dynamics_params(self) -> QuadrotorParams:
        """The airframe and rate loop this flavour flies (PX4: the SIH calibration)."""
        return QuadrotorParams(physics_hz=max(self.config.physics_hz, 200.0))

    def estimate_params(self) -> EstimateErrorParams:
        """How far the streamed estimate strays from the truth: ``config.estimate_errors``
        (the truth by default; ``px4_ekf2`` streams what PX4's EKF2 on SIH reports)."""
        return EstimateErrorParams.from_mapping({"preset": self.config.estimate_errors})

    # ------------------------------------------------------------------ lifecycle
    def boot(self, now_s: float) -> None:
        """(Re)start: new boot time, disarmed on the ground at home, default mode and streams."""
        self.boot_count += 1
        self.boot_time_s = now_s
        self.now_s = now_s
        self.armed = False
        self.armed_time_s = -1.0
        self.in_air = False
        self.landed_state = LANDED_ON_GROUND
        self.landed_since_s: float | None = now_s
        self.takeoff_target_m = 0.0
        self.hold_pos_ned = np.zeros(3)
        self.hold_yaw_rad = 0.0
        self.last_setpoint_s = -1e9
        self.last_setpoint: ReceivedSetpoint | None = None
        self.vehicle.reset(pos_ned_m=(0.0, 0.0, 0.0), yaw_rad=0.0, armed=False)
        self.estimate.reset()
        self._state = self.vehicle.state
        self.intervals_s: dict[int, float] = {
            mid: 1.0 / hz for mid, hz in self.default_streams_hz.items() if hz > 0
        }
        self._next_due: dict[int, float] = {mid: now_s for mid in self.intervals_s}
        self._on_boot(now_s)

    def _on_boot(self, now_s: float) -> None:
        """Flavour hook: default mode after boot."""
        raise NotImplementedError

    # ------------------------------------------------------------------ helpers
    @property
    def state(self):
        """The latest state estimate (a `VehicleState`, refreshed every physics step): the
        truth plus the estimator's errors (``estimate_params``); what the streams report and
        the mock's own Hold / Takeoff / Land fly on, as on the real autopilot."""
        return self._state

    @property
    def true_state(self):
        """The simulated vehicle's true state (no estimator error)."""
        return self.vehicle.state

    def _quaternion_wxyz(self) -> tuple[float, float, float, float]:
        """The estimated attitude as a quaternion (the truth's own when there is no error)."""
        if not self.estimate.params.active:
            return self.vehicle.quaternion_wxyz
        s = self._state
        return euler_to_quaternion(s.roll_rad, s.pitch_rad, s.yaw_rad)

    @property
    def time_boot_ms(self) -> int:
        """Milliseconds since (re)boot."""
        return int((self.now_s - self.boot_time_s) * 1000.0)

    @property
    def estimator_ready(self) -> bool:
        """True once the position estimate is usable (config.ekf_ready_s after boot)."""
        return self.now_s - self.boot_time_s >= self.config.ekf_ready_s

    def altitude_m(self) -> float:
        """Height above home, metres up."""
        return -float(self.state.pos_ned_m[2])

    def send(self, msg) -> None:
        """Encode one message into the outbox."""
        self.outbox.append(msg.pack(self._mav))
        name = msg.get_type()
        self.sent_counts[name] = self.sent_counts.get(name, 0) + 1

    def ack(self, command: int, result: int) -> None:
        """COMMAND_ACK to the GCS."""
        self.send(self._mav.command_ack_encode(command, result, 0, 0, *self.gcs_address))

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT (and remember it for tests)."""
        self.status_texts.append((self.now_s, severity, text))
        if len(self.status_texts) > 1000:  # bounded for long soaks
            del self.status_texts[:-500]
        self.send(self._mav.statustext_encode(severity, text.encode()[:50]))

    def set_armed(self, armed: bool) -> None:
        """Arm or disarm the motors."""
        self.armed = armed
        self.armed_time_s = self.now_s if armed else -1.0
        self.vehicle.armed = armed

    def capture_hold(self) -> None:
        """Hold here: the current position and heading become the navigator's target."""
        self.hold_pos_ned = np.array(self.state.pos_ned_m, dtype=float)
        self.hold_yaw_rad = float(self.state.yaw_rad)

    # ------------------------------------------------------------------ parameters
    def _init_params(self) -> None:
        raise NotImplementedError

    def param(self, name: str) -> float:
        """A parameter's current value."""
        return self.params[name].value

    def set_param(self, name: str, value: float) -> None:
        """Set a parameter directly (tests and runtime controls); ValueError for unknown names."""
        if name not in self.params:
            raise ValueError(f"unknown parameter {name!r}; known: {sorted(self.params)}")
        p = self.params[name]
        p.value = float(int(value)) if p.mav_type in (PARAM_INT8, PARAM_INT32) else float(value)

    def _encode_param_value(self, p: Param) -> float:
        return float(p.value)

    def _decode_param_set(self, p: Param, raw: float, mav_type: int) -> float:
        return float(raw)

    def _send_param(self, p: Param) -> None:
        index = sorted(self.params).index(p.name)
        self.send(
            self._mav.param_value_encode(
                p.name.encode(),
                self._encode_param_value(p),
                p.mav_type,
                self.param_count,
                self._param_index(index),
            )
        )

    def _param_index(self, index: int) -> int:
        return index

    def _handle_param_request_read(self, msg) -> None:
        name = (
            msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
        )
        if msg.param_index >= 0 and not name:
            names = sorted(self.params)
            if msg.param_index < len(names):
                self._send_param(self.params[names[msg.param_index]])
            return
        p = self.params.get(name)
        if p is not None:
            self._send_param(p)

    def _handle_param_request_list(self, msg) -> None:
        for name in sorted(self.params):
            self._send_param(self.params[name])

    def _handle_param_set(self, msg) -> None:
        name = (
            msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else msg.param_id.decode()
        )
        p = self.params.get(name)
        if p is None:
            return  # real autopilots stay silent for unknown names
        p.value = self._decode_param_set(p, msg.param_value, msg.param_type)
        self._send_param(p)

    # ------------------------------------------------------------------ inputs
    def handle(self, msg, now_s: float) -> None:
        """React to one message from the GCS."""
        self.now_s = now_s
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            self.last_gcs_heartbeat_s = now_s
            self.gcs_address = (msg.get_srcSystem(), msg.get_srcComponent())
            self.peer_heartbeats[self.gcs_address] = int(msg.type)
            return
        if kind == "STATUSTEXT":
            self._record_text(msg, now_s)
            return
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.config.system_id):
            return
        if kind == "SET_ATTITUDE_TARGET":
            self._handle_attitude_target(msg, now_s)
        elif kind == "COMMAND_LONG":
            self.gcs_address = (msg.get_srcSystem(), msg.get_srcComponent())
            if msg.target_component not in (0, self.config.component_id):
                return
            self._handle_command(
                msg.command,
                [
                    msg.param1,
                    msg.param2,
                    msg.param3,
                    msg.param4,
                    msg.param5,
                    msg.param6,
                    msg.param7,
                ],
            )
        elif kind == "COMMAND_INT":
            self.gcs_address = (msg.get_srcSystem(), msg.get_srcComponent())
            self._handle_command(
                msg.command, [msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z]
            )
        elif kind == "TIMESYNC":
            if msg.tc1 == 0:  # a request: answer with our clock, echoing theirs
                self.send(self._mav.timesync_encode(int((now_s - self.boot_time_s) * 1e9), msg.ts1))
        elif kind == "PARAM_REQUEST_READ":
            self._handle_param_request_read(msg)
        elif kind == "PARAM_REQUEST_LIST":
            self._handle_param_request_list(msg)
        elif kind == "PARAM_SET":
            self._handle_param_set(msg)

    def _record_text(self, msg, now_s: float) -> None:
        """Remember a STATUSTEXT from the companion (a real autopilot would forward it to the
        ground station, given forwarding on that link); bounded for long soaks."""
        text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
        self.received_texts.append(
            ReceivedText(
                now_s,
                msg.get_srcSystem(),
                msg.get_srcComponent(),
                int(msg.severity),
                text.rstrip("\x00"),
            )
        )
        if len(self.received_texts) > 10_000:
            del self.received_texts[:-5_000]

    def _handle_attitude_target(self, msg, now_s: float) -> None:
        mask = int(msg.type_mask)
        rates = [msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate]
        values = [*rates, msg.thrust, *msg.q]
        finite = all(math.isfinite(v) for v in values)
        honoured = finite and self._accepts_setpoints()
        item = ReceivedSetpoint(
            recv_time_s=now_s,
            time_boot_ms=int(msg.time_boot_ms),
            type_mask=mask,
            roll_rate_rad_s=float(rates[0]),
            pitch_rate_rad_s=float(rates[1]),
            yaw_rate_rad_s=float(rates[2]),
            thrust=float(msg.thrust),
            flight_mode=self.flight_mode,
            honoured=honoured,
        )
        self.record.append(item)
        if not finite:
            return
        self.last_setpoint_s = now_s
        self.last_setpoint = item
        self._last_setpoint_q = tuple(float(v) for v in msg.q)
        self._on_setpoint(item)

    def _on_setpoint(self, item: ReceivedSetpoint) -> None:
        """Flavour hook: a finite setpoint arrived."""

    def _accepts_setpoints(self) -> bool:
        raise NotImplementedError

    def setpoint_rates(self, item: ReceivedSetpoint) -> tuple[float, float, float]:
        """Body rates a setpoint asks for:
        given rates, or a P loop on its attitude when bit 128 is clear.
        """
        mask = item.type_mask
        if not mask & IGNORE_ATTITUDE:
            q = self._last_setpoint_q
            if abs(sum(v * v for v in q) - 1.0) < 0.1:
                roll_t, pitch_t, yaw_t = quaternion_to_euler(q)
                yaw_rate = self.gains.yaw_p * nav.wrap_pi(yaw_t - self.state.yaw_rad)
                return nav.attitude_to_rates(self.state, roll_t, pitch_t, yaw_rate, self.gains)
        p = 0.0 if mask & IGNORE_ROLL_RATE else item.roll_rate_rad_s
        q_ = 0.0 if mask & IGNORE_PITCH_RATE else item.pitch_rate_rad_s
        r = 0.0 if mask & IGNORE_YAW_RATE else item.yaw_rate_rad_s
        return p, q_, r

    def _handle_command(self, command: int, p: list[float]) -> None:
        if command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            self._cmd_request_message(int(p[0]))
        elif command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._cmd_set_message_interval(int(p[0]), p[1])
        elif command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            self._cmd_arm(p[0] >= 0.5, int(p[1]) == 21196 if math.isfinite(p[1]) else False)
        elif command == mavlink.MAV_CMD_NAV_TAKEOFF:
            self._cmd_takeoff(p[6])
        elif command == mavlink.MAV_CMD_NAV_LAND:
            self._cmd_land()
        elif command == mavlink.MAV_CMD_DO_SET_MODE:
            self._cmd_set_mode(p)
        elif command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._cmd_rtl()
        elif command == mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and int(p[0]) == 1:
            self.ack(command, ACCEPTED)
            self.boot(self.now_s)
        else:
            self.ack(command, UNSUPPORTED)

    def _cmd_request_message(self, msg_id: int) -> None:
        gen = self._generators.get(msg_id)
        if gen is None:
            self.ack(mavlink.MAV_CMD_REQUEST_MESSAGE, UNSUPPORTED)
            return
        self._reply_request_message(msg_id, gen)

    def _reply_request_message(self, msg_id: int, gen) -> None:
        self.send(gen(self.now_s))
        self.ack(mavlink.MAV_CMD_REQUEST_MESSAGE, ACCEPTED)

    def _cmd_set_message_interval(self, msg_id: int, interval_us: float) -> None:
        if msg_id not in self._generators or msg_id in self.request_only:
            self.ack(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, FAILED)
            return
        if not math.isfinite(interval_us) or interval_us < 0:
            self.intervals_s.pop(msg_id, None)  # -1: stop
        elif interval_us == 0:
            hz = self.default_streams_hz.get(msg_id, 0.0)
            if hz > 0:
                self.intervals_s[msg_id] = 1.0 / hz
            else:
                self.intervals_s.pop(msg_id, None)
        else:
            self.intervals_s[msg_id] = max(interval_us * 1e-6, 0.002)
            self._next_due[msg_id] = self.now_s
        self.ack(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, ACCEPTED)

    def _cmd_arm(self, arm: bool, force: bool) -> None:
        raise NotImplementedError

    def _cmd_takeoff(self, altitude_m: float) -> None:
        raise NotImplementedError

    def _cmd_land(self) -> None:
        raise NotImplementedError

    def _cmd_set_mode(self, p: list[float]) -> None:
        raise NotImplementedError

    def _cmd_rtl(self) -> None:
        self.ack(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, UNSUPPORTED)

    # ------------------------------------------------------------------ time
    def step(self, dt_s: float, now_s: float) -> None:
        """Advance physics and the autopilot's logic by dt_s, ending at now_s."""
        self.now_s = now_s
        sp = self._control() if self.armed else RateSetpoint(0.0, 0.0, 0.0, 0.0)
        self.vehicle.advance(sp, dt_s)
        truth = self.vehicle.state
        self.estimate.advance(truth.yaw_rad, dt_s, airborne=self.armed and not self.vehicle.landed)
        self._state = self.estimate.apply(truth)
        self._update_landed(now_s)
        self._update_logic(now_s)

    def _control(self) -> RateSetpoint:
        raise NotImplementedError

    def _update_logic(self, now_s: float) -> None:
        raise NotImplementedError

    def _on_ground(self) -> bool:
        return self.vehicle.landed

    def _update_landed(self, now_s: float) -> None:
        on_ground = self._on_ground() or not self.armed
        if on_ground:
            if self.landed_since_s is None:
                self.landed_since_s = now_s
        else:
            self.landed_since_s = None

    def landed_for_s(self) -> float:
        """How long the vehicle has been resting on the ground (0 while flying)."""
        return 0.0 if self.landed_since_s is None else self.now_s - self.landed_since_s

    def emit_due(self, now_s: float) -> None:
        """Put every stream whose time has come into the outbox."""
        self.now_s = now_s
        for msg_id, interval in self.intervals_s.items():
            due = self._next_due.get(msg_id, now_s)
            if now_s >= due:
                self.send(self._generators[msg_id](now_s))
                nxt = due + interval
                self._next_due[msg_id] = nxt if nxt > now_s else now_s + interval

    def next_emit_s(self) -> float:
        """When the next stream is due."""
        return min(
            (self._next_due.get(m, self.now_s) for m in self.intervals_s), default=self.now_s + 1.0
        )

    # ------------------------------------------------------------------ telemetry
    @property
    def flight_mode(self) -> str:
        """The autopilot's mode name (PX4: HOLD, OFFBOARD...; ArduCopter: GUIDED, BRAKE...)."""
        raise NotImplementedError

    def _build_generators(self) -> dict[int, Callable[[float], object]]:
        return {
            0: self._msg_heartbeat,
            1: self._msg_sys_status,
            24: self._msg_gps_raw_int,
            30: self._msg_attitude,
            31: self._msg_attitude_quaternion,
            32: self._msg_local_position_ned,
            33: self._msg_global_position_int,
            49: self._msg_gps_global_origin,
            74: self._msg_vfr_hud,
            105: self._msg_highres_imu,
            147: self._msg_battery_status,
            148: self._msg_autopilot_version,
            242: self._msg_home_position,
            245: self._msg_extended_sys_state,
            331: self._msg_odometry,
        }

    def _msg_heartbeat(self, now_s: float):
        raise NotImplementedError

    def _msg_sys_status(self, now_s: float):
        raise NotImplementedError

    def _msg_autopilot_version(self, now_s: float):
        raise NotImplementedError

    def _geodetic(self, state=None) -> tuple[int, int, int]:
        """Latitude, longitude (degE7) and altitude (mm above mean sea level) of ``state``'s
        position (the estimate by default), from home on a sphere of ``EARTH_RADIUS_M``."""
        n, e, d = (float(x) for x in (self.state if state is None else state).pos_ned_m)
        lat0 = self.config.home_lat_deg
        lat = lat0 + math.degrees(n / EARTH_RADIUS_M)
        lon = self.config.home_lon_deg + math.degrees(
            e / (EARTH_RADIUS_M * math.cos(math.radians(lat0)))
        )
        alt = self.config.home_alt_m - d
        return int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000))

    def _msg_attitude(self, now_s: float):
        s = self.state
        return self._mav.attitude_encode(
            self.time_boot_ms,
            s.roll_rad,
            s.pitch_rad,
            s.yaw_rad,
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
        )

    def _msg_attitude_quaternion(self, now_s: float):
        s = self.state
        w, x, y, z = self._quaternion_wxyz()
        return self._mav.attitude_quaternion_encode(
            self.time_boot_ms, w, x, y, z, s.roll_rate_rad_s, s.pitch_rate_rad_s, s.yaw_rate_rad_s
        )

    def _msg_local_position_ned(self, now_s: float):
        p, v = self.state.pos_ned_m, self.state.vel_ned_m_s
        return self._mav.local_position_ned_encode(
            self.time_boot_ms,
            float(p[0]),
            float(p[1]),
            float(p[2]),
            float(v[0]),
            float(v[1]),
            float(v[2]),
        )

    def _msg_global_position_int(self, now_s: float):
        lat, lon, alt = self._geodetic()
        v = self.state.vel_ned_m_s
        hdg = int(round(math.degrees(self.state.yaw_rad) % 360.0 * 100)) % 36000
        return self._mav.global_position_int_encode(
            self.time_boot_ms,
            lat,
            lon,
            alt,
            int(round(self.altitude_m() * 1000)),
            int(round(v[0] * 100)),
            int(round(v[1] * 100)),
            int(round(v[2] * 100)),
            hdg,
        )

    def _msg_hil_state_quaternion(self, now_s: float):
        """PX4 SIH's ground truth (its HIL_STATE_QUATERNION stream): the simulated vehicle's
        own state, whatever the estimate streams (``vehicle.truth``)."""
        s = self.true_state
        lat, lon, alt = self._geodetic(s)
        vn, ve, vd = (int(round(float(v) * 100)) for v in s.vel_ned_m_s)
        return self._mav.hil_state_quaternion_encode(
            int((now_s - self.boot_time_s) * 1e6),
            list(self.vehicle.quaternion_wxyz),
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
            lat,
            lon,
            alt,
            vn,
            ve,
            vd,
            0,
            0,
            0,
            0,
            0,
        )

    def _msg_sim_state(self, now_s: float):
        """ArduPilot SITL's ground truth (SIM_STATE): the simulated vehicle's own state."""
        s = self.true_state
        lat, lon, alt_mm = self._geodetic(s)
        w, x, y, z = self.vehicle.quaternion_wxyz
        vn, ve, vd = (float(v) for v in s.vel_ned_m_s)
        return self._mav.sim_state_encode(
            w,
            x,
            y,
            z,
            s.roll_rad,
            s.pitch_rad,
            s.yaw_rad,
            0.0,
            0.0,
            -9.80665,
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
            lat * 1e-7,
            lon * 1e-7,
            alt_mm * 1e-3,
            0.0,
            0.0,
            vn,
            ve,
            vd,
            lat,
            lon,
        )

    def _msg_gps_raw_int(self, now_s: float):
        lat, lon, alt = self._geodetic()
        v = self.state.vel_ned_m_s
        speed = int(round(math.hypot(v[0], v[1]) * 100))
        cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000
        fix = self._gps_fix_type()
        return self._mav.gps_raw_int_encode(
            int((now_s - self.boot_time_s) * 1e6),
            fix,
            lat,
            lon,
            alt,
            70,
            110,
            speed,
            cog,
            10,
            alt,
            900,
            1780,
            400,
            0,
            0,
        )

    def _gps_fix_type(self) -> int:
        return 3

    def _msg_gps_global_origin(self, now_s: float):
        c = self.config
        return self._mav.gps_global_origin_encode(
            int(round(c.home_lat_deg * 1e7)),
            int(round(c.home_lon_deg * 1e7)),
            int(round(c.home_alt_m * 1000)),
            int((now_s - self.boot_time_s) * 1e6),
        )

    def _msg_vfr_hud(self, now_s: float):
        v = self.state.vel_ned_m_s
        return self._mav.vfr_hud_encode(
            0.0,
            float(math.hypot(v[0], v[1])),
            int(math.degrees(self.state.yaw_rad) % 360.0),
            int(100 * self._last_thrust()),
            self.config.home_alt_m + self.altitude_m(),
            float(-v[2]),
        )

    def _last_thrust(self) -> float:
        return float(self.vehicle.thrust_actual)

    def _msg_highres_imu(self, now_s: float):
        s = self.state
        ab = self.vehicle.specific_force_body_m_s2
        return self._mav.highres_imu_encode(
            int((now_s - self.boot_time_s) * 1e6),
            float(ab[0]),
            float(ab[1]),
            float(ab[2]),
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
            0.18,
            -0.04,
            0.41,
            95578.45,
            0.0,
            self.config.home_alt_m + self.altitude_m(),
            15.0,
            63,
            0,
        )

    def _battery_voltage_mv(self) -> int:
        return int(self.config.battery_cells * 4030)

    def _msg_battery_status(self, now_s: float):
        volts = [self._battery_voltage_mv()] + [65535] * 9
        return self._mav.battery_status_encode(
            0, 1, 1, 32767, volts, -100, 0, -1, 96, 0, 1, [0, 0, 0, 0], 0, 0
        )

    def _msg_home_position(self, now_s: float):
        c = self.config
        return self._mav.home_position_encode(
            int(round(c.home_lat_deg * 1e7)),
            int(round(c.home_lon_deg * 1e7)),
            int(round(c.home_alt_m * 1000)),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            int((now_s - self.boot_time_s) * 1e6),
        )

    def _vtol_state(self) -> int:
        return 0

    def _msg_extended_sys_state(self, now_s: float):
        return self._mav.extended_sys_state_encode(self._vtol_state(), self.landed_state)

    def _msg_odometry(self, now_s: float):
        s = self.state
        p, v = s.pos_ned_m, s.vel_ned_m_s
        q = self._quaternion_wxyz()
        nan21 = [float("nan")] * 21
        return self._mav.odometry_encode(
            int((now_s - self.boot_time_s) * 1e6),
            1,
            1,
            float(p[0]),
            float(p[1]),
            float(p[2]),
            list(q),
            float(v[0]),
            float(v[1]),
            float(v[2]),
            s.roll_rate_rad_s,
            s.pitch_rate_rad_s,
            s.yaw_rate_rad_s,
            nan21,
            nan21,
            self.boot_count,
            8,
            0,
        )


def float_bits_from_int(value: int) -> float:
    """PX4's byte-wise parameter encoding: an int32 carried in a float's bytes."""
    return struct.unpack("<f", struct.pack("<i", int(value)))[0]


def int_from_float_bits(value: float) -> int:
    """Inverse of `float_bits_from_int`."""
    return struct.unpack("<i", struct.pack("<f", float(value)))[0]
