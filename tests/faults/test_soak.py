"""The CI soak: two simulated minutes of the service's own ticks against the PX4 mock core.

Asserts behaviour only (no timing): every record reaches the log, rotation keeps the log
bounded and the kept parts are contiguous up to the last tick, every setpoint is sane and
received, the vehicle stays in Offboard, and memory does not grow; and that it is the
service that flies (the pilot's engage through its settle wait, its texts on the wire, its
stall watchdog judging its ticks and not the soak's bookkeeping). ``make soak`` runs the
simulated hour and reports the deadline-miss trend (``teleopd bench soak``).
"""

from __future__ import annotations

import dataclasses
import time

import pytest

from bench.soak import SoakFlight, soak
from daemon.cli import main as teleopd
from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.statemachine import State
from lab.faultplan import FaultPlan

pytestmark = [pytest.mark.faults, pytest.mark.slow]


@pytest.mark.timeout(900)  # 6000 real inference ticks: about a minute on an idle 2-core box
def test_two_simulated_minutes_lose_nothing_and_stay_bounded(tmp_path) -> None:
    """120 s at 50 Hz with a tiny rotation limit, so the log rotates and prunes many times."""
    result = soak(
        120.0,
        log_dir=tmp_path / "logs",
        log_max_file_mb=0.05,
        log_max_files=3,
        seed=3,
        progress=False,
    )
    log = result["log"]
    assert result["ticks"] == 6000
    assert log["lost_records"] == 0 and log["rows_dropped"] == 0
    assert log["rows_written"] == 6000
    assert log["parts_created"] > log["parts_kept"] == 3
    assert log["kept_contiguous_to_last_tick"]
    assert log["bounded"]
    sp = result["setpoints"]
    assert sp["bad_setpoints"] == 0
    assert sp["sent"] == sp["received_by_mock"] == 6000
    assert result["vehicle"]["final_mode"] == "OFFBOARD" and result["vehicle"]["armed"]
    assert (
        3.0 < result["vehicle"]["altitude_m"]["min"] <= result["vehicle"]["altitude_m"]["max"] < 7.0
    )
    assert result["rss_mb"]["growth_after_warmup"] <= 5.0
    assert (tmp_path / "logs").stat().st_mode & 0o777 == 0o750
    # per bucket: the pipeline's state and the learner's workload do not grow with flight time
    buckets = result["buckets"]
    assert len(buckets) == 6 and sum(b["ticks"] for b in buckets) == 6000
    assert all(b["assist_share"] == 1.0 and b["submitted_share"] == 1.0 for b in buckets)
    # the default learner is the learned centre (intent.centre: fixed size, no LWPR field), so
    # the noise queue's front fields stay 0; with an LWPR-sized prior they must stay bounded
    rfs = [b["front_rfs_mean"] for b in buckets]
    assert max(rfs) <= 1.2 * min(rfs)
    objects = [b["gc_tracked_objects"] for b in buckets[1:]]
    assert max(objects) <= 1.02 * min(objects)
    assert all(b["probe_cpu_us"] > 0 and b["infer_cpu_p50_over_probe"] > 0 for b in buckets)
    assert [b["log_part"] for b in buckets] == sorted(b["log_part"] for b in buckets)


def test_bench_soak_rejects_a_bad_duration(capsys: pytest.CaptureFixture) -> None:
    """Bad usage is exit 2 with a message, and no JSON."""
    assert teleopd(["bench", "soak", "--sim-seconds", "-5", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "--sim-seconds" in err


async def test_the_soak_flies_the_service_whose_watchdog_judges_its_ticks_only(tmp_path) -> None:
    """The pilot's engage goes through the service (the settle wait, offboard started and seen
    in the autopilot's heartbeat, the ground-station text on the wire); real time the soak
    spends between ticks is not a stall, a tick that blocks the loop for twice
    ``control.stall_ms`` is: the watchdog trips, hover and Hold reach the autopilot, the
    service goes to FAILSAFE."""
    cfg = load_config(SIM_CONFIG_PATH)
    log_cfg = dataclasses.replace(cfg.log, enabled=True, dir=str(tmp_path / "logs"))
    flight = SoakFlight(dataclasses.replace(cfg, log=log_cfg), seed=1, probe=False)
    await flight.take_off_and_engage()
    service = flight.service
    try:
        assert service.sm.mode.state is State.OFFBOARD_ASSIST and service.offboard_confirmed
        assert service.stats.engage_waits == 1 and service.stats.engage_refusals == 0
        assert flight.vehicle.core.flight_mode == "OFFBOARD"
        assert any("engaged" in t.text for t in flight.vehicle.core.received_texts)
        stall_s = cfg.control.stall_ms / 1000.0
        for _ in range(10):
            await flight.tick()
        time.sleep(2 * stall_s)  # the soak's own work between two ticks
        for _ in range(10):
            await flight.tick()
        assert service.watchdog.trips == 0 and service.sm.mode.state is State.OFFBOARD_ASSIST
        # a service built as the field builds it keeps no per-tick timing traces (they are the
        # lab's, for its latency benchmarks): its memory does not grow with the flight's length
        assert service.stats.setpoints_sent >= 20 and service.stats.ticks >= 20
        assert service.stats.tick_start_s == service.stats.lag_ms == service.stats.sent == []
        service.faults = FaultPlan(
            loop_stall_at_tick=flight.tick_number, loop_stall_ms=2000.0 * stall_s
        )
        events = []
        for _ in range(2):  # the first blocks the loop (then hears of the trip)
            await flight.tick()
            events += flight.row["events"].split("|")
        assert "watchdog_tripped" in events and "OFFBOARD_ASSIST->FAILSAFE" in events
        assert service.watchdog.trips == 1 and flight.link.emergency_stops == 1
        assert not service.sm.mode.offboard and flight.vehicle.core.flight_mode == "HOLD"
    finally:
        await flight.finish(flight.tick_number - flight.first_tick)
