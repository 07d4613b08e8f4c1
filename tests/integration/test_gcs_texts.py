"""Ground-station texts end to end: the real daemon, real MAVSDK and pygame on an SDL virtual
joystick against the PX4- and the ArduCopter-flavoured mock, which records every STATUSTEXT it
receives.

One scripted flight per flavour goes through every announced state change: engaged (with a
worker crash at the first job: assist lost, worker restarting, worker back), assistance off and
on, assistance toggled at 10 Hz for 3 s, a run of raw fallbacks (a slow-worker window), the
stick unplugged in flight (hover, then released) and plugged back, re-engaged, the stall
watchdog, shutdown. Each text must reach the mock within 2 ticks of the tick that changed
state, and the flapping toggle must give at most one text per second.
"""

from __future__ import annotations

import asyncio
import dataclasses
import time

import pytest

from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.flightlog import read_flight_log
from daemon.joystick import JoystickReader
from daemon.statemachine import OFFBOARD_STATES, State
from lab.faultplan import FaultPlan
from lab.flight import fly
from tests.support.flight_script import hold as _hold
from tests.support.flight_script import until as _until
from tests.support.mock_autopilot import connected_link, mock_config
from tests.support.virtual_joystick import VirtualJoystick
from vehicle.link import MAV_COMP_ID_ONBOARD_COMPUTER
from vehicle.mock.process import MockProcess

pytestmark = [pytest.mark.integration, pytest.mark.slow]

ENGAGE, ASSIST = 0, 1
MAV_TYPE_ONBOARD_CONTROLLER = 18
SLOW_FROM_TICK, SLOW_TICKS = 900, 60  # a 40 ms worker delay: misses every other tick, 1.2 s
STALL_AT_TICK = 1300
#: the lab's faults for the flight: a worker crash at the first job (just after engaging), the
#: slow window, a 1.5 s loop stall
FAULTS = FaultPlan(
    worker_crash_at_tick=0,
    worker_delay_ms=40.0,
    worker_delay_from_tick=SLOW_FROM_TICK,
    worker_delay_ticks=SLOW_TICKS,
    loop_stall_at_tick=STALL_AT_TICK,
    loop_stall_ms=1500.0,
)
# the windows sit just after the script's scripted part: it ends its flapping by tick ~640 and
# re-engages by ~1150 at a load average of 5.7 (measured), and the test asserts it did not run late
LOAD_SLACK_S = 0.25
LENIENT_LINK = {"heartbeat_timeout_s": 5.0, "message_timeout_s": 5.0}
# what each condition's texts start with
CONDITION_WORDS = {
    "engage": (
        "teleopd: engaged",
        "teleopd: released",
        "teleopd: stick lost too long",
        "teleopd: loop back after a stall",
    ),
    "assist": ("teleopd: assist on", "teleopd: raw (assist off)"),
    "worker": ("teleopd: assist lost: worker", "teleopd: worker back"),
    "restart": ("teleopd: worker restarting",),
    "fallback": ("teleopd: assist late", "teleopd: assist on time again"),
    "stick": ("teleopd: stick",),
    "watchdog": ("teleopd: loop stalled",),
    "settle": ("teleopd: engage waits", "teleopd: engage refused"),
}


def _condition_of(text: str) -> str:
    """The condition a received text belongs to (the longest matching start wins)."""
    best = max(
        ((len(w), c) for c, words in CONDITION_WORDS.items() for w in words if text.startswith(w)),
        default=(0, "shutdown"),
    )
    return best[1]


def _cfg(tmp_path, autopilot: str):
    cfg = load_config(SIM_CONFIG_PATH)
    setpoints = cfg.setpoints
    if autopilot == "ardupilot":  # as `teleopd sim --autopilot ardupilot` flies the mock
        setpoints = dataclasses.replace(setpoints, thrust_mode="climb_rate", hover_thrust=0.5)
    return dataclasses.replace(
        cfg,
        sim=dataclasses.replace(cfg.sim, duration_s=90.0, takeoff_alt_m=2.0, autopilot=autopilot),
        log=dataclasses.replace(cfg.log, dir=str(tmp_path / "logs"), flush_every_ticks=25),
        worker=dataclasses.replace(cfg.worker, mode="thread"),
        # stall_ms above the 200 of the field configs: a loaded test box must not trip it
        control=dataclasses.replace(cfg.control, link_loss_s=5.0, stall_ms=500.0),
        setpoints=setpoints,
    )


