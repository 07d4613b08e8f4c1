"""The link asks the autopilot for only the streams the daemon reads (``link.streams: daemon``,
vehicle/stream_rates.py) and gives the autopilot its rates back on close: real MAVSDK against
the mock over loopback, the mock's own stream table read before, during and after.
"""

from __future__ import annotations

import pytest

from tests.support.mock_autopilot import connected_link, running_mock
from vehicle.link import LinkConfig
from vehicle.stream_rates import UNUSED_STREAMS, daemon_streams

# load_tolerant: the assertions are on the flown state and the messages, with second-scale
# timeouts, not on tick timing: they passed beside two CPU hogs at load average 5
pytestmark = [pytest.mark.integration, pytest.mark.load_tolerant]

ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED, HIGHRES_IMU = 30, 31, 32, 105


def _rates_hz(mock) -> dict[int, float]:
    return {msg_id: round(1.0 / s, 3) for msg_id, s in mock.core.intervals_s.items()}


async def test_px4_streams_cut_to_the_plan_and_restored_on_close() -> None:
    with running_mock("px4") as mock:
        defaults = _rates_hz(mock)
        assert defaults[ATTITUDE] == 100.0 and ATTITUDE_QUATERNION in defaults  # PX4's own
        async with connected_link(mock, telemetry_rate_hz=40.0) as link:
            during = _rates_hz(mock)
            assert during[ATTITUDE] == 40.0 and during[LOCAL_POSITION_NED] == 40.0
            for msg_id, _name in UNUSED_STREAMS:
                assert msg_id not in during, f"{msg_id} still streamed"
            assert link.rate_request_failures == []
            # what the link touched is exactly what the mock streams and has changed
            assert ATTITUDE in link.streams_touched and HIGHRES_IMU in link.streams_touched
            assert sum(during.values()) < 0.6 * sum(defaults.values())
            assert link.telemetry.connected  # the daemon's telemetry still flows
        assert _rates_hz(mock) == defaults  # every stream back at PX4's default
        assert link.streams_touched == frozenset()


async def test_ardupilot_gets_only_the_plan_and_nothing_after_close() -> None:
    with running_mock("ardupilot") as mock:
        defaults = _rates_hz(mock)  # ArduCopter with SRn_ rates 0: the heartbeat alone
        async with connected_link(mock) as link:
            during = _rates_hz(mock)
            plan = daemon_streams("ardupilot", link.config.telemetry_rate_hz, 5.0)
            wanted = {r.msg_id: r.rate_hz for r in plan if r.rate_hz > 0}
            assert {k: v for k, v in during.items() if k != 0} == wanted
            assert ATTITUDE_QUATERNION not in during  # MAVSDK's own requests asked for it
        assert _rates_hz(mock) == defaults


async def test_mavsdk_streams_leave_the_rest_on_and_restore_nothing() -> None:
    with running_mock("px4") as mock:
        defaults = _rates_hz(mock)
        async with connected_link(mock, streams="mavsdk") as link:
            during = _rates_hz(mock)
            assert during[HIGHRES_IMU] == defaults[HIGHRES_IMU]  # nobody turned it off
            assert link.streams_touched == frozenset()
        assert _rates_hz(mock)[ATTITUDE] == 50.0  # MAVSDK's request outlives the link


def test_streams_key_names_its_choices() -> None:
    with pytest.raises(ValueError, match=r"link\.streams: value .*'daemon', 'mavsdk'"):
        LinkConfig(streams="none")
