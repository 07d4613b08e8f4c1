"""MockAutopilot:
runs a PX4 or ArduCopter mock in its own thread on the real clock, behind a faulty radio.

Use it in-process (tests, benchmarks) or through ``teleopd mock-vehicle``::

    with MockAutopilot(MockConfig(autopilot="px4", url="udpout://127.0.0.1:14540")) as mock:
        ... connect MAVSDK to mock.client_url ...
        mock.setpoints_received.snapshot()

Runtime controls (thread-safe, effective when they return): ``set_drop``, ``set_latency``,
``freeze(seconds)``, ``reboot()``, ``set_refuse_offboard``, ``rc_switch(mode)``,
``set_param(name, value)``, ``inject(packet)`` (bytes from another sender on the same radio,
see ``vehicle.mock.foreign``). Read-outs: ``flight_mode``, ``armed``, ``in_air``,
``landed_state``, ``state`` (a `VehicleState`), ``status_texts`` (sent), ``received_texts``
and ``peer_heartbeats`` (what the companion sent and how it introduced itself), ``boot_count``,
``cpu_time_s`` (the mock thread's own CPU time).
"""

from __future__ import annotations

import math
import queue
import select
import socket
import threading
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from vehicle.mock.ardupilot import ArduCopterAutopilot
from vehicle.mock.config import MockConfig
from vehicle.mock.core import AutopilotCore
from vehicle.mock.faults import DelayLine, FaultState
from vehicle.mock.px4 import Px4Autopilot
from vehicle.mock.record import SetpointRecord
from vehicle.mock.transport import TcpServerEndpoint, open_endpoint, parse_url

FLAVOURS: dict[str, type[AutopilotCore]] = {"px4": Px4Autopilot, "ardupilot": ArduCopterAutopilot}
REBOOT_SILENCE_S = 2.0  # a rebooting autopilot says nothing while it boots
MAX_CATCHUP_STEPS = 25  # physics steps per wake-up before the clock is declared overrun


