"""Offboard engages only on a settled vehicle (daemon.engage), flown on the mock over MAVSDK.

The vehicle is made to move as a take-off leaves it: fast forward flight in offboard, then a
disengage, so the autopilot's Hold is still braking when the pilot presses engage again. The
press waits (said in the log and to the ground station) until the vehicle has been steady for
control.engage_settle_s, and the first offboard tick finds it slow; with no patience
(control.engage_wait_s 0) the same press is refused and nothing engages.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math

import pytest

from lab.faultrig import Rig

pytestmark = pytest.mark.integration


async def _fly_fast_then_disengage(rig: Rig) -> None:
    rig.stick_control.set(1.0, 0.0, 0.0)
    await rig.until(
        lambda: math.hypot(*rig.link.telemetry.state.vel_ned_m_s.tolist()[:2]) > 1.0,
        10.0,
        "fast forward flight",
    )
    rig.stick_control.set(0.0, 0.0, 0.0)
    await asyncio.sleep(0.1)
    rig.stick_control.press("engage")  # disengage: the autopilot holds, still braking
    await rig.until(lambda: rig.state == "READY", 5.0, "READY after the disengage")


def _speed(row: dict) -> float:
    return math.hypot(row["veh_vn_m_s"], row["veh_ve_m_s"])


async def test_a_press_on_a_moving_vehicle_waits_until_it_has_settled():
    async with Rig() as rig:
        await _fly_fast_then_disengage(rig)
        assert _speed(rig.rows[-1]) > 0.5  # still moving when the pilot presses
        t_press = rig.rows[-1]["mono_s"]
        rig.stick_control.press("engage")
        await rig.until(lambda: rig.state.startswith("OFFBOARD"), 15.0, "engaged")
        rows = rig.rows_between(t_press)
        events = [e for r in rows for e in r["events"].split("|") if e]
        assert "engage" in events and "engage_waiting_to_settle" in events
        first = next(i for i, r in enumerate(rows) if r["state"].startswith("OFFBOARD"))
        waited_s = rows[first]["mono_s"] - t_press
        settle_s = rig.cfg.control.engage_settle_s
        assert waited_s >= settle_s
        assert rig.service.stats.engage_wait_s == pytest.approx(waited_s, abs=0.1)
        limit = rig.cfg.control.engage_max_speed_m_s
        steady = [r for r in rows[:first] if r["mono_s"] >= rows[first]["mono_s"] - settle_s]
        assert steady and all(_speed(r) <= limit + 0.05 for r in steady)  # (filtered: margin)
        await rig.until(lambda: rig.mock.flight_mode == "OFFBOARD", 3.0, "the mock in offboard")


async def test_a_press_that_cannot_wait_is_refused_and_nothing_engages():
    async with Rig() as rig:
        # no patience from here on (the rig's own first engage waited for the take-off to settle)
        control = dataclasses.replace(rig.service.cfg.control, engage_wait_s=0.0)
        rig.service.cfg = dataclasses.replace(rig.service.cfg, control=control)
        await _fly_fast_then_disengage(rig)
        rig.stick_control.press("engage")
        await rig.until(lambda: rig.service.stats.engage_refusals == 1, 3.0, "the press refused")
        await asyncio.sleep(1.0)
        assert rig.state == "READY" and rig.mock.flight_mode == "HOLD"
        events = [e for r in rig.rows for e in r["events"].split("|") if e]
        assert "engage_refused_unsettled" in events
        # pressed again once it has settled, it engages at once
        await rig.until(lambda: rig.service.settle.reason is None, 10.0, "settled")
        rig.stick_control.press("engage")
        await rig.until(lambda: rig.state.startswith("OFFBOARD"), 2.0, "engaged")