async def _fly_script(tmp_path, autopilot: str):
    cfg = _cfg(tmp_path, autopilot)
    marks: dict[str, float] = {}
    # the mock in its own process, as an autopilot is: its receive times share no GIL with us
    mock = MockProcess(mock_config(autopilot))
    with mock, VirtualJoystick(naxes=4, nbuttons=4) as stick:
        async with connected_link(mock, healthy=False, **LENIENT_LINK) as link:
            holder: dict = {}
            hovering = asyncio.Event()
            stop = asyncio.Event()
            reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)

            async def pilot_script():
                await asyncio.wait_for(hovering.wait(), 60)
                svc = holder["svc"]
                await _hold(stick, ENGAGE)
                await _until(lambda: svc.sm.mode.state in OFFBOARD_STATES, what="engaged")
                await _until(
                    lambda: svc.worker.restarts >= 1 and svc.sm.mode.state is State.OFFBOARD_ASSIST,
                    20,
                    "the worker restarted and assisting",
                )
                await asyncio.sleep(1.2)
                await _hold(stick, ASSIST, 0.1)
                await _until(lambda: svc.sm.mode.state is State.OFFBOARD_RAW, 2, "raw")
                await asyncio.sleep(1.2)
                await _hold(stick, ASSIST, 0.1)
                await _until(lambda: svc.sm.mode.state is State.OFFBOARD_ASSIST, 2, "assist")
                await asyncio.sleep(1.2)
                marks["flap_start"] = time.monotonic()
                for _ in range(30):  # 10 Hz: 30 toggles, an even number: ends assisted
                    await _hold(stick, ASSIST, 0.05)
                    await asyncio.sleep(0.05)
                marks["flap_end"] = time.monotonic()
                marks["flap_end_tick"] = svc.stats.ticks
                await _until(lambda: svc.stats.ticks > SLOW_FROM_TICK + SLOW_TICKS + 60, 40)
                stick.detach()
                await _until(lambda: not svc.sm.mode.offboard, 5, "released after input loss")
                await asyncio.sleep(0.3)
                stick.attach()
                await asyncio.sleep(0.5)
                await _hold(stick, ENGAGE)
                await _until(lambda: svc.sm.mode.flying_pilot, 5, "engaged again")
                marks["reengaged_tick"] = svc.stats.ticks
                await _until(lambda: svc.stats.watchdog_trips == 1, 30, "the stall watchdog")
                await asyncio.sleep(1.5)
                stop.set()

            script = asyncio.create_task(pilot_script())
            service = await fly(
                cfg,
                link,
                reader,
                status=False,
                service_hook=lambda s: holder.update(svc=s),
                hovering=hovering,
                stop=stop,
                faults=FAULTS,
            )
            await script
            await asyncio.sleep(0.3)  # the shutdown text on its way
            received = mock.get("received_texts")
            heartbeats = mock.get("peer_heartbeats")
    assert marks["flap_end_tick"] < SLOW_FROM_TICK - 25, "the script ran late: move the windows"
    assert marks["reengaged_tick"] < STALL_AT_TICK - 25, "the script ran late: move the stall"
    rows = [
        r
        for p in sorted((tmp_path / "logs").glob("flight-*.csv.gz"))
        for r in read_flight_log(p)[1]
    ]
    return cfg, service, rows, received, heartbeats, marks


def _assert_every_text_from_the_onboard_computer(received: list, heartbeats: dict) -> None:
    """The daemon introduced itself as an onboard computer, and every text came from it, in
    teleopd's prefix and within STATUSTEXT's 50 characters."""
    assert heartbeats.get((1, MAV_COMP_ID_ONBOARD_COMPUTER)) == MAV_TYPE_ONBOARD_CONTROLLER
    assert received and all(
        (r.system_id, r.component_id) == (1, MAV_COMP_ID_ONBOARD_COMPUTER) for r in received
    )
    assert all(r.text.startswith("teleopd: ") and len(r.text) <= 50 for r in received)