class GroundStationPort:
    """The mock's ground-station link: a UDP socket on 127.0.0.1 whose MAVLink messages the
    mock forwards, whole and unchanged, to the companion link."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.local_port: int = self.sock.getsockname()[1]
        self._parser = mavlink.MAVLink(None, 0, 0)
        self._parser.robust_parsing = True
        self.forwarded = 0

    def sockets(self) -> list[socket.socket]:
        """Sockets to wait on."""
        return [self.sock]

    def read_messages(self) -> list[bytes]:
        """Every whole MAVLink message waiting now, as its own bytes (garbage dropped)."""
        out: list[bytes] = []
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return out
            for msg in self._parser.parse_buffer(data) or ():
                if msg.get_type() != "BAD_DATA":
                    out.append(bytes(msg.get_msgbuf()))

    def close(self) -> None:
        """Release the socket."""
        self.sock.close()


class MockAutopilot:
    """A mock autopilot with its radio, stepped at `physics_hz` in a daemon thread."""

    def __init__(self, config: MockConfig | None = None) -> None:
        self.config = config if config is not None else MockConfig()
        self.faults = FaultState(self.config.faults, seed=self.config.seed)
        self.setpoints_received = SetpointRecord()
        self._core: AutopilotCore | None = None
        self._endpoint = None
        self._gcs_link: GroundStationPort | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._injected: queue.SimpleQueue = queue.SimpleQueue()
        self.packets_injected = 0
        self._error: BaseException | None = None
        self.cpu_time_s = 0.0
        self.overruns = 0
        self.packets_in = 0
        self.packets_out = 0

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> MockAutopilot:
        """Open the endpoint (errors raise here) and start the simulation thread."""
        if self._thread is not None:
            raise RuntimeError("mock already started")
        self._endpoint = open_endpoint(self.config.url)
        if self.config.gcs_port is not None:
            self._gcs_link = GroundStationPort(self.config.gcs_port)
        flavour = FLAVOURS[self.config.autopilot]
        self._core = flavour(self.config, self.faults, self.setpoints_received, time.monotonic())
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._run, name=f"mock-{self.config.autopilot}", daemon=True
        )
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the thread and close the endpoint."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None
        if self._endpoint is not None:
            self._endpoint.close()
            self._endpoint = None
        if self._gcs_link is not None:
            self._gcs_link.close()
            self._gcs_link = None

    def __enter__(self) -> MockAutopilot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def running(self) -> bool:
        """True while the simulation thread runs."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def error(self) -> BaseException | None:
        """The exception that ended the simulation thread, if any."""
        return self._error

    # ------------------------------------------------------------------ addresses
    @property
    def local_port(self) -> int:
        """The port the mock's socket is bound to."""
        if self._endpoint is None:
            raise RuntimeError("mock not started")
        return self._endpoint.local_port

    @property
    def gcs_port(self) -> int | None:
        """The UDP port a ground station sends to (None without ``MockConfig.gcs_port``)."""
        return self._gcs_link.local_port if self._gcs_link is not None else None

    @property
    def gcs_forwarded(self) -> int:
        """Ground-station messages forwarded to the companion link so far."""
        return self._gcs_link.forwarded if self._gcs_link is not None else 0

    @property
    def client_url(self) -> str:
        """The MAVSDK connection URL that reaches this mock."""
        url = parse_url(self.config.url)
        host = "127.0.0.1" if url.host in ("0.0.0.0", "", "localhost") else url.host
        if url.scheme == "udpout":
            return f"udpin://{host}:{url.port}"
        if url.scheme == "udpin":
            return f"udpout://{host}:{self.local_port}"
        return f"tcpout://{host}:{self.local_port}"

    # ------------------------------------------------------------------ read-outs
    @property
    def core(self) -> AutopilotCore:
        """The autopilot model (read it; change it only through the controls below)."""
        if self._core is None:
            raise RuntimeError("mock not started")
        return self._core

    @property
    def flight_mode(self) -> str:
        """The autopilot's own mode name (PX4: HOLD, TAKEOFF, OFFBOARD, LAND...;
        ArduCopter: GUIDED...).
        """
        return self.core.flight_mode

    @property
    def armed(self) -> bool:
        """Whether the motors are armed."""
        return self.core.armed

    @property
    def in_air(self) -> bool:
        """Whether the autopilot considers itself flying."""
        return self.core.in_air

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE as sent in EXTENDED_SYS_STATE."""
        return self.core.landed_state

    @property
    def state(self):
        """The simulated `VehicleState` (ground truth)."""
        return self.core.state

    @property
    def status_texts(self) -> list[tuple[float, int, str]]:
        """Every STATUSTEXT sent: (monotonic time, severity, text)."""
        return list(self.core.status_texts)

    @property
    def received_texts(self) -> list:
        """Every STATUSTEXT received from the companion (``ReceivedText``), oldest first."""
        return list(self.core.received_texts)

    @property
    def peer_heartbeats(self) -> dict[tuple[int, int], int]:
        """(system id, component id) -> MAV_TYPE of every peer whose HEARTBEAT arrived."""
        return dict(self.core.peer_heartbeats)

    @property
    def boot_count(self) -> int:
        """How many times the autopilot has booted (1 + reboots)."""
        return self.core.boot_count

    def param(self, name: str) -> float:
        """A parameter's current value."""
        return self.core.param(name)

    # ------------------------------------------------------------------ controls
    def _call(self, fn: Callable[[AutopilotCore, float], None], timeout_s: float = 2.0) -> None:
        """Run fn(core, now) on the mock thread and wait until it has run."""
        if not self.running:
            fn(self.core, time.monotonic())
            return
        done = threading.Event()
        box: list[BaseException] = []

        def wrapped(core: AutopilotCore, now: float) -> None:
            try:
                fn(core, now)
            except BaseException as exc:  # hand it to the caller
                box.append(exc)
            finally:
                done.set()

        self._calls.put(wrapped)
        if not done.wait(timeout_s):
            raise TimeoutError("mock thread did not run the control in time")
        if box:
            raise box[0]

    def set_drop(self, to_vehicle: float | None = None, from_vehicle: float | None = None) -> None:
        """Drop this fraction of packets towards / from the vehicle."""
        self.faults.set_drop(to_vehicle, from_vehicle)

    def set_latency(self, latency_s: float, jitter_s: float = 0.0) -> None:
        """Add latency plus uniform jitter to every packet each way."""
        self.faults.set_latency(latency_s, jitter_s)

    def freeze(self, seconds: float) -> None:
        """Stop sending and receiving for `seconds` (the vehicle keeps flying on its own)."""
        if not (
            isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 600
        ):
            raise ValueError(f"freeze seconds must be in (0, 600], got {seconds!r}")
        self._call(lambda core, now: self._start_freeze(now + seconds))

    def _start_freeze(self, until_s: float) -> None:
        self.faults.freeze_until(until_s)
        self._outbound.clear()
        self._inbound.clear()

    def reboot(self, silence_s: float = REBOOT_SILENCE_S) -> None:
        """Reboot the autopilot: silent for `silence_s` while it boots, then a new boot time,
        disarmed on the ground, default mode and streams (ArduCopter: nothing until asked again)."""

        def do(core: AutopilotCore, now: float) -> None:
            if silence_s > 0:
                self._start_freeze(now + silence_s)
            core.boot(now + silence_s)

        self._call(do)

    def set_refuse_offboard(self, refuse: bool) -> None:
        """Refuse (True) or allow switching to offboard / GUIDED."""
        self.faults.set_refuse_offboard(refuse)

    def rc_switch(self, mode: str | None = None) -> None:
        """The pilot's RC mode switch takes the vehicle out of offboard (PX4: POSCTL, ArduCopter:
        LOITER).
        """
        if mode is None:
            mode = "POSCTL" if self.config.autopilot == "px4" else "LOITER"
        self._call(lambda core, now: core.rc_switch(mode))

    def set_param(self, name: str, value: float) -> None:
        """Set an autopilot parameter directly."""
        self._call(lambda core, now: core.set_param(name, value))

    def inject(self, packet: bytes) -> None:
        """Put ``packet`` on the radio towards the client as another device on the vehicle's
        MAVLink network would: beside the autopilot's own traffic, not through its delay line,
        and not silenced by ``freeze`` or a reboot (those model the autopilot, not the bus)."""
        if not isinstance(packet, (bytes, bytearray)):
            raise ValueError(f"inject takes bytes, got {type(packet).__name__}")
        self._injected.put(bytes(packet))

    # ------------------------------------------------------------------ the loop
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as exc:  # surfaced through .error and .running
            self._error = exc

    def _loop(self) -> None:
        core = self.core
        endpoint = self._endpoint
        keep_order = isinstance(endpoint, TcpServerEndpoint)
        self._inbound: DelayLine = DelayLine(self.faults, to_vehicle=True, keep_order=keep_order)
        self._outbound: DelayLine = DelayLine(self.faults, to_vehicle=False, keep_order=keep_order)
        inbound, outbound = self._inbound, self._outbound
        parser = mavlink.MAVLink(None, 0, 0)
        parser.robust_parsing = True
        faults = self.faults
        dt = 1.0 / self.config.physics_hz
        next_phys = time.monotonic()
        cpu_start = time.thread_time()
        while not self._stop.is_set():
            now = time.monotonic()
            deadline = min(next_phys, core.next_emit_s())
            for line in (inbound, outbound):
                nr = line.next_release_s()
                if nr is not None and nr < deadline:
                    deadline = nr
            timeout = min(max(deadline - now, 0.0), 0.05)
            gcs = self._gcs_link
            sockets = endpoint.sockets() + (gcs.sockets() if gcs is not None else [])
            readable, _, _ = select.select(sockets, [], [], timeout)
            now = time.monotonic()
            if gcs is not None and gcs.sock in readable:
                # the autopilot forwards the ground station's link to the companion's (once the
                # companion introduced itself); frozen or rebooting, it forwards nothing
                forward = core.last_gcs_heartbeat_s is not None and not faults.is_frozen(now)
                for packet in gcs.read_messages():
                    if forward:
                        endpoint.write(packet)
                        gcs.forwarded += 1
            if readable:
                frozen = faults.is_frozen(now)
                for chunk in endpoint.read():
                    if frozen:
                        continue
                    for msg in parser.parse_buffer(chunk) or ():
                        if msg.get_type() == "BAD_DATA":
                            continue
                        self.packets_in += 1
                        inbound.push(msg, now)
            while True:
                try:
                    call = self._calls.get_nowait()
                except queue.Empty:
                    break
                call(core, now)
            for msg in inbound.pop_due(now):
                core.handle(msg, now)
            steps = 0
            while next_phys <= now and steps < MAX_CATCHUP_STEPS:
                next_phys += dt
                core.step(dt, next_phys)
                steps += 1
            if now - next_phys > 0.1:
                self.overruns += 1
                next_phys = now + dt
            core.emit_due(now)
            if core.outbox:
                frozen = faults.is_frozen(now)
                for packet in core.outbox:
                    if not frozen:
                        outbound.push(packet, now)
                core.outbox.clear()
            for packet in outbound.pop_due(now):
                endpoint.write(packet)
                self.packets_out += 1
            while not self._injected.empty():
                endpoint.write(self._injected.get_nowait())
                self.packets_injected += 1
            self.cpu_time_s = time.thread_time() - cpu_start
