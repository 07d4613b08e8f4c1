"""VehicleLink: the MAVSDK 4.x (`mavsdk.asyncio`) offboard link to a PX4 or ArduCopter autopilot.

Radians and SI everywhere; degrees only where MAVSDK wants them (``set_attitude_rate``
takes deg/s and thrust 0..1, telemetry Euler angles arrive in degrees). Every MAVSDK
failure surfaces as one `VehicleError(reason)`.

Public API
----------
- ``LinkConfig`` (frozen, validated once; ``from_mapping``): ``url`` (``udpin://127.0.0.1:14540``,
  ``tcpout://host:5760``, ``serial:///dev/ttyACM0:921600``...), ``connect_timeout_s``,
  ``heartbeat_timeout_s`` / ``message_timeout_s`` (link loss: MAVSDK says disconnected, or
  neither a HEARTBEAT within the first nor any telemetry within the second),
  ``telemetry_rate_hz`` (attitude, rates, local position), ``status_rate_hz`` (landed state,
  health, battery), ``reconnect_after_s`` (re-open the connection after this long lost).
- ``VehicleLink(config)``: async context manager (``async with VehicleLink(cfg) as link``)
  or ``await connect()`` / ``await close()``.
  ``telemetry -> LinkTelemetry`` (latest ``VehicleState`` plus ``flight_mode``, ``armed``,
  ``in_air``, ``landed_state``, ``connected``, ``heartbeat_age_s``,
  ``message_age_s`` (age of the streamed telemetry), battery, health,
  ``status_text``, ``foreign_messages_dropped``): attitude, rates, position, velocity,
  mode, armed, landed state and heartbeat are believed only from the autopilot's own system
  and component id (``vehicle.source_guard``; ``link.source.dropped()`` says who else spoke).
  ``flight_mode`` uses MAVSDK's FlightMode names on both autopilots
  (ArduCopter GUIDED -> "OFFBOARD", BRAKE -> "HOLD", LAND -> "LAND"), ``landed_state``
  MAVSDK's LandedState names ("ON_GROUND", "TAKING_OFF", "IN_AIR", "LANDING");
  ``autopilot`` ("px4" | "ardupilot": pick the thrust meaning from it);
  ``await wait_healthy(timeout_s)``;
  ``await start_offboard(initial)``, ``await send(setpoint)``, ``await stop_offboard()``,
  ``release_offboard()`` (end MAVSDK's setpoint resend without commanding a mode);
  ``send_status_text(severity, text)`` (a STATUSTEXT from this component, which MAVSDK
  announces as an onboard computer: MAV_TYPE_ONBOARD_CONTROLLER, component 191);
  ``emergency_stop(hover)`` (hover then stop offboard, synchronously from any thread);
  ``arm/disarm/takeoff(altitude_m)/land/hold``; ``await wait_for(predicate, timeout_s)``;
  ``truth -> GroundTruth | None`` (``link.truth_rate_hz`` > 0: a simulator's true state,
  ``vehicle.truth``; for the lab's pilot and figures, apart from ``telemetry``, which is all the
  control path reads), ``truth_origin``, ``truth_messages``;
  link loss: ``connected``, ``link_events`` [(monotonic s, "lost"|"restored")],
  ``await wait_link_state(connected, timeout_s)``. Telemetry rates are requested explicitly
  on connect and again after every reconnection (ArduCopter streams nothing unless asked;
  a rebooted autopilot forgets).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from spec import Spec, bad_value, check_keys, validate_fields
from vehicle.flight_modes import (
    IN_AIR_STATES,
    heartbeat_armed,
    heartbeat_mode,
    landed_state_name,
)
from vehicle.severity import STATUS_TEXT_SEVERITIES
from vehicle.source_guard import AutopilotSource
from vehicle.state import RateSetpoint, VehicleState
from vehicle.stream_rates import (
    MAV_CMD_SET_MESSAGE_INTERVAL,
    SENT_UNCONFIRMED,
    STREAM_CHOICES,
    StreamRates,
    daemon_streams,
    truth_streams,
)
from vehicle.truth import (
    GPS_GLOBAL_ORIGIN_ID,
    TRUTH_MESSAGES,
    GeodeticOrigin,
    GroundTruth,
    truth_from_message,
)

_LINK_RANGES: dict[str, Spec] = {
    "connect_timeout_s": Spec(float, 0.1, 600.0),
    "heartbeat_timeout_s": Spec(float, 0.2, 30.0),
    "message_timeout_s": Spec(float, 0.05, 30.0),
    "telemetry_rate_hz": Spec(float, 1.0, 250.0),
    "status_rate_hz": Spec(float, 0.2, 50.0),
    "reconnect_after_s": Spec(float, 0.5, 600.0),
    "command_timeout_s": Spec(float, 0.5, 120.0),
    "streams": Spec("choice", choices=STREAM_CHOICES),
    # this companion's own MAVLink system id: the vehicle's (PX4 MAV_SYS_ID, ArduPilot
    # SYSID_THISMAV). PX4 forwards a message addressed to the vehicle (the ground station's
    # MANUAL_CONTROL) onto a link only where it has heard that system id (README, field section)
    "system_id": Spec(int, 1, 255),
    # a simulator's ground truth (vehicle.truth), 0: not asked for (the field: no simulator)
    "truth_rate_hz": Spec(float, 0.0, 250.0),
}
_STALLED_TELEMETRY_S = 2.0  # heartbeats without telemetry this long: re-request the streams
_DESTROY_GRACE_S = 30.0  # longest wait for blocking MAVSDK calls before destroying MAVSDK anyway
_RESTORE_BUDGET_S = 0.5  # close(): longest wait for the autopilot to take its stream rates back
_ANSWERING_S = 0.25  # ... and it is waited for only if its telemetry is this fresh
_STREAM_COMMAND_TIMEOUT_S = 2.0  # longest wait for one stream-rate command (MAVSDK retries inside)
#: streamed at the telemetry rate: handled on MAVSDK's callback thread, never woken into the loop
_STREAMED_MESSAGES = frozenset({"ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"})
#: the ground truth and its origin: always handled on MAVSDK's callback thread (their handlers only
#: keep the fields), never woken into the loop, never counted as the link's telemetry
_TRUTH_MESSAGES = frozenset({name for name, _ in TRUTH_MESSAGES.values()} | {"GPS_GLOBAL_ORIGIN"})
_ORIGIN_REQUEST_EVERY_S = 2.0  # GPS_GLOBAL_ORIGIN asked for again while the truth has no origin
_ORIGIN_REFRESH_S = 10.0  # ... and once known (an estimator reset or a reboot may move it)
MAV_CMD_REQUEST_MESSAGE = 512
_ARDUPILOT_GUIDED = 4
_ARDUPILOT_NOT_ARMABLE = ("LAND", "HOLD", "RETURN_TO_LAUNCH")  # MAVSDK's names for LAND, BRAKE, RTL
_URL_SCHEMES = ("udpin://", "udpout://", "udp://", "tcpin://", "tcpout://", "tcp://", "serial://")


class VehicleError(Exception):
    """Anything the vehicle or MAVSDK refused or failed; `reason` says what, in words."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class LinkConfig:
    """Where the autopilot is and how the link watches it."""

    url: str = "udpin://127.0.0.1:14540"  # loopback (SITL, a local router); README: widening it
    connect_timeout_s: float = 10.0
    heartbeat_timeout_s: float = 1.2
    message_timeout_s: float = 0.5
    telemetry_rate_hz: float = 50.0
    status_rate_hz: float = 5.0
    reconnect_after_s: float = 3.0
    command_timeout_s: float = 10.0
    #: "daemon": only the streams the daemon reads, at its rates, the rest off, all restored on
    #: close (vehicle/stream_rates.py); "mavsdk": MAVSDK's rate requests, nothing restored
    streams: str = "daemon"
    system_id: int = 1
    #: ask a simulator for its ground truth at this rate (``VehicleLink.truth``; 0: not at all).
    #: For the lab's pilot, figures and flight log only: the control path never reads it
    truth_rate_hz: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.url, str) or not self.url.startswith(_URL_SCHEMES):
            raise bad_value(
                "link.url", self.url, "a MAVSDK URL starting with one of " + ", ".join(_URL_SCHEMES)
            )
        validate_fields(self, _LINK_RANGES, "link.")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> LinkConfig:
        """Build from a config mapping; unknown keys and bad values raise ValueError."""
        check_keys(values, [*_LINK_RANGES, "url"], "link.")
        return cls(**dict(values))


