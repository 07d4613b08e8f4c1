"""Fault scenarios 14-17: the stick at the ground station (``joystick.source: mavlink``).

The fault rig (``lab.faultrig.Rig``) with the mock's ground-station port: a simulated ground
station (``lab.simgcs``) sends the rig's scripted stick as MANUAL_CONTROL through a radio
model (``sim.radio``) to the mock, which forwards it to the companion link; the real daemon
reads it (``daemon.ground_stick``) and flies. Each scenario reports as the others do
(``passed``, ``detect_ms``, ``recover_ms``, ``max_gap_ms``, ``bad_setpoints``, ``details``):

14 ``gcs_radio_loss``: a 1 s radio loss burst in offboard: stale, then hover at the first tick
   past ``joystick.mavlink_lost_s`` after the last message; the pilot re-centres when the radio
   is back and holds engage: offboard resumes, never left. Then a 2.5 s loss with the stick held
   deflected: offboard is stopped ``control.input_loss_s`` after the hover; back, off-centre,
   engage does nothing; centred and engaged, it flies again.
15 ``gcs_heavy_jitter``: 300 ms of jitter, reordering and duplicates: no input loss, assisted
   offboard throughout, a setpoint every tick (stale ticks, if any, counted).
16 ``gcs_second_station``: a second ground station (system 254) and another component of 255
   send full deflection with the engage bit held: dropped and counted, the flown stick is the
   configured ground station's, nothing disengages.
17 ``gcs_malformed``: the ground station sends every axis INT16_MAX (invalid: flown centred),
   then out-of-range values (dropped as malformed: stale, then hover), then extreme in-range
   values: never a bad setpoint.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any

from lab.faultrig import TICK_MS, Rig, _result, max_gap_ms, stream_ok
from sim.radio import RadioModel, radio_preset
from vehicle.manual_control import AXIS_INVALID

GROUND = {"joystick": {"source": "mavlink"}, "control": {"input_loss_s": 1.0}}
HEAVY_JITTER = RadioModel("heavy-jitter", 25.0, 0.03, 0.30, 0.0, reorder=0.05, duplicate=0.02)


def ground_station_stick(radio: RadioModel, seed: int = 0) -> Any:
    """A ``Rig`` stick factory: the ground stick on the rig's link, fed by a simulated ground
    station holding the rig's scripted stick (``rig.gcs``, ``rig.reader``, ``rig.arrivals``)."""
    from daemon.ground_stick import ground_stick_on
    from lab.simgcs import PilotHand, SimulatedGroundStation

    def make(rig: Rig) -> Any:
        reader = ground_stick_on(rig.link, rig.cfg.joystick, rig.cfg.control.centre_tolerance)
        rig.arrivals = []
        reader.on_accept = lambda arrival_s, _msg: rig.arrivals.append(arrival_s)
        rig.reader = reader
        rig.gcs = SimulatedGroundStation(
            rig.mock.gcs_port,
            rig.link.source.system_id,
            radio,
            PilotHand(rig.stick_control, rig.cfg.joystick),
            seed=seed,
            z_range=reader.z_range,
        )
        rig.side_tasks.append(asyncio.create_task(rig.gcs.run()))
        return reader

    return make


def _hover_row(rig: Rig, t_from: float) -> dict[str, Any] | None:
    return next((r for r in rig.rows_between(t_from) if r["sp_kind"] == "hover"), None)


def _last_arrival_before(rig: Rig, t_s: float) -> float:
    return max(a for a in rig.arrivals if a < t_s)


async def _burst_then_hover(rig: Rig, seconds: float) -> tuple[float, dict[str, Any], float]:
    """Black the radio out for ``seconds``; returns (start, first hover row, last arrival)."""
    t_b = time.monotonic()
    rig.gcs.channel.blackout(t_b, t_b + seconds)
    await rig.until(lambda: _hover_row(rig, t_b) is not None, seconds + 1.0, "hover")
    row = _hover_row(rig, t_b)
    return t_b, row, _last_arrival_before(rig, row["mono_s"])


