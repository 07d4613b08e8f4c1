"""Test helpers around the mock autopilot (owned by the link part):
start it on a free loopback port, link to it.

    from tests.support.mock_autopilot import running_mock, connected_link, fly_to_hover

    with running_mock("px4") as mock:              # MockAutopilot, already running
        async with connected_link(mock) as link:   # VehicleLink, connected and healthy
            await fly_to_hover(link, mock, altitude_m=2.0)
            mock.freeze(3.0); mock.set_drop(to_vehicle=0.2); mock.reboot(); mock.rc_switch()
            mock.setpoints_received.snapshot()

Pytest fixtures ``mock_px4`` and ``mock_ardupilot`` yield a running mock; import them into a
conftest.py (``from tests.support.mock_autopilot import mock_px4, mock_ardupilot``).
PX4 is wired as real PX4 SITL is: the mock sends UDP to a port the link listens on
(``udpin://127.0.0.1:<port>``); ArduCopter is a TCP server the link connects to.
"""

from __future__ import annotations

import contextlib
import socket
from collections.abc import AsyncIterator, Iterator
from typing import Any

import pytest

from vehicle.link import LinkConfig, VehicleLink
from vehicle.mock import FaultConfig, MockAutopilot, MockConfig


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nobody is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def mock_config(autopilot: str = "px4", **overrides: Any) -> MockConfig:
    """A MockConfig on a free loopback endpoint (fast estimator start for tests)."""
    url = f"udpout://127.0.0.1:{free_udp_port()}" if autopilot == "px4" else "tcpin://127.0.0.1:0"
    faults = overrides.pop("faults", FaultConfig())
    values = {"autopilot": autopilot, "url": url, "ekf_ready_s": 0.5, "faults": faults}
    values.update(overrides)
    return MockConfig(**values)


@contextlib.contextmanager
def running_mock(autopilot: str = "px4", **overrides: Any) -> Iterator[MockAutopilot]:
    """Start a mock on a free port; stop it afterwards and fail if its thread died."""
    mock = MockAutopilot(mock_config(autopilot, **overrides)).start()
    try:
        yield mock
    finally:
        mock.stop()
    if mock.error is not None:
        raise AssertionError(f"mock thread failed: {mock.error!r}") from mock.error


def link_config(mock: MockAutopilot, **overrides: Any) -> LinkConfig:
    """A LinkConfig that reaches the mock."""
    values: dict[str, Any] = {"url": mock.client_url, "connect_timeout_s": 10.0}
    values.update(overrides)
    return LinkConfig(**values)


@contextlib.asynccontextmanager
async def connected_link(
    mock: MockAutopilot, healthy: bool = True, **overrides: Any
) -> AsyncIterator[VehicleLink]:
    """A VehicleLink connected to the mock (and healthy, unless healthy=False)."""
    link = VehicleLink(link_config(mock, **overrides))
    await link.connect()
    try:
        if healthy:
            await link.wait_healthy(timeout_s=15.0)
        yield link
    finally:
        await link.close()


async def fly_to_hover(link: VehicleLink, mock: MockAutopilot, altitude_m: float = 2.0) -> None:
    """Arm, take off and wait until the vehicle holds near altitude_m
    (PX4 Hold or ArduCopter GUIDED).
    """
    await link.arm()
    await link.takeoff(altitude_m)
    await link.wait_for(
        lambda t: (
            t.in_air
            and abs(t.relative_altitude_m - altitude_m) < 0.3
            and t.flight_mode in ("HOLD", "OFFBOARD")
        ),
        timeout_s=20.0,
        what=f"hover at {altitude_m} m",
    )


@pytest.fixture
def mock_px4() -> Iterator[MockAutopilot]:
    """A running PX4-flavoured mock on a free UDP port."""
    with running_mock("px4") as mock:
        yield mock


@pytest.fixture
def mock_ardupilot() -> Iterator[MockAutopilot]:
    """A running ArduCopter-flavoured mock on a free TCP port."""
    with running_mock("ardupilot") as mock:
        yield mock