@dataclass(frozen=True)
class LinkTelemetry:
    """A snapshot of what the link knows about the vehicle."""

    state: VehicleState
    flight_mode: str = "UNKNOWN"
    armed: bool = False
    in_air: bool = False
    landed_state: str = "UNKNOWN"
    connected: bool = False
    heartbeat_age_s: float = math.inf
    message_age_s: float = math.inf
    relative_altitude_m: float = 0.0
    battery_voltage_v: float = math.nan
    battery_remaining_fraction: float = math.nan
    health_ok: bool = False
    armable: bool = False
    status_text: str = ""
    status_texts: tuple[str, ...] = field(default_factory=tuple)
    foreign_messages_dropped: int = 0  # telemetry from senders other than the autopilot, dropped


# ---------------------------------------------------------------- identity and ground-station text
# The daemon is the vehicle's onboard computer, not a ground station: MAVSDK's companion-computer
# configuration (system id 1, the vehicle's own; heartbeats typed MAV_TYPE_ONBOARD_CONTROLLER),
# with the component id MAV_COMP_ID_ONBOARD_COMPUTER instead of MAVSDK's default 195 (path planner).
MAV_COMP_ID_ONBOARD_COMPUTER = 191


def _onboard_computer_configuration(system_id: int = 1):
    """MAVSDK's configuration for an onboard (companion) computer component of system
    ``system_id`` (``link.system_id``: the vehicle's own)."""
    from mavsdk.asyncio import ComponentType, Configuration

    cfg = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
    cfg.component_id = MAV_COMP_ID_ONBOARD_COMPUTER
    cfg.system_id = int(system_id)
    return cfg


def _finite(values: tuple) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _message_fields(fields_json: str) -> dict | None:
    """A MAVLink-direct message's fields, or None if they do not parse as a JSON object."""
    try:
        fields = json.loads(fields_json or "{}")
    except (ValueError, TypeError):
        return None
    return fields if isinstance(fields, dict) else None


def _message_interval_fields(target_system: int, msg_id: int, interval_us: float) -> dict:
    """COMMAND_LONG fields of MAV_CMD_SET_MESSAGE_INTERVAL to the autopilot (component 1)."""
    return {
        "target_system": target_system,
        "target_component": 1,
        "command": MAV_CMD_SET_MESSAGE_INTERVAL,
        "confirmation": 0,
        "param1": float(msg_id),
        "param2": float(interval_us),
        "param3": 0.0,
        "param4": 0.0,
        "param5": 0.0,
        "param6": 0.0,
        "param7": 0.0,
    }


def _wrap(exc: BaseException, what: str) -> VehicleError:
    result = getattr(exc, "result", None)
    name = getattr(result, "name", None)
    detail = f"{name}" if name else f"{type(exc).__name__}: {exc}"
    return VehicleError(f"{what} failed: {detail}")