async def gcs_radio_loss() -> dict[str, Any]:
    """14: see the module doc."""
    async with Rig(GROUND, stick_factory=ground_station_stick(radio_preset("wifi"))) as rig:
        ctl, lost_s = rig.stick_control, rig.cfg.joystick.mavlink_lost_s
        ctl.set(0.4, 0.3, 0.0)
        await asyncio.sleep(0.6)
        # 1 s burst; back, the pilot centres, then holds engage
        t_b, hover1, last1 = await _burst_then_hover(rig, 1.0)
        hover1_after_s = hover1["mono_s"] - last1
        stale_first = any(
            "gcs_stick_stale" in r["events"] for r in rig.rows_between(t_b, hover1["mono_s"])
        )
        await rig.until(lambda: time.monotonic() > t_b + 1.1, 2.0, "radio back")
        ctl.set(0.0, 0.0, 0.0)
        await asyncio.sleep(0.3)
        state_before_engage = rig.state
        ctl.press("engage")
        t_resumed = await rig.until(lambda: rig.state.startswith("OFFBOARD"), 3.0, "resumed")
        left_offboard_1 = rig.modes.first_change_after(t_b) is not None
        exits_1 = rig.service.stats.input_loss_exits
        gap1 = max_gap_ms([r.recv_time_s for r in rig.received(t_b, t_resumed)])
        # 2.5 s loss, the stick held deflected: offboard stopped input_loss_s after the hover
        ctl.set(0.4, 0.3, 0.0)
        await asyncio.sleep(0.6)
        t_b2, hover2, last2 = await _burst_then_hover(rig, 2.5)
        hover2_after_s = hover2["mono_s"] - last2
        t_off = await rig.until(lambda: rig.mock.flight_mode != "OFFBOARD", 3.0, "offboard stop")
        stopped_after_hover_s = t_off - hover2["mono_s"]
        await rig.until(lambda: time.monotonic() > t_b2 + 2.7, 3.0, "radio back")
        ctl.press("engage")  # back, off-centre: nothing may resume
        await asyncio.sleep(1.5)
        resumed_off_centre = rig.state.startswith("OFFBOARD")
        ctl.set(0.0, 0.0, 0.0)
        await rig.engage()
        input_loss_s = rig.cfg.control.input_loss_s
        within_tick = lambda dt: lost_s - 0.005 <= dt <= lost_s + 1.5 * TICK_MS / 1e3  # noqa: E731
        passed = (
            within_tick(hover1_after_s)
            and within_tick(hover2_after_s)
            and stale_first
            and state_before_engage == "FAILSAFE"
            and not left_offboard_1
            and exits_1 == 0
            and input_loss_s <= stopped_after_hover_s <= input_loss_s + 0.5
            and not resumed_off_centre
            and rig.state == "OFFBOARD_ASSIST"
        )
        return _result(
            passed,
            hover1_after_s * 1e3,
            (t_resumed - t_b) * 1e3,
            gap1,
            rig.bad_setpoints(),
            hover_after_last_message_ms=[
                round(hover1_after_s * 1e3, 1),
                round(hover2_after_s * 1e3, 1),
            ],
            mavlink_lost_s=lost_s,
            stale_before_hover=stale_first,
            state_before_engage=state_before_engage,
            left_offboard_in_1s_burst=left_offboard_1,
            offboard_stopped_after_hover_ms=round(stopped_after_hover_s * 1e3, 1),
            resumed_off_centre=resumed_off_centre,
            counters=rig.reader.counters.as_dict(),
        )


async def gcs_heavy_jitter() -> dict[str, Any]:
    """15: see the module doc."""
    async with Rig(GROUND, stick_factory=ground_station_stick(HEAVY_JITTER, seed=3)) as rig:
        ctl = rig.stick_control
        t0 = time.monotonic()
        for i in range(10):  # 5 s, a new stick every 0.5 s
            ctl.set(0.3 + 0.1 * (i % 3), 0.4 * (-1) ** i, 0.0)
            await asyncio.sleep(0.5)
        t1 = time.monotonic()
        window = rig.rows_between(t0 + 0.5, t1)
        states = sorted({r["state"] for r in window})
        stream = stream_ok(window, len(rig.received(t0 + 0.5, t1 + 0.01)))
        counters = rig.reader.counters.as_dict()
        passed = (
            states == ["OFFBOARD_ASSIST"]
            and stream["ok"]
            and counters["lost_episodes"] == 0
            and rig.service.stats.input_losses == 0
        )
        return _result(
            passed,
            None,
            None,
            max_gap_ms([r.recv_time_s for r in rig.received(t0, t1)]),
            rig.bad_setpoints(),
            radio=HEAVY_JITTER.__dict__,
            states=states,
            stream=stream,
            counters=counters,
            reordered=rig.gcs.channel.reordered,
        )


