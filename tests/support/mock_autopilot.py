"""Test helpers around the mock autopilot (owned by the link part): start it on a free loopback port, link to it.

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
    """Arm, take off and wait until the vehicle holds near altitude_m (PX4 Hold or ArduCopter GUIDED)."""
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
