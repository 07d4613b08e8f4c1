"""The link believes the autopilot's own system id, whatever it is (PX4 SITL instance N speaks
as system N + 1): the telemetry source guard takes it from the autopilot found on the link,
not a fixed 1. The mock speaks as system 2 here; the tier in tests/sitl checks the real PX4."""

from __future__ import annotations

import pytest

from tests.support.mock_autopilot import connected_link, fly_to_hover, running_mock

# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]


async def test_an_autopilot_on_system_2_is_believed_and_flies() -> None:
    with running_mock("px4", system_id=2) as mock:
        async with connected_link(mock) as link:
            assert link.source.system_id == 2
            await fly_to_hover(link, mock, altitude_m=2.0)
            tel = link.telemetry
            assert tel.armed and tel.in_air and tel.flight_mode == "HOLD"
            assert abs(tel.relative_altitude_m - 2.0) < 0.3
            assert link.source.accepted > 100
            assert not any(k.startswith("2/1 ") for k in link.source.dropped())
