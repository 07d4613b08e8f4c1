"""The mock's small parts: config validation, URLs, the lossy delay line, the setpoint record."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vehicle.mock.config import FaultConfig, MockConfig
from vehicle.mock.faults import DelayLine, FaultState
from vehicle.mock.record import ReceivedSetpoint, SetpointRecord
from vehicle.mock.transport import parse_url


def test_config_defaults_per_autopilot() -> None:
    assert MockConfig().url == "udpout://127.0.0.1:14540"
    assert MockConfig(autopilot="ardupilot").url == "tcpin://127.0.0.1:5760"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"autopilot": "inav"}, "autopilot"),
        ({"physics_hz": 10.0}, "physics_hz"),
        ({"physics_hz": float("nan")}, "physics_hz"),
        ({"url": "http://x:1"}, "url"),
        ({"url": "udpout://127.0.0.1:99999"}, "url"),
        ({"ekf_ready_s": -1.0}, "ekf_ready_s"),
    ],
)
def test_bad_config_names_the_key(kwargs, name) -> None:
    with pytest.raises(ValueError, match=name):
        MockConfig(**kwargs)


def test_bad_faults_name_the_key() -> None:
    with pytest.raises(ValueError, match="drop_to_vehicle"):
        FaultConfig(drop_to_vehicle=1.5)
    state = FaultState(FaultConfig())
    with pytest.raises(ValueError, match="latency_s"):
        state.set_latency(-0.1)
    assert state.latency_s == 0.0  # unchanged


def test_parse_url_forms() -> None:
    assert parse_url("udpout://127.0.0.1:14540").port == 14540
    assert parse_url("udpout:127.0.0.1:14540").scheme == "udpout"  # pymavlink spelling
    assert parse_url("tcpin://:5760").host == "0.0.0.0"


def test_delay_line_drops_the_configured_fraction() -> None:
    faults = FaultState(FaultConfig(drop_to_vehicle=0.3), seed=7)
    line: DelayLine[int] = DelayLine(faults, to_vehicle=True, keep_order=False)
    for i in range(10_000):
        line.push(i, 0.0)
    kept = line.pop_due(0.0)
    assert 0.27 < 1 - len(kept) / 10_000 < 0.33
    assert line.dropped == 10_000 - len(kept)


@settings(max_examples=30, deadline=None)
@given(
    latency=st.floats(0.0, 0.2),
    jitter=st.floats(0.0, 0.2),
    times=st.lists(st.floats(0.0, 10.0), min_size=1, max_size=40),
)
def test_delay_line_releases_after_latency_and_tcp_keeps_order(latency, jitter, times) -> None:
    faults = FaultState(FaultConfig(latency_s=latency, jitter_s=jitter), seed=1)
    line: DelayLine[tuple[int, float]] = DelayLine(faults, to_vehicle=False, keep_order=True)
    times = sorted(times)
    for i, t in enumerate(times):
        line.push((i, t), t)
    assert line.pop_due(times[0] + latency - 1e-9) == [] or latency == 0.0
    out = line.pop_due(times[-1] + latency + jitter + 1e-6)
    assert [i for i, _ in out] == list(range(len(times)))  # all released, in order


def test_record_is_bounded_and_counts_everything() -> None:
    record = SetpointRecord(max_len=5)
    for i in range(8):
        record.append(ReceivedSetpoint(float(i), i, 128, 0.0, 0.0, 0.0, 0.5, "OFFBOARD", True))
    assert len(record) == 5 and record.total == 8
    assert [s.time_boot_ms for s in record.since(6.0)] == [6, 7]


def test_timesync_requests_are_answered() -> None:
    from tests.support.mock_autopilot import SimulatedMock

    sim = SimulatedMock("px4")
    sim.run(0.5)
    sim.deliver(sim.gcs.timesync_encode(0, 123456789))
    reply = sim.take("TIMESYNC")
    assert len(reply) == 1 and reply[0].ts1 == 123456789 and reply[0].tc1 > 0
