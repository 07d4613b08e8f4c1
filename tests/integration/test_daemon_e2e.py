"""End to end: the real daemon, real MAVSDK, the mock PX4 over loopback and pygame on an SDL
virtual joystick.

A script moves the virtual stick and presses its buttons while ``teleopd sim``'s flight
sequence (arm, take off, engage by button, fly, disengage) runs; the tests then check
what the mock received and what the flight log says.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import socket
import threading
import time

import numpy as np
import pytest

from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.flightlog import read_flight_log
from daemon.joystick import JoystickReader
from daemon.sdnotify import SdNotifier
from daemon.statemachine import OFFBOARD_STATES, State
from lab.faultplan import FaultPlan
from lab.flight import fly
from tests.support.flight_script import hold as _hold
from tests.support.flight_script import until as _until
from tests.support.mock_autopilot import connected_link, running_mock
from tests.support.virtual_joystick import VirtualJoystick
from vehicle.setpoints import hover_setpoint

pytestmark = [pytest.mark.integration, pytest.mark.slow]

ENGAGE, ASSIST = 0, 1
LENIENT_LINK = {"heartbeat_timeout_s": 5.0, "message_timeout_s": 5.0}
SPEED_AXIS, YAW_AXIS = 3, 0


def _cfg(tmp_path, duration_s: float, stall_ms: float = 1000.0):
    """The embedded sim config for a test; stall and link-loss detection relaxed where they are not
    under test, so that a heavily loaded CI machine does not trip them."""
    cfg = load_config(SIM_CONFIG_PATH)
    return dataclasses.replace(
        cfg,
        sim=dataclasses.replace(cfg.sim, duration_s=duration_s, takeoff_alt_m=2.0),
        log=dataclasses.replace(cfg.log, dir=str(tmp_path / "logs"), flush_every_ticks=25),
        # link loss is not under test here: a heavily loaded CI box must not look like one
        control=dataclasses.replace(cfg.control, link_loss_s=5.0, stall_ms=stall_ms),
    )


def _rows(tmp_path):
    paths = sorted((tmp_path / "logs").glob("flight-*.csv.gz"))
    return [r for p in paths for r in read_flight_log(p)[1]]


async def _yaw_rate(mock, seconds: float) -> float:
    """Mean yaw rate of the mock vehicle over ``seconds`` (heading change, wrapped)."""
    yaw0, t0 = mock.state.yaw_rad, time.monotonic()
    await asyncio.sleep(seconds)
    return math.remainder(mock.state.yaw_rad - yaw0, 2 * math.pi) / (time.monotonic() - t0)


async def _engage_turn_toggle_and_hand_back(
    stick: VirtualJoystick,
    mock,
    holder: dict,
    hovering: asyncio.Event,
    stop: asyncio.Event,
    marks: dict[str, float],
    yaw_rates: dict[str, float],
) -> None:
    """The pilot's script: engage once hovering, turn right then left (the yaw rates measured
    on the mock), toggle the assistance off and on again, centre, disengage, end the flight.
    ``marks`` gets the times (monotonic s) of engaging and disengaging and the ticks of each
    toggle."""
    await asyncio.wait_for(hovering.wait(), 60)
    await _hold(stick, ENGAGE)
    svc = holder["svc"]
    await _until(lambda: svc.sm.mode.state in OFFBOARD_STATES and svc._offboard_started)
    marks["engaged"] = time.monotonic()
    stick.set_axes({SPEED_AXIS: -0.4, YAW_AXIS: 0.7})  # forward (SDL: negative) and right
    await asyncio.sleep(1.0)
    yaw_rates["right"] = await _yaw_rate(mock, 1.5)
    stick.set_axis(YAW_AXIS, -0.7)
    await asyncio.sleep(1.0)
    yaw_rates["left"] = await _yaw_rate(mock, 1.5)
    stick.set_axis(YAW_AXIS, 0.3)
    await _hold(stick, ASSIST, 0.1)
    await _until(lambda: svc.sm.mode.state is State.OFFBOARD_RAW, 2)
    marks["raw"] = svc.stats.ticks
    await asyncio.sleep(2.0)
    await _hold(stick, ASSIST, 0.1)
    await _until(lambda: svc.sm.mode.state is State.OFFBOARD_ASSIST, 2)
    marks["assist_again"] = svc.stats.ticks
    await asyncio.sleep(2.0)
    stick.set_axes({SPEED_AXIS: 0.0, YAW_AXIS: 0.0})
    await asyncio.sleep(0.2)
    await _hold(stick, ENGAGE)
    await _until(lambda: not svc.sm.mode.offboard, 5)
    marks["disengaged"] = time.monotonic()
    await asyncio.sleep(0.5)
    stop.set()  # end the flight early: the pilot has handed back


def _assert_every_tick_logged(rows: list[dict], n_ticks: int, assist_again_tick: int) -> None:
    """The flight log holds every tick, in order, with the stick columns in [-1, 1], both
    offboard states, raw ticks unassisted and assisted ticks after the second toggle."""
    assert [int(r["tick"]) for r in rows] == list(range(n_ticks))
    assert all(
        -1.0 <= float(r[c]) <= 1.0
        for r in rows
        for c in ("stick_speed", "stick_yaw", "stick_climb")
    )
    states = [r["state"] for r in rows]
    assert "OFFBOARD_ASSIST" in states and "OFFBOARD_RAW" in states
    raw_rows = [r for r in rows if r["state"] == "OFFBOARD_RAW"]
    assert raw_rows and all(r["assisted"] == "0" for r in raw_rows)
    assisted_after = [r for r in rows[assist_again_tick:] if r["state"] == "OFFBOARD_ASSIST"]
    assert any(r["assisted"] == "1" for r in assisted_after)


async def test_fly_by_virtual_stick_engage_turn_assist_toggle_and_log_every_tick(tmp_path):
    cfg = _cfg(tmp_path, duration_s=30.0)  # the script disengages by button well before the end
    marks: dict[str, float] = {}
    yaw_rates: dict[str, float] = {}
    with running_mock("px4") as mock, VirtualJoystick(naxes=4, nbuttons=4) as stick:
        async with connected_link(mock, healthy=False, **LENIENT_LINK) as link:
            holder: dict = {}
            hovering = asyncio.Event()
            stop = asyncio.Event()
            reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)
            script = asyncio.create_task(
                _engage_turn_toggle_and_hand_back(
                    stick, mock, holder, hovering, stop, marks, yaw_rates
                )
            )
            service = await fly(
                cfg,
                link,
                reader,
                status=False,
                service_hook=lambda s: holder.update(svc=s),
                hovering=hovering,
                stop=stop,
            )
            await script

    stats = service.stats
    # the vehicle turned the way the stick said (FRD: positive yaw rate = right turn)
    assert yaw_rates["right"] > 0.2 and yaw_rates["left"] < -0.2
    # setpoints: one per offboard tick, received by the autopilot in offboard
    received = [
        s
        for s in mock.setpoints_received.snapshot()
        if marks["engaged"] <= s.recv_time_s <= marks["disengaged"]
    ]
    offboard_sent = [t for t, _ in stats.sent if marks["engaged"] <= t <= marks["disengaged"]]
    assert len(offboard_sent) > 0.9 * (marks["disengaged"] - marks["engaged"]) * cfg.control.rate_hz
    assert len(received) >= 0.95 * len(offboard_sent)
    assert all(s.honoured for s in received[5:-5])
    assert all(np.isfinite(s.roll_rate_rad_s) and np.isfinite(s.thrust) for s in received)
    rows = _rows(tmp_path)
    _assert_every_tick_logged(rows, stats.ticks, int(marks["assist_again"]))
    pilot_rows = [r for r in rows if r["sp_kind"] == "pilot"]
    assert len(pilot_rows) >= len(offboard_sent)


async def test_unplug_hovers_within_a_tick_stops_offboard_and_replug_off_centre_does_not_resume(
    tmp_path,
):
    cfg = _cfg(tmp_path, duration_s=9.0)
    cfg = dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, input_loss_s=1.0))
    hover = hover_setpoint(cfg.setpoints)
    marks: dict[str, float] = {}
    with running_mock("px4") as mock, VirtualJoystick(naxes=4, nbuttons=4) as stick:
        async with connected_link(mock, healthy=False, **LENIENT_LINK) as link:
            holder: dict = {}
            hovering = asyncio.Event()
            reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)

            async def pilot_script():
                await asyncio.wait_for(hovering.wait(), 60)
                svc = holder["svc"]
                await _hold(stick, ENGAGE)
                await _until(lambda: svc.sm.mode.state in OFFBOARD_STATES and svc._offboard_started)
                stick.set_axes({SPEED_AXIS: -0.5, YAW_AXIS: 0.5})
                await asyncio.sleep(1.5)
                marks["tick_before"] = svc.stats.ticks
                marks["unplug"] = time.monotonic()
                stick.detach()
                await _until(lambda: svc.sm.mode.hovering, 1)
                marks["hover_tick"] = svc.stats.ticks
                # the hover thrust sent is the setpoint loops' online estimate, kept while hovering
                marks["hover_thrust"] = svc.loop_memory.hover_thrust_or(cfg.setpoints)
                await _until(lambda: not svc.sm.mode.offboard, 3)
                marks["released"] = time.monotonic()
                await asyncio.sleep(0.5)
                stick.attach(axes=[0.6, 0.0, 0.0, -0.6])  # replugged with the sticks pushed
                await asyncio.sleep(0.3)
                stick.set_button(ENGAGE, True)
                await asyncio.sleep(1.0)
                stick.set_button(ENGAGE, False)
                marks["mode_after_replug"] = svc.sm.mode.state.value
                marks["flight_mode_after_replug"] = mock.flight_mode

            script = asyncio.create_task(pilot_script())
            await fly(
                cfg,
                link,
                reader,
                status=False,
                service_hook=lambda s: holder.update(svc=s),
                hovering=hovering,
            )
            await script

    # at most one tick after the unplug is seen the daemon sends hover
    assert marks["hover_tick"] - marks["tick_before"] <= 2
    after = mock.setpoints_received.since(marks["unplug"])
    hovering = [s for s in after if s.recv_time_s <= marks["released"]]
    hover = dataclasses.replace(hover, thrust=marks["hover_thrust"])
    # refined in flight from the configured 0.49 towards the mock airframe's 0.498
    assert abs(hover.thrust - hover_setpoint(cfg.setpoints).thrust) < 0.02
    assert hovering and math.isclose(hovering[-1].thrust, hover.thrust, abs_tol=1e-4)
    assert abs(hovering[-1].yaw_rate_rad_s) < 1e-6 and abs(hovering[-1].pitch_rate_rad_s) < 1e-6
    first_hover = next(
        s
        for s in hovering
        if math.isclose(s.thrust, hover.thrust, abs_tol=1e-4) and abs(s.yaw_rate_rad_s) < 1e-6
    )
    assert first_hover.recv_time_s - marks["unplug"] < 0.2
    # offboard was stopped after input_loss_s and the autopilot holds
    assert 0.9 <= marks["released"] - marks["unplug"] <= 2.0
    # replugged off-centre with the engage button held: no resumption
    assert marks["mode_after_replug"] not in ("OFFBOARD_ASSIST", "OFFBOARD_RAW")
    assert marks["flight_mode_after_replug"] != "OFFBOARD"
    rows = _rows(tmp_path)
    unplugged = [r for r in rows if "unplugged" in r["events"]]
    assert len(unplugged) == 1 and unplugged[0]["stick_connected"] == "0"


async def test_slow_worker_ticks_fly_raw_counted_without_gaps_and_assistance_resumes(tmp_path):
    window = (420, 40)  # ticks 420..459 get a 40 ms worker delay (engagement happens well before)
    cfg = _cfg(tmp_path, duration_s=10.0)
    plan = FaultPlan(
        worker_delay_ms=40.0, worker_delay_from_tick=window[0], worker_delay_ticks=window[1]
    )
    # this flight is engaged by auto-engage (no button): it must wait for the hover after take-off
    cfg = dataclasses.replace(cfg, control=dataclasses.replace(cfg.control, auto_engage=True))
    with running_mock("px4") as mock, VirtualJoystick(naxes=4, nbuttons=4) as stick:
        async with connected_link(mock, healthy=False, **LENIENT_LINK) as link:
            holder: dict = {}
            hovering = asyncio.Event()
            reader = JoystickReader(cfg.joystick, cfg.control.centre_tolerance)

            async def pilot_script():
                await asyncio.wait_for(hovering.wait(), 60)
                svc = holder["svc"]
                await _until(lambda: svc.sm.mode.state in OFFBOARD_STATES and svc._offboard_started)
                holder["engaged_tick"] = svc.stats.ticks
                holder["engaged_alt_m"] = -mock.state.pos_ned_m[2]
                stick.set_axes({SPEED_AXIS: -0.3, YAW_AXIS: 0.4})

            script = asyncio.create_task(pilot_script())
            service = await fly(
                cfg,
                link,
                reader,
                status=False,
                service_hook=lambda s: holder.update(svc=s),
                hovering=hovering,
                faults=plan,
            )
            await script
    assert holder["engaged_tick"] < window[0] - 30
    assert holder["engaged_alt_m"] > 1.5  # auto-engage waited for the hover after take-off
    rows = _rows(tmp_path)
    by_tick = {int(r["tick"]): r for r in rows}
    in_window = [by_tick[t] for t in range(window[0] + 1, window[0] + window[1])]
    # every tick in the window still sent a pilot setpoint (no gap); the late ones flew raw, counted
    assert all(r["sp_kind"] == "pilot" for r in in_window), [
        (r["tick"], r["state"], r["sp_kind"], r["events"])
        for r in in_window
        if r["sp_kind"] != "pilot"
    ]
    misses = [r for r in in_window if r["deadline_miss"] == "1"]
    assert len(misses) >= window[1] // 2
    assert all(r["assisted"] == "0" for r in misses)
    assert service.stats.deadline_misses >= len(misses)
    # assistance resumes after the window
    after = [by_tick[t] for t in range(window[0] + window[1] + 10, window[0] + window[1] + 60)]
    assert any(r["assisted"] == "1" for r in after)
    # the mock saw a continuous stream through the window: no inter-arrival gap beyond two ticks
    t_start, t_end = (
        service.t0_s + float(by_tick[t]["t_s"]) for t in (window[0], window[0] + window[1])
    )
    times = np.array(
        [
            s.recv_time_s
            for s in mock.setpoints_received.snapshot()
            if t_start <= s.recv_time_s <= t_end
        ]
    )
    assert times.size >= window[1] - 2 and np.max(np.diff(times)) <= 2 * cfg.control.period_s + 0.01


async def test_loop_stall_watchdog_hovers_and_stops_offboard_and_systemd_is_not_fed(tmp_path):
    stall_tick = 600
    cfg = _cfg(tmp_path, duration_s=9.0, stall_ms=200.0)
    plan = FaultPlan(loop_stall_at_tick=stall_tick, loop_stall_ms=800.0)
    hover = hover_setpoint(cfg.setpoints)
    sock_path = tmp_path / "notify.sock"
    listener = _NotifySocket(sock_path)
    listener.start()
    with running_mock("px4") as mock, VirtualJoystick(naxes=4, nbuttons=4) as stick:
        async with connected_link(mock, healthy=False, **LENIENT_LINK) as link:
            holder: dict = {}
            hovering = asyncio.Event()

            async def pilot_script():
                await asyncio.wait_for(hovering.wait(), 60)
                svc = holder["svc"]
                await _hold(stick, ENGAGE)
                await _until(lambda: svc.sm.mode.state in OFFBOARD_STATES and svc._offboard_started)
                holder["engaged_tick"] = svc.stats.ticks
                stick.set_axes({SPEED_AXIS: -0.5, YAW_AXIS: 0.6})
                await _until(lambda: svc.stats.ticks > stall_tick + 5, 20)
                holder["state_after"] = svc.sm.mode.state
                holder["flight_mode_after"] = mock.flight_mode

            def hook(s):
                holder["svc"] = s
                s.notifier = SdNotifier(
                    str(sock_path)
                )  # the real protocol, on a socket the test reads

            script = asyncio.create_task(pilot_script())
            service = await fly(
                cfg,
                link,
                JoystickReader(cfg.joystick),
                status=False,
                service_hook=hook,
                hovering=hovering,
                faults=plan,
            )
            await script
            service.notifier.close()
            listener.stop.set()
            listener.join()
    assert holder["engaged_tick"] < stall_tick - 30
    # the stall hover is the setpoint loops' online hover estimate (not updated outside pilot
    # ticks, so the service's last hover is the one of the stall), near the configured 0.49
    assert abs(service.hover.thrust - hover.thrust) < 0.02
    hover = service.hover
    rows = {int(r["tick"]): r for r in _rows(tmp_path)}
    stall_start = service.t0_s + float(rows[stall_tick]["t_s"])
    # the watchdog thread acted within stall_ms: hover reached the mock, then offboard was left
    assert service.stall_hover_sent_s is not None
    assert service.stall_hover_sent_s - stall_start <= cfg.control.stall_ms / 1000 + 0.1
    after = [s for s in mock.setpoints_received.since(stall_start)]
    first_hover = next(
        s
        for s in after
        if math.isclose(s.thrust, hover.thrust, abs_tol=1e-4) and abs(s.yaw_rate_rad_s) < 1e-6
    )
    assert first_hover.recv_time_s - stall_start <= cfg.control.stall_ms / 1000 + 0.05 + 0.1
    assert holder["flight_mode_after"] != "OFFBOARD"
    assert holder["state_after"] not in OFFBOARD_STATES
    assert service.stats.watchdog_trips == 1
    # systemd's watchdog was not fed while the loop was stalled
    feeds = [t for t, msg in listener.messages if msg == "WATCHDOG=1"]
    assert not any(stall_start + 0.05 < t < stall_start + 0.75 for t in feeds)
    assert any(t < stall_start for t in feeds) and any(t > stall_start + 0.8 for t in feeds)


class _NotifySocket(threading.Thread):
    """A datagram socket standing where systemd's $NOTIFY_SOCKET would be; records (time,
    message)."""

    def __init__(self, path):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(str(path))
        self.sock.settimeout(0.05)
        self.stop = threading.Event()
        self.messages: list[tuple[float, str]] = []

    def run(self):
        while not self.stop.is_set():
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                continue
            self.messages.append((time.monotonic(), data.decode()))
        self.sock.close()