def _text_delays_s(cfg, service, rows: list[dict], sent: list, received: list) -> list[float]:
    """Per condition, the mock received the texts in the order of the ticks that sent them
    (the watchdog thread's text may overtake one of the loop's); each loop text's arrival after
    its tick's start, in s (the watchdog's, sent while the loop was stuck, checked here)."""
    period_s = cfg.control.period_s
    by_tick = {int(r["tick"]): r for r in rows}
    delays_s = []
    for condition in {c for _, c in sent}:
        rows_sent = [r for r, c in sent if c == condition]
        texts = [t for t in received if _condition_of(t.text) == condition]
        assert len(texts) >= len(rows_sent), (condition, [t.text for t in texts])
        for row, text in zip(rows_sent, texts, strict=False):
            tick_start_s = service.t0_s + float(row["t_s"])
            if condition == "watchdog":  # sent by the watchdog thread while the loop was stuck
                last_healthy = by_tick[int(row["tick"]) - 1]
                delay_s = text.recv_time_s - (service.t0_s + float(last_healthy["t_s"]))
                assert delay_s <= cfg.control.stall_ms / 1000 + 2 * period_s + LOAD_SLACK_S
                continue
            if "watchdog_tripped" in row["events"]:  # the loop acts again after the stall
                tick_start_s += float(row["tick_compute_ms"]) / 1000
            delays_s.append(text.recv_time_s - tick_start_s)
    return delays_s


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
async def test_every_state_change_reaches_the_autopilot_as_statustext_within_two_ticks(
    tmp_path, autopilot
):
    cfg, service, rows, received, heartbeats, marks = await _fly_script(tmp_path, autopilot)
    period_s = cfg.control.period_s
    _assert_every_text_from_the_onboard_computer(received, heartbeats)
    # the log names the tick that sent each condition's text
    sent = [(r, ev[4:]) for r in rows for ev in r["events"].split("|") if ev.startswith("gcs:")]
    delays_s = _text_delays_s(cfg, service, rows, sent, received)
    assert received[-1].text.startswith("teleopd: shutting down")
    assert service.stats.gcs_texts == len(received)
    # handed to MAVSDK in the tick of the change (below: the row of the change names it); at the
    # autopilot within 2 ticks, with slack for a loaded shared test box (the mock process is
    # scheduled too; typical arrival is well under a tick)
    print(f"text arrival after the tick start: {sorted(round(d * 1e3, 1) for d in delays_s)} ms")
    assert min(delays_s) >= 0.0
    assert sorted(delays_s)[len(delays_s) // 2] <= period_s
    assert max(delays_s) <= 2 * period_s + LOAD_SLACK_S
    # no condition ever sent two texts within the rate limit
    for condition in {c for _, c in sent} | {"shutdown"}:
        times = [t.recv_time_s for t in received if _condition_of(t.text) == condition]
        gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
        assert not gaps or min(gaps) >= cfg.gcs.rate_limit_s - LOAD_SLACK_S, (condition, gaps)

    def texts_in_row(row) -> list[str]:
        return [c for r, c in sent if r is row]

    def first(pred):
        return next(r for r in rows if pred(r))

    # every state change carries its text in the tick it happened
    engaged = first(lambda r: "READY->OFFBOARD_" in r["events"])
    assert "engage" in texts_in_row(engaged)
    fault = first(lambda r: "worker_fault" in r["events"])
    assert "worker" in texts_in_row(fault) and "restart" in texts_in_row(fault)
    back = first(lambda r: "worker_healthy" in r["events"])
    # ... its text waits for the condition's rate-limit window if the restart was quick
    window_ticks = round(cfg.gcs.rate_limit_s / period_s)
    due_tick = max(int(back["tick"]), int(fault["tick"]) + window_ticks)
    told = first(lambda r: int(r["tick"]) >= int(back["tick"]) and "worker" in texts_in_row(r))
    assert int(told["tick"]) <= due_tick + 1
    flap = (marks["flap_start"], marks["flap_end"] + cfg.gcs.rate_limit_s)
    toggles = [r for r in rows if "assist_toggle" in r["events"]]
    in_flap = [r for r in toggles if flap[0] <= service.t0_s + float(r["t_s"]) <= flap[1]]
    assert len(toggles) >= 32 and len(in_flap) >= 25  # it did flap at about 10 Hz
    for row in toggles:
        if row not in in_flap:
            assert "assist" in texts_in_row(row), row["tick"]
    # ... and the flapping gave at most one text per second (also checked for all, above)
    assist_times = [t.recv_time_s for t in received if _condition_of(t.text) == "assist"]
    flap_texts = [t for t in assist_times if flap[0] <= t <= flap[1]]
    assert len(flap_texts) <= (flap[1] - flap[0]) / cfg.gcs.rate_limit_s + 1

    # a run of raw fallbacks (the slow-worker window; a loaded box adds its own) and its end
    fallback = [t.text for t in received if _condition_of(t.text) == "fallback"]
    assert any(t.startswith("teleopd: assist late") for t in fallback), fallback
    assert "teleopd: assist on time again" in fallback, fallback

    # the stick: lost in flight (hover), released after input_loss_s, back
    unplugged = first(lambda r: "unplugged" in r["events"])
    assert "stick" in texts_in_row(unplugged)
    released = first(
        lambda r: int(r["tick"]) > int(unplugged["tick"]) and "engage" in texts_in_row(r)
    )
    waited_s = float(released["t_s"]) - float(unplugged["t_s"])
    assert abs(waited_s - cfg.control.input_loss_s) <= 2 * period_s + LOAD_SLACK_S
    plugged = first(lambda r: "plugged" in r["events"].split("|"))
    assert "stick" in texts_in_row(plugged)
    reengaged = first(
        lambda r: int(r["tick"]) > int(plugged["tick"]) and "READY->OFFBOARD_" in r["events"]
    )
    assert "engage" in texts_in_row(reengaged)
    tripped = first(lambda r: "watchdog_tripped" in r["events"])  # the injected stall, or load
    told = texts_in_row(tripped)  # (a stall by load may also have ended a miss run, ...)
    assert "watchdog" in told and told[-1] == "engage"