async def gcs_second_station() -> dict[str, Any]:
    """16: see the module doc."""
    from daemon.ground_stick import axis_shaping
    from lab.simgcs import SimulatedGroundStation

    async with Rig(GROUND, stick_factory=ground_station_stick(radio_preset("wifi"))) as rig:
        legit = (0.3, 0.2, 0.0)
        rig.stick_control.set(*legit)
        engage_bit = 1 << rig.cfg.joystick.engage_button
        intruders = [
            SimulatedGroundStation(
                rig.mock.gcs_port,
                rig.link.source.system_id,
                radio_preset("wifi"),
                lambda _now: ((1.0, -1.0, 1.0), engage_bit),
                system_id=system_id,
                component_id=component_id,
            )
            for system_id, component_id in ((254, 190), (255, 191))
        ]
        tasks = [asyncio.create_task(g.run()) for g in intruders]
        rig.side_tasks.extend(tasks)
        await asyncio.sleep(1.0)  # MAVSDK discovers them on their first heartbeat
        t0 = time.monotonic()
        await asyncio.sleep(2.5)
        t1 = time.monotonic()
        window = rig.rows_between(t0, t1)
        expected = tuple(
            s.apply(v)[0] for s, v in zip(axis_shaping(rig.cfg.joystick), legit, strict=True)
        )
        worst = max(
            abs(float(r[f"stick_{axis}"]) - e)
            for r in window
            for axis, e in zip(("speed", "yaw", "climb"), expected, strict=True)
        )
        dropped = rig.reader.counters.dropped
        states = sorted({r["state"] for r in window})
        passed = (
            states == ["OFFBOARD_ASSIST"]
            and worst <= 2e-3
            and dropped.get("foreign_sender 254/190", 0) > 0
            and dropped.get("foreign_sender 255/191", 0) > 0
            and stream_ok(window, len(rig.received(t0, t1 + 0.01)))["ok"]
        )
        return _result(
            passed,
            None,
            None,
            max_gap_ms([r.recv_time_s for r in rig.received(t0, t1)]),
            rig.bad_setpoints(),
            states=states,
            worst_stick_error=round(worst, 5),
            dropped=dict(dropped),
            intruder_datagrams=[g.datagrams for g in intruders],
        )


async def gcs_malformed() -> dict[str, Any]:
    """17: see the module doc."""
    async with Rig(GROUND, stick_factory=ground_station_stick(radio_preset("wifi"))) as rig:
        ctl, gcs = rig.stick_control, rig.gcs
        ctl.set(0.4, 0.3, 0.0)
        await asyncio.sleep(0.5)
        # every axis invalid: flown centred, nothing lost
        gcs.corrupt = lambda v: (AXIS_INVALID, AXIS_INVALID, AXIS_INVALID, AXIS_INVALID, v[4])
        t_a = time.monotonic()
        await asyncio.sleep(1.0)
        invalid_rows = rig.rows_between(t_a + 0.1, time.monotonic())
        invalid_centred = all(
            float(r["stick_speed"]) == 0.0 and float(r["stick_yaw"]) == 0.0 for r in invalid_rows
        ) and all(r["state"] == "OFFBOARD_ASSIST" for r in invalid_rows)
        # out of range: dropped as malformed, so stale, then hover
        gcs.corrupt = lambda v: (5000, -5000, 32000, -32768, v[4])
        t_b = time.monotonic()
        await rig.until(lambda: _hover_row(rig, t_b) is not None, 2.0, "hover")
        hover = _hover_row(rig, t_b)
        # extreme but in range (z below its 0..1000): clamped, flown
        gcs.corrupt = lambda v: (1000, -1000, -1000, 1000, v[4])
        ctl.set(0.0, 0.0, 0.0)
        await asyncio.sleep(0.4)
        gcs.corrupt = None
        await asyncio.sleep(0.3)
        ctl.press("engage")
        with_engage = await rig.until(lambda: rig.state.startswith("OFFBOARD"), 3.0, "resumed")
        gcs.corrupt = lambda v: (1000, -1000, -1000, 1000, v[4])
        await asyncio.sleep(1.0)
        gcs.corrupt = None
        counters = rig.reader.counters.as_dict()
        malformed = sum(n for k, n in counters["dropped"].items() if k.startswith("malformed"))
        passed = (
            invalid_centred
            and counters["invalid_axis_messages"] > 0
            and malformed > 0
            and hover is not None
        )
        return _result(
            passed,
            None if hover is None else (hover["mono_s"] - t_b) * 1e3,
            (with_engage - t_b) * 1e3,
            max_gap_ms([r.recv_time_s for r in rig.received(t_a)]),
            rig.bad_setpoints(),
            invalid_axes_flown_centred=invalid_centred,
            malformed_dropped=malformed,
            counters=counters,
        )