class VehicleLink:
    """One autopilot over MAVSDK: telemetry in, attitude-rate setpoints out, link health watched."""

    def __init__(
        self,
        config: LinkConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config if config is not None else LinkConfig()
        self._clock = clock
        self._loop: asyncio.AbstractEventLoop | None = None
        self._telemetry_waiters = 0  # wait_for calls in progress: streamed messages wake the loop
        self.callback_thread_id: int | None = None  # MAVSDK's callback thread (for the profile)
        self._stream_rates = StreamRates(self._send_message_interval)
        self._setpoint_struct: Any = None  # MAVSDK's C struct, filled in place by each send
        self._offboard_success = -1  # OffboardResult.SUCCESS, read with the struct's type
        self._mavsdk = None
        self._system = None
        self._connection_handle = None
        self._tasks: list[asyncio.Task] = []
        self.autopilot = "unknown"
        self.link_events: list[tuple[float, str]] = []
        self.rate_request_failures: list[str] = []
        self._connected = False
        self._mavsdk_connected = False
        self._link_changed = asyncio.Event()
        self._telemetry_changed = asyncio.Event()
        self._telemetry = self._action = self._offboard = self._direct = None
        self._server_utility = None  # created at the first ground-station text
        self._system_id = -1
        self.source = AutopilotSource(-1)  # replaced on connect (vehicle.source_guard)
        self._other_systems: list[Any] = []  # vehicle.ground_station watchers (ground stick)
        # blocking calls still inside MAVSDK's C library (close() must not destroy it under them),
        # and those inside the offboard plugin (release_offboard must not destroy that one)
        self._calls_in_flight = 0
        self._offboard_calls = 0
        self._calls_idle = threading.Condition()
        self._reset_telemetry()

    def _reset_telemetry(self) -> None:
        self._att = (0.0, 0.0, 0.0)
        self._rates = (0.0, 0.0, 0.0)
        self._pos = (0.0, 0.0, 0.0)
        self._vel = (0.0, 0.0, 0.0)
        self._att_time_s = 0.0
        self._state_cache: tuple[tuple, VehicleState] | None = None
        self._last_heartbeat_s = -math.inf
        self._last_message_s = -math.inf
        self._flight_mode = "UNKNOWN"
        self._armed = False
        self._in_air = False
        self._landed_state = "UNKNOWN"
        self._rel_alt = 0.0
        self._battery_v = math.nan
        self._battery_frac = math.nan
        self._health_ok = False
        self._armable = False
        self._status_texts: list[str] = []
        self._lost_since_s: float | None = None
        self._last_rate_request_s = -math.inf
        self._truth_fields: tuple[str, dict, float] | None = None  # (message, fields, arrival s)
        self._truth_cache: tuple[Any, GroundTruth | None] = (None, None)
        self._origin: GeodeticOrigin | None = None
        self._origin_requested_s = -math.inf
        self.truth_messages = 0  # ground-truth messages received (of the autopilot's own ids)

    # ------------------------------------------------------------------ lifecycle
    async def __aenter__(self) -> VehicleLink:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def connect(self) -> None:
        """Open the connection, wait for an autopilot (connect_timeout_s), ask for telemetry,
        subscribe.
        """
        from mavsdk.asyncio import Mavsdk, MavsdkConnectionError

        self._loop = asyncio.get_running_loop()
        self._mavsdk = Mavsdk(_onboard_computer_configuration(self.config.system_id))
        try:
            self._connection_handle = await self._mavsdk.add_any_connection(self.config.url)
        except MavsdkConnectionError as exc:
            await self.close()
            raise VehicleError(f"cannot open {self.config.url}: {exc}") from exc
        system = await self._mavsdk.first_autopilot(timeout_s=self.config.connect_timeout_s)
        if system is None:
            await self.close()
            raise VehicleError(
                f"no autopilot on {self.config.url} within {self.config.connect_timeout_s:g} s"
            )
        self._system = system
        self._system_id = await system.get_system_id()
        self._make_plugins(system)
        self._make_server_utility(system)
        self.autopilot = await self._autopilot_name(system)
        now = self._clock()
        self._last_heartbeat_s = now  # discovery means a heartbeat just came in
        self._mavsdk_connected = True
        self._connected = True
        self.link_events.append((now, "connected"))
        self._start_subscriptions()
        await self._request_rates()

    def _make_plugins(self, system) -> None:
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        self._telemetry = TelemetryAsync(system)
        self._action = ActionAsync(system)
        self._offboard = OffboardAsync(system)
        self._direct = MavlinkDirectAsync(system)

    @staticmethod
    async def _autopilot_name(system) -> str:
        kind = await system.autopilot_type()
        name = getattr(kind, "name", str(kind)).lower()
        if "px4" in name:
            return "px4"
        if "ardu" in name:
            return "ardupilot"
        return name

    async def close(self) -> None:
        """Give the autopilot its stream rates back (``link.streams: daemon``), stop the
        subscriptions and release MAVSDK."""
        await self._restore_stream_rates()
        tasks, self._tasks = self._tasks, []
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        plugins = []
        for name in ("_telemetry", "_action", "_offboard", "_direct", "_server_utility"):
            plugin, self.__dict__[name] = self.__dict__.get(name), None
            if plugin is not None and hasattr(plugin, "destroy"):
                plugins.append(plugin)
        for watcher in self._other_systems:
            plugins.extend(watcher.plugins())
        self._other_systems = []
        mavsdk, self._mavsdk = self._mavsdk, None
        self._system = None
        self._connected = False

        def destroy() -> None:
            for plugin in plugins:
                with contextlib.suppress(Exception):
                    plugin.destroy()
            if mavsdk is not None:
                mavsdk.destroy()

        with self._calls_idle:
            busy = self._calls_in_flight > 0
        if busy:
            # A blocking call inside MAVSDK returns once MAVSDK's own timeout ends it, but never if
            # MAVSDK is destroyed under it: destroy it from a daemon thread once they are back.
            threading.Thread(
                target=self._destroy_when_idle, args=(destroy,), name="mavsdk-reaper", daemon=True
            ).start()
        else:
            destroy()

    def _count_call(self, delta: int, offboard: bool) -> None:
        """Count a blocking call into (+1) or out of (-1) MAVSDK, and the offboard plugin."""
        with self._calls_idle:
            self._calls_in_flight += delta
            if offboard:
                self._offboard_calls += delta
            if self._calls_in_flight == 0:
                self._calls_idle.notify_all()

    def _destroy_when_idle(self, destroy: Callable[[], None]) -> None:
        with self._calls_idle:
            self._calls_idle.wait_for(lambda: self._calls_in_flight == 0, _DESTROY_GRACE_S)
        destroy()

    async def _call_blocking(self, fn: Callable[[], Any], offboard: bool = False) -> Any:
        """Run a blocking MAVSDK call on its own daemon thread and await its answer.

        Cancelling the wait (a timeout) leaves the call running inside MAVSDK; it is counted until
        it returns so ``close`` never destroys MAVSDK under it, and as a daemon thread it never
        holds up the event loop's shutdown (the default executor's threads would).
        """
        loop = asyncio.get_running_loop()
        answer = loop.create_future()

        def deliver(result: Any, exc: BaseException | None) -> None:
            if answer.done():
                return
            if exc is None:
                answer.set_result(result)
            else:
                answer.set_exception(exc)

        def run() -> None:
            result, exc = None, None
            try:
                result = fn()
            except Exception as caught:
                exc = caught
            finally:
                self._count_call(-1, offboard)
            with contextlib.suppress(RuntimeError):  # the loop may have closed meanwhile
                loop.call_soon_threadsafe(deliver, result, exc)

        self._count_call(1, offboard)
        threading.Thread(target=run, name="mavsdk-call", daemon=True).start()
        return await answer

    # ------------------------------------------------------------------ telemetry
    async def _request_rates(self) -> None:
        """Ask for every stream the link needs,
        at the configured rates (both autopilots need asking).
        """
        self._last_rate_request_s = self._clock()
        if self.config.streams == "daemon":
            await self._request_daemon_streams()
            return
        await self._request_truth_streams()
        fast, slow = self.config.telemetry_rate_hz, self.config.status_rate_hz
        t = self._telemetry._plugin  # MAVSDK's blocking calls, run by _call_blocking
        requests = (
            ("attitude_euler", t.set_rate_attitude_euler, fast),
            ("attitude_quaternion", t.set_rate_attitude_quaternion, fast),
            ("position_velocity_ned", t.set_rate_position_velocity_ned, fast),
            ("position", t.set_rate_position, min(fast, 10.0)),
            ("landed_state", t.set_rate_landed_state, slow),
            ("health", t.set_rate_health, slow),
            ("battery", t.set_rate_battery, 1.0),
            ("home", t.set_rate_home, 1.0),
        )
        for name, setter, rate in requests:
            try:
                await asyncio.wait_for(
                    self._call_blocking(lambda setter=setter, rate=rate: setter(rate)),
                    self.config.command_timeout_s,
                )
            except (
                Exception
            ) as exc:  # a refused stream degrades telemetry, it does not stop the link
                self.rate_request_failures.append(f"{name}: {_wrap(exc, 'set_rate').reason}")

    # ------------------------------------------------------------------ streams: daemon
    async def _request_daemon_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for the daemon's stream plan (``vehicle.stream_rates``)."""
        plan = daemon_streams(
            self.autopilot, self.config.telemetry_rate_hz, self.config.status_rate_hz
        )
        self.rate_request_failures.extend(await self._stream_rates.apply(plan))
        await self._request_truth_streams()

    async def _request_truth_streams(self) -> None:
        """A simulator's ground truth and its origin (``link.truth_rate_hz`` > 0 only), through
        the same stream plan, so ``close`` gives those rates back too."""
        plan = truth_streams(self.autopilot, self.config.truth_rate_hz)
        if plan:
            self.rate_request_failures.extend(await self._stream_rates.apply(plan))

    async def _send_message_interval(self, msg_id: int, interval_us: float) -> int:
        """One MAV_CMD_SET_MESSAGE_INTERVAL to the autopilot (MAVSDK's MAVLink-direct command,
        which retries and waits for the COMMAND_ACK); returns its MAV_RESULT."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkMessage

        self._require()
        target = self._system_id
        fields = _message_interval_fields(target, msg_id, interval_us)
        msg = MavlinkMessage("COMMAND_LONG", 0, 0, target, 1, json.dumps(fields))
        plugin = self._direct._plugin
        reply = await asyncio.wait_for(
            self._call_blocking(lambda: plugin.send_command(msg)),
            min(self.config.command_timeout_s, _STREAM_COMMAND_TIMEOUT_S),
        )
        ack = json.loads(reply.fields_json or "{}") if reply is not None else {}
        return int(ack.get("result", -1))

    async def _restore_stream_rates(self) -> None:
        """At close, on a live link: every stream the plan touched back to its default rate,
        each acknowledged. An autopilot that has gone quiet gets the commands once, without
        waiting for answers, so that close never waits on it (nor leaves blocking calls
        inside MAVSDK)."""
        if not self._stream_rates.touched or self._system is None or not self._connected:
            return
        quiet = self._clock() - self._last_message_s > _ANSWERING_S
        send = self._send_message_interval_unacked if quiet else None
        try:
            failed = await asyncio.wait_for(self._stream_rates.restore(send), _RESTORE_BUDGET_S)
        except TimeoutError:  # unanswered within the budget: once more, not waited for
            failed = await self._stream_rates.restore(self._send_message_interval_unacked)
        self.rate_request_failures.extend(failed)

    async def _send_message_interval_unacked(self, msg_id: int, interval_us: float) -> int:
        """The same command as ``_send_message_interval``, queued and not waited for."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkMessage

        msg = MavlinkMessage(
            "COMMAND_LONG",
            0,
            0,
            self._system_id,
            1,
            json.dumps(_message_interval_fields(self._system_id, msg_id, interval_us)),
        )
        self._direct._plugin.send_message(msg)
        return SENT_UNCONFIRMED

    @property
    def streams_touched(self) -> frozenset[int]:
        """Message ids whose rate this link set and has not yet given back."""
        return frozenset(self._stream_rates.touched)

    def _start_subscriptions(self) -> None:
        t = self._telemetry
        subs: list[tuple[Any, Callable[[Any], None]]] = [
            (t.subscribe_battery(), self._on_battery),
            (t.subscribe_health(), self._on_health),
            (t.subscribe_status_text(), self._on_status_text),
            (self._system.is_connected_state(), self._on_connection_state),
        ]
        for gen, handler in subs:
            self._tasks.append(asyncio.create_task(self._consume(gen, handler)))
        self._subscribe_autopilot_messages()
        self._tasks.append(asyncio.create_task(self._watch_link()))

    async def _consume(self, gen, handler: Callable[[Any], None]) -> None:
        try:
            async for item in gen:
                handler(item)
        finally:
            await gen.aclose()

    def _touch(self) -> None:
        """A streamed telemetry message arrived (attitude, rates, position): the stream is alive.

        Runs on MAVSDK's callback thread: the loop is woken only while a ``wait_for`` waits for
        a change."""
        self._last_message_s = self._clock()
        if self._telemetry_waiters and self._loop is not None:
            with contextlib.suppress(RuntimeError):  # the loop may have closed meanwhile
                self._loop.call_soon_threadsafe(self._telemetry_changed.set)

    def _changed(self) -> None:
        """Heartbeat-derived or event telemetry changed (mode, armed, landed, text)."""
        self._telemetry_changed.set()

    def _on_battery(self, b) -> None:
        self._battery_v = float(b.voltage_v)
        self._battery_frac = float(b.remaining_percent) / 100.0
        self._changed()

    def _on_health(self, h) -> None:
        self._health_ok = bool(
            h.is_local_position_ok and h.is_global_position_ok and h.is_home_position_ok
        )
        self._armable = bool(h.is_armable)
        self._changed()

    def _on_status_text(self, s) -> None:
        self._status_texts.append(str(s.text).strip())
        del self._status_texts[:-50]
        self._changed()

    def _on_connection_state(self, connected: bool) -> None:
        self._mavsdk_connected = bool(connected)

    # ------------------------------------------------------------------ autopilot-only telemetry
    # What the daemon acts on (attitude, rates, local position and velocity, relative altitude,
    # flight mode, armed, landed state, heartbeat) is read from MAVSDK's MAVLink-direct plugin,
    # which names each message's sender, and believed only from the autopilot's own system and
    # component id (vehicle.source_guard explains why MAVSDK's telemetry cannot be used here).
    # The filter runs on MAVSDK's callback thread, so a flood from another sender never reaches
    # the event loop; only the autopilot's messages are parsed and handed to the loop.
    def _subscribe_autopilot_messages(self) -> None:
        loop = asyncio.get_running_loop()
        self.source = AutopilotSource(self._system_id)
        handlers = {
            "HEARTBEAT": self._on_autopilot_heartbeat,
            "ATTITUDE": self._on_autopilot_attitude,
            "LOCAL_POSITION_NED": self._on_autopilot_local_position,
            "GLOBAL_POSITION_INT": self._on_autopilot_global_position,
            "EXTENDED_SYS_STATE": self._on_autopilot_extended_state,
        }
        if self.config.truth_rate_hz > 0 and self.autopilot in TRUTH_MESSAGES:
            truth_name = TRUTH_MESSAGES[self.autopilot][0]
            handlers[truth_name] = lambda f, n=truth_name: self._on_autopilot_truth(n, f)
            handlers["GPS_GLOBAL_ORIGIN"] = self._on_autopilot_origin
        plugin = self._direct._plugin
        for name, handler in handlers.items():
            plugin.subscribe_message(name, self._autopilot_only(loop, name, handler))

    def _in_callback_thread(self, name: str) -> bool:
        """Whether message ``name`` is handled on MAVSDK's callback thread: the streamed ones,
        whose handlers only replace tuples (atomic under the GIL); heartbeat-rate messages still
        go to the loop."""
        return name in _TRUTH_MESSAGES or name in _STREAMED_MESSAGES

    def _autopilot_only(
        self, loop: asyncio.AbstractEventLoop, name: str, handler: Callable[[dict], None]
    ) -> Callable[[Any, Any], None]:
        """A MAVSDK-thread callback: drop (and count) other senders, hand the rest to the loop."""
        source = self.source
        in_thread = self._in_callback_thread(name)

        def on_message(msg: Any, _user_data: Any = None) -> None:
            if not source.accept(msg.system_id, msg.component_id, name):
                return
            fields = _message_fields(msg.fields_json)
            if fields is None:
                return
            if in_thread:
                if self.callback_thread_id is None:
                    self.callback_thread_id = threading.get_native_id()
                handler(fields)
                return
            with contextlib.suppress(RuntimeError):  # the loop may have closed meanwhile
                loop.call_soon_threadsafe(handler, fields)

        return on_message

    def watch_other_systems(
        self, message: str, handler: Callable[[int, int, dict | None, float], None]
    ) -> None:
        """Hand every ``message`` from a system other than the autopilot (a ground station) to
        ``handler(system_id, component_id, fields, arrival_s)`` on the loop; the caller judges the
        sender (``vehicle.ground_station``). Needs a connected link; ends with ``close``."""
        from vehicle.ground_station import OtherSystemsWatcher

        self._require()
        watcher = OtherSystemsWatcher(self._mavsdk, self._system_id, message, handler, self._clock)
        self._other_systems.append(watcher)
        self._tasks.append(asyncio.create_task(watcher.run()))

    def _on_autopilot_heartbeat(self, f: dict) -> None:
        self._last_heartbeat_s = self._clock()
        base_mode = f.get("base_mode", 0)
        mode = heartbeat_mode(f.get("autopilot", 0), base_mode, f.get("custom_mode", 0))
        if mode is not None:
            self._flight_mode = mode
        self._armed = heartbeat_armed(base_mode)
        self._changed()

    def _on_autopilot_attitude(self, f: dict) -> None:
        att = (f.get("roll"), f.get("pitch"), f.get("yaw"))
        rates = (f.get("rollspeed"), f.get("pitchspeed"), f.get("yawspeed"))
        if not (_finite(att) and _finite(rates)):
            return  # keep the last good attitude: NaN must never reach the setpoint maths
        self._att, self._rates = att, rates
        boot_ms = f.get("time_boot_ms")
        self._att_time_s = boot_ms * 1e-3 if boot_ms else self._clock()
        self._touch()

    def _on_autopilot_local_position(self, f: dict) -> None:
        pos, vel = (f.get("x"), f.get("y"), f.get("z")), (f.get("vx"), f.get("vy"), f.get("vz"))
        if not (_finite(pos) and _finite(vel)):
            return
        self._pos, self._vel = pos, vel
        self._touch()

    def _on_autopilot_global_position(self, f: dict) -> None:
        rel_alt_mm = f.get("relative_alt")
        if not _finite((rel_alt_mm,)):
            return
        self._rel_alt = rel_alt_mm * 1e-3
        self._touch()

    def _on_autopilot_truth(self, name: str, f: dict) -> None:
        """A ground-truth message (MAVSDK's callback thread): kept as it came, parsed only when
        ``truth`` is read; it touches nothing the daemon acts on (not even the link's liveness).
        The estimator's origin is asked for (from the loop) every 2 s while it is unknown and
        every 10 s once known (an estimator may move it: a reset, a reboot)."""
        now = self._clock()
        self._truth_fields = (name, f, now)
        self.truth_messages += 1
        every_s = _ORIGIN_REQUEST_EVERY_S if self._origin is None else _ORIGIN_REFRESH_S
        if now - self._origin_requested_s > every_s:
            self._origin_requested_s = now
            if self._loop is not None:
                with contextlib.suppress(RuntimeError):  # the loop may have closed meanwhile
                    self._loop.call_soon_threadsafe(self._request_origin)

    def _on_autopilot_origin(self, f: dict) -> None:
        origin = GeodeticOrigin.from_gps_global_origin(f)
        if origin is not None:
            self._origin = origin

    def _request_origin(self) -> None:
        """MAV_CMD_REQUEST_MESSAGE for GPS_GLOBAL_ORIGIN, queued and not waited for."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkMessage

        if self._direct is None or self._system is None:
            return
        fields = _message_interval_fields(self._system_id, GPS_GLOBAL_ORIGIN_ID, 0.0)
        fields["command"] = MAV_CMD_REQUEST_MESSAGE
        msg = MavlinkMessage("COMMAND_LONG", 0, 0, self._system_id, 1, json.dumps(fields))
        with contextlib.suppress(Exception):  # a lost request is asked again in 2 s
            self._direct._plugin.send_message(msg)

    @property
    def truth(self) -> GroundTruth | None:
        """The simulator's latest true state (``vehicle.truth``), None before the first one or
        without ``link.truth_rate_hz``. For the lab (the simulated pilot, figures, the flight
        log's ``truth_*`` columns): never part of ``telemetry``, never read by the control path."""
        raw, origin = self._truth_fields, self._origin
        key, cached = self._truth_cache
        if raw is None:
            return None
        if key is not None and key[0] is raw and key[1] is origin:
            return cached
        name, fields, received_s = raw
        truth = truth_from_message(name, fields, origin, self.autopilot, received_s)
        if truth is None:  # a message with a bad field: the last good truth stands
            truth = cached
        self._truth_cache = ((raw, origin), truth)
        return truth

    @property
    def truth_origin(self) -> GeodeticOrigin | None:
        """The estimator's origin the truth is placed on (GPS_GLOBAL_ORIGIN), None until known."""
        return self._origin

    def _on_autopilot_extended_state(self, f: dict) -> None:
        self._landed_state = landed_state_name(f.get("landed_state", 0))
        self._in_air = self._landed_state in IN_AIR_STATES
        self._changed()

    def _vehicle_state(self) -> VehicleState:
        """The latest ``VehicleState``, rebuilt only when a message replaced one of its inputs.

        The loop asks for telemetry more than once a tick and the state is frozen, so the
        snapshot is shared until ATTITUDE or LOCAL_POSITION_NED bring new values (each handler
        assigns new tuples, so comparing identities is enough).
        """
        key = (self._att, self._rates, self._vel, self._pos, self._att_time_s)
        cached = self._state_cache
        if cached is not None and all(a is b for a, b in zip(cached[0], key, strict=True)):
            return cached[1]
        roll, pitch, yaw = self._att
        p, q, r = self._rates
        state = VehicleState.from_ned(
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
            roll_rate_rad_s=p,
            pitch_rate_rad_s=q,
            yaw_rate_rad_s=r,
            vel_ned_m_s=self._vel,
            pos_ned_m=self._pos,
            timestamp_s=self._att_time_s,
        )
        self._state_cache = (key, state)
        return state

    @property
    def telemetry(self) -> LinkTelemetry:
        """The latest telemetry as one immutable snapshot."""
        now = self._clock()
        state = self._vehicle_state()
        return LinkTelemetry(
            state=state,
            flight_mode=self._flight_mode,
            armed=self._armed,
            in_air=self._in_air,
            landed_state=self._landed_state,
            connected=self._connected,
            heartbeat_age_s=now - self._last_heartbeat_s,
            message_age_s=now - self._last_message_s,
            relative_altitude_m=self._rel_alt,
            battery_voltage_v=self._battery_v,
            battery_remaining_fraction=self._battery_frac,
            health_ok=self._health_ok,
            armable=self._armable,
            status_text=self._status_texts[-1] if self._status_texts else "",
            status_texts=tuple(self._status_texts),
            foreign_messages_dropped=self.source.dropped_total,
        )

    # ------------------------------------------------------------------ link loss
    @property
    def connected(self) -> bool:
        """False once the link is judged lost; True again when the autopilot is heard from."""
        return self._connected

    def _judge_link(self, now: float) -> bool:
        heartbeat_stale = now - self._last_heartbeat_s > self.config.heartbeat_timeout_s
        messages_stale = now - self._last_message_s > self.config.message_timeout_s
        return self._mavsdk_connected and not (heartbeat_stale and messages_stale)

    async def _watch_link(self) -> None:
        period = min(0.05, self.config.message_timeout_s / 4)
        while True:
            await asyncio.sleep(period)
            now = self._clock()
            ok = self._judge_link(now)
            if ok != self._connected:
                self._connected = ok
                self.link_events.append((now, "restored" if ok else "lost"))
                self._lost_since_s = None if ok else now
                self._link_changed.set()
                if ok:
                    self._tasks.append(asyncio.create_task(self._request_rates()))
            elif (
                ok
                and now - self._last_message_s > _STALLED_TELEMETRY_S
                and now - self._last_rate_request_s > (_STALLED_TELEMETRY_S)
            ):
                # heartbeats but no telemetry: a rebooted autopilot forgot the rates; ask again
                self.link_events.append((now, "telemetry stalled"))
                self._tasks.append(asyncio.create_task(self._request_rates()))
            elif not ok and self._lost_since_s is not None:
                if now - self._lost_since_s > self.config.reconnect_after_s:
                    self._lost_since_s = now
                    await self._reopen_connection()

    async def _reopen_connection(self) -> None:
        """Re-open the MAVSDK connection (needed for TCP after the peer went away;
        harmless for UDP).
        """
        if self._mavsdk is None or self._connection_handle is None:
            return
        with contextlib.suppress(Exception):
            await self._mavsdk.remove_connection(self._connection_handle)
        with contextlib.suppress(Exception):
            self._connection_handle = await self._mavsdk.add_any_connection(self.config.url)
        self.link_events.append((self._clock(), "reopened"))

    async def wait_link_state(self, connected: bool, timeout_s: float) -> float:
        """Wait until `connected` equals the wanted value;
        returns the monotonic time it happened.
        """
        deadline = self._clock() + timeout_s
        while self._connected != connected:
            remaining = deadline - self._clock()
            if remaining <= 0:
                raise VehicleError(
                    f"link did not become {'connected' if connected else 'lost'} in {timeout_s:g} s"
                )
            self._link_changed.clear()
            with contextlib.suppress(asyncio.TimeoutError):
                await asyncio.wait_for(self._link_changed.wait(), remaining)
        return self.link_events[-1][0] if self.link_events else self._clock()

    async def wait_for(
        self, predicate: Callable[[LinkTelemetry], bool], timeout_s: float, what: str = ""
    ) -> LinkTelemetry:
        """Wait until predicate(telemetry) holds; VehicleError after timeout_s."""
        deadline = self._clock() + timeout_s
        self._telemetry_waiters += 1  # streamed messages wake the loop while this waits
        try:
            while True:
                snap = self.telemetry
                if predicate(snap):
                    return snap
                remaining = deadline - self._clock()
                if remaining <= 0:
                    raise VehicleError(
                        f"timed out after {timeout_s:g} s waiting for {what or 'telemetry'}"
                    )
                self._telemetry_changed.clear()
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(self._telemetry_changed.wait(), min(remaining, 0.1))
        finally:
            self._telemetry_waiters -= 1

    async def wait_healthy(self, timeout_s: float = 30.0) -> LinkTelemetry:
        """Wait until the autopilot reports local, global and home position OK and is armable."""
        return await self.wait_for(
            lambda t: t.health_ok and t.armable, timeout_s, "health OK and armable"
        )

    # ------------------------------------------------------------------ commands
    def _require(self) -> None:
        if self._system is None:
            raise VehicleError("not connected: call connect() first")

    async def _do(self, what: str, call: Callable[[], Any], offboard: bool = False) -> Any:
        """Run the blocking MAVSDK call ``call`` within command_timeout_s; VehicleError if not.
        ``offboard``: the call is inside the offboard plugin (see release_offboard)."""
        self._require()
        try:
            return await asyncio.wait_for(
                self._call_blocking(call, offboard), self.config.command_timeout_s
            )
        except TimeoutError as exc:
            raise VehicleError(
                f"{what} failed: no answer in {self.config.command_timeout_s:g} s"
            ) from exc
        except VehicleError:
            raise
        except Exception as exc:
            raise _wrap(exc, what) from exc

    @staticmethod
    def _attitude_rate(sp: RateSetpoint):
        from mavsdk.asyncio.plugins.offboard import AttitudeRate

        values = (sp.roll_rate_rad_s, sp.pitch_rate_rad_s, sp.yaw_rate_rad_s, sp.thrust)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise VehicleError(f"refusing a non-finite setpoint {sp!r}")
        # the only place with degrees: MAVSDK's AttitudeRate takes deg/s and thrust 0..1
        return AttitudeRate(
            math.degrees(sp.roll_rate_rad_s),
            math.degrees(sp.pitch_rate_rad_s),
            math.degrees(sp.yaw_rate_rad_s),
            min(max(float(sp.thrust), 0.0), 1.0),
        )

    async def send(self, setpoint: RateSetpoint) -> None:
        """Send one body-rate + thrust setpoint
        (MAVSDK keeps re-sending it at 20 Hz until the next).
        """
        # The C call only queues one MAVLink message (and releases the GIL), so it runs right
        # here: an executor hop would wait for the GIL behind telemetry callbacks (5 ms tails).
        self._send_attitude_rate_c(setpoint)

    def _send_attitude_rate_c(self, sp: RateSetpoint) -> None:
        """``send`` through MAVSDK's C function itself, with one preallocated C struct filled in
        place: the same C call as ``Offboard.set_attitude_rate`` without its per-call Python
        (an ``AttitudeRate``, a fresh ctypes struct, an ``OffboardResult`` enum)."""
        values = (sp.roll_rate_rad_s, sp.pitch_rate_rad_s, sp.yaw_rate_rad_s, sp.thrust)
        if not _finite(values):
            raise VehicleError(f"refusing a non-finite setpoint {sp!r}")
        self._require()
        plugin = self._offboard._plugin  # (release_offboard swaps the plugin: read it each time)
        c = self._setpoint_struct
        if c is None:
            from mavsdk.plugins.offboard.offboard import AttitudeRateCStruct, OffboardResult

            c = self._setpoint_struct = AttitudeRateCStruct()
            self._offboard_success = int(OffboardResult.SUCCESS)
        # the only place with degrees: MAVSDK's AttitudeRate takes deg/s and thrust 0..1
        c.roll_deg_s = math.degrees(values[0])
        c.pitch_deg_s = math.degrees(values[1])
        c.yaw_deg_s = math.degrees(values[2])
        c.thrust_value = min(max(float(values[3]), 0.0), 1.0)
        try:
            code = plugin._lib.mavsdk_offboard_set_attitude_rate(plugin._require_handle(), c)
        except Exception as exc:
            raise _wrap(exc, "send setpoint") from exc
        if code != self._offboard_success:
            from mavsdk.plugins.offboard.offboard import OffboardResult

            name = OffboardResult(code).name if code in OffboardResult._value2member_map_ else code
            raise VehicleError(f"send setpoint failed: {name}")

    def _make_server_utility(self, system) -> None:
        """MAVSDK's server-utility plugin (STATUSTEXT out), made at connect: a few ms once."""
        from mavsdk.asyncio.plugins.server_utility import ServerUtilityAsync

        self._server_utility = ServerUtilityAsync(system)

    def send_status_text(self, severity: str, text: str) -> None:
        """Send one STATUSTEXT from this component (MAV_SEVERITY name, ``STATUS_TEXT_SEVERITIES``;
        text up to 50 characters) through MAVSDK's server-utility plugin.

        Like ``send`` the C call only queues one message, so it runs on the caller's thread.
        The ground station sees it only if the autopilot forwards this link's traffic.
        """
        if severity not in STATUS_TEXT_SEVERITIES:
            raise ValueError(
                f"severity {severity!r} is not allowed; expected one of "
                + ", ".join(STATUS_TEXT_SEVERITIES)
            )
        self._require()
        from mavsdk.asyncio.plugins.server_utility import StatusTextType

        if self._server_utility is None:
            self._make_server_utility(self._system)
        try:
            self._server_utility._plugin.send_status_text(StatusTextType[severity.upper()], text)
        except Exception as exc:
            raise _wrap(exc, "send status text") from exc

    async def start_offboard(self, initial: RateSetpoint) -> None:
        """Send `initial` first (PX4 refuses offboard without a recent setpoint),
        then switch to offboard.
        """
        await self.send(initial)
        await self._offboard_command("start offboard", lambda offboard: offboard.start())

    async def stop_offboard(self) -> None:
        """Leave offboard (PX4 goes to Hold, ArduCopter to BRAKE)."""
        await self._offboard_command("stop offboard", lambda offboard: offboard.stop())

    async def _offboard_command(self, what: str, call: Callable[[Any], Any]) -> None:
        """A blocking start/stop of MAVSDK's offboard plugin on its own thread, counted until
        that thread returns (a timeout here does not end it), so ``release_offboard`` never
        destroys the plugin under it."""
        self._require()
        plugin = self._offboard._plugin
        await self._do(what, lambda: call(plugin), offboard=True)

    def emergency_stop(self, hover: RateSetpoint) -> float:
        """Send ``hover``, then stop offboard, synchronously from any thread; returns the link
        clock's time the hover went out.

        For the stall watchdog: it must act while the event loop is blocked, so this bypasses
        asyncio and calls MAVSDK's thread-safe C functions directly (the stop waits for the
        autopilot's answer, up to MAVSDK's own timeout). Counted like every blocking call, so
        neither ``close`` nor ``release_offboard`` destroys MAVSDK or the plugin under it.
        VehicleError if not connected or MAVSDK fails.
        """
        rate = self._attitude_rate(hover)
        offboard = self._offboard
        if self._system is None or offboard is None:
            raise VehicleError("emergency stop: not connected")
        plugin = offboard._plugin
        self._count_call(1, offboard=True)
        try:
            plugin.set_attitude_rate(rate)
            sent_s = self._clock()
            plugin.stop()
            return sent_s
        except Exception as exc:
            raise _wrap(exc, "emergency stop") from exc
        finally:
            self._count_call(-1, offboard=True)

    def release_offboard(self) -> bool:
        """Stop MAVSDK's own 20 Hz re-sending of the last setpoint without commanding any mode.

        For a release (link lost, autopilot rebooted, the pilot or the autopilot left offboard):
        the autopilot keeps the mode it chose, which ``stop_offboard`` (a Hold command) would
        override. MAVSDK has no call for this, but destroying its offboard plugin ends the resend,
        so the link swaps in a fresh plugin: a sub-millisecond call that waits for nothing on the
        network. Returns False (and changes nothing) while a start/stop offboard is in flight
        (MAVSDK is inside that plugin): call again once it has returned.
        """
        if self._system is None or self._offboard is None:
            return True
        if self._offboard_calls:
            return False
        from mavsdk.asyncio.plugins.offboard import OffboardAsync

        old, self._offboard = self._offboard, OffboardAsync(self._system)
        plugin = getattr(old, "_plugin", None)
        if plugin is not None and hasattr(plugin, "destroy"):
            try:
                plugin.destroy()
            except Exception as exc:
                raise _wrap(exc, "release offboard") from exc
        return True

    async def offboard_active(self) -> bool:
        """Whether MAVSDK believes offboard is active."""
        self._require()
        try:
            return bool(await self._offboard.is_active())
        except Exception as exc:
            raise _wrap(exc, "offboard is_active") from exc

    async def arm(self) -> None:
        """Arm the motors.

        ArduCopter refuses to arm in LAND and BRAKE, and MAVSDK, seeing LAND, would switch to
        BRAKE first; so after a landing the link puts ArduCopter back in GUIDED before arming.
        MAVSDK's own idea of the mode can lag the link's by a heartbeat (seen on ArduCopter SITL:
        GUIDED set, then MAVSDK's arm switched to BRAKE and was refused), so a refusal that left
        ArduCopter in such a mode is tried once more, from GUIDED again.
        """
        for attempt in (1, 2):
            if self.autopilot == "ardupilot" and self._flight_mode in _ARDUPILOT_NOT_ARMABLE:
                await self._ardupilot_set_mode(_ARDUPILOT_GUIDED)
                await self.wait_for(
                    lambda t: t.flight_mode == "OFFBOARD", 3.0, "GUIDED before arming"
                )
                await asyncio.sleep(1.2 if attempt == 2 else 0.0)  # one heartbeat for MAVSDK
            try:
                await self._do("arm", lambda: self._action._plugin.arm())
                return
            except VehicleError:
                retry = (
                    self.autopilot == "ardupilot" and self._flight_mode in _ARDUPILOT_NOT_ARMABLE
                )
                if attempt == 2 or not retry:
                    raise

    async def _ardupilot_set_mode(self, custom_mode: int) -> None:
        """DO_SET_MODE with an ArduCopter custom mode, through MAVSDK's MAVLink-direct plugin."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkMessage

        fields = {
            "target_system": await self._system.get_system_id(),
            "target_component": 1,
            "command": 176,
            "confirmation": 0,
            "param1": 1.0,
            "param2": float(custom_mode),
            "param3": 0.0,
            "param4": 0.0,
            "param5": 0.0,
            "param6": 0.0,
            "param7": 0.0,
        }
        msg = MavlinkMessage("COMMAND_LONG", 0, 0, fields["target_system"], 1, json.dumps(fields))
        reply = await self._do("set mode", lambda: self._direct._plugin.send_command(msg))
        ack = json.loads(reply.fields_json or "{}") if reply is not None else {}
        if ack.get("result") != 0:
            raise VehicleError(
                f"set mode {custom_mode} failed: MAV_RESULT {ack.get('result', 'none')}"
            )

    async def disarm(self) -> None:
        """Disarm the motors (refused in the air)."""
        await self._do("disarm", lambda: self._action._plugin.disarm())

    async def takeoff(self, altitude_m: float | None = None) -> None:
        """Take off to altitude_m above home (or the autopilot's default)."""
        if altitude_m is not None:
            if not (math.isfinite(altitude_m) and 0.5 <= altitude_m <= 500.0):
                raise ValueError(
                    f"altitude_m={altitude_m!r} is not allowed: expected a number in [0.5, 500]"
                )
            await self._do(
                "set takeoff altitude",
                lambda: self._action._plugin.set_takeoff_altitude(float(altitude_m)),
            )
        await self._do("takeoff", lambda: self._action._plugin.takeoff())

    async def land(self) -> None:
        """Land where the vehicle is."""
        await self._do("land", lambda: self._action._plugin.land())

    async def hold(self) -> None:
        """Stop and hold position (PX4 Hold, ArduCopter BRAKE)."""
        await self._do("hold", lambda: self._action._plugin.hold())

    async def set_param_int(self, name: str, value: int) -> None:
        """Set an integer autopilot parameter (e.g. ArduCopter GUID_OPTIONS)."""
        from mavsdk.asyncio.plugins.param import ParamAsync

        self._require()
        param = ParamAsync(self._system)
        await self._do(f"set {name}", lambda: param._plugin.set_param_int(name, int(value)))

    async def set_param_float(self, name: str, value: float) -> None:
        """Set a float autopilot parameter."""
        from mavsdk.asyncio.plugins.param import ParamAsync

        self._require()
        param = ParamAsync(self._system)
        await self._do(f"set {name}", lambda: param._plugin.set_param_float(name, float(value)))