class SimulatedMock:
    """A mock flavour stepped on a simulated clock, without sockets: talk to it as a GCS would.

    sim = SimulatedMock("px4")
    sim.run(1.0)                                   # seconds of simulated time
    acks = sim.command(400, 1.0)                   # COMMAND_LONG -> the COMMAND_ACKs it caused
    sim.setpoint(yaw_rate_rad_s=0.5, thrust=0.49)  # SET_ATTITUDE_TARGET
    sim.take("HEARTBEAT")                          # decoded messages sent since the last take
    """

    def __init__(self, autopilot: str = "px4", physics_hz: float = 250.0, **overrides: Any) -> None:
        from pymavlink.dialects.v20 import ardupilotmega as mavlink

        from vehicle.mock.faults import FaultState
        from vehicle.mock.record import SetpointRecord
        from vehicle.mock.runner import FLAVOURS

        values: dict[str, Any] = {
            "autopilot": autopilot,
            "url": "udpin://127.0.0.1:0",
            "ekf_ready_s": 0.5,
        }
        values.update(overrides)
        self.config = MockConfig(**values)
        self.faults = FaultState(self.config.faults, seed=self.config.seed)
        self.record = SetpointRecord()
        self.now_s = 0.0
        self.dt_s = 1.0 / physics_hz
        self.core = FLAVOURS[autopilot](self.config, self.faults, self.record, self.now_s)
        self._gcs = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
        self._parser = mavlink.MAVLink(None, 0, 0)
        self._sent: list[Any] = []

    def _collect(self) -> None:
        for packet in self.core.outbox:
            self._sent.extend(self._parser.parse_buffer(packet) or ())
        self.core.outbox.clear()

    def run(self, seconds: float) -> None:
        """Advance physics and streams by `seconds` of simulated time."""
        for _ in range(int(round(seconds / self.dt_s))):
            self.now_s += self.dt_s
            self.core.step(self.dt_s, self.now_s)
            self.core.emit_due(self.now_s)
        self._collect()

    def deliver(self, msg: Any) -> None:
        """Hand one message (built with `gcs`) to the autopilot at the current time."""
        packet = msg.pack(self._gcs)
        for decoded in self._parser.parse_buffer(packet) or ():
            self.core.handle(decoded, self.now_s)
        self._collect()

    @property
    def gcs(self) -> Any:
        """The GCS-side pymavlink encoder (sysid 245, compid 190, as MAVSDK)."""
        return self._gcs

    def command(self, command: int, *params: float) -> list[Any]:
        """Send COMMAND_LONG; returns the COMMAND_ACKs for it."""
        p = [float(x) for x in params] + [float("nan")] * (7 - len(params))
        self.take()
        self.deliver(self._gcs.command_long_encode(1, 1, command, 0, *p))
        return [m for m in self.take("COMMAND_ACK") if m.command == command]

    def setpoint(
        self,
        roll_rate_rad_s: float = 0.0,
        pitch_rate_rad_s: float = 0.0,
        yaw_rate_rad_s: float = 0.0,
        thrust: float = 0.5,
        type_mask: int = 128,
        q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    ) -> None:
        """Send SET_ATTITUDE_TARGET (MAVSDK's form: type_mask 128, body rates, thrust)."""
        self.deliver(
            self._gcs.set_attitude_target_encode(
                self.core.time_boot_ms,
                1,
                1,
                type_mask,
                list(q),
                roll_rate_rad_s,
                pitch_rate_rad_s,
                yaw_rate_rad_s,
                thrust,
            )
        )

    def stream(self, seconds: float, rate_hz: float = 50.0, **setpoint: Any) -> None:
        """Send the same setpoint at rate_hz for `seconds`, running the simulation in between."""
        for _ in range(int(round(seconds * rate_hz))):
            self.setpoint(**setpoint)
            self.run(1.0 / rate_hz)

    def take(self, kind: str | None = None) -> list[Any]:
        """Messages sent since the last take: all of them, or only (and only removing) one type."""
        self._collect()
        if kind is None:
            sent, self._sent = self._sent, []
            return sent
        taken = [m for m in self._sent if m.get_type() == kind]
        self._sent = [m for m in self._sent if m.get_type() != kind]
        return taken

    def last(self, kind: str) -> Any:
        """The latest message of a type sent since the last take (None if none),
        keeping the rest.
        """
        self._collect()
        for m in reversed(self._sent):
            if m.get_type() == kind:
                return m
        return None
