"""The simulator's ground truth from the real autopilots (vehicle/truth.py): PX4 SIH's
HIL_STATE_QUATERNION and ArduCopter SITL's SIM_STATE arrive at the asked rate, and while the
vehicle hovers they agree with the estimate in every frame and unit (position NED from the
estimator's origin, velocity, yaw) to within what an estimator is off by, and no closer.

What an estimator is off by was measured on the bundled SITLs (the figures beside each check):
PX4's EKF2 in SIH takes its origin's height from a noisy GPS fix (0.4 m off the truth on the
ground in one run), lets the hovering vehicle sink and drift for the first seconds after take-off
while it believes it holds (truth and estimate 0.45 m and 0.5 m/s apart), and realigns its
heading from the magnetometer in the air (13 degrees off in one hover of twelve). A frame or unit
error is far outside each bound: millimetres or centimetres read as metres a hundred- or
thousandfold, a quaternion read in the wrong order about 180 degrees.
The truth stream changes nothing the daemon acts on: the telemetry snapshot has no truth in it,
and the link's liveness is the estimate's alone.
"""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import pytest

from bench.sitl import SitlAutopilot
from daemon.firstrun import arm_or_explain
from vehicle.link import LinkConfig, LinkTelemetry, VehicleLink

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]

TRUTH_RATE_HZ = 50.0
SAMPLE_S = 3.0
#: what the estimate of a hovering vehicle may be off the truth by (measured below), each far
#: inside a frame or unit error
POSITION_GAP_MAX_M = 1.5
VELOCITY_GAP_MEDIAN_MAX_M_S = 1.5
YAW_GAP_MAX_DEG = 25.0


async def _hover(link: VehicleLink, kind: str) -> None:
    await link.wait_healthy(timeout_s=90.0)
    for attempt in range(3):  # a just-landed ArduCopter refuses for a moment
        try:
            await arm_or_explain(link)
            break
        except Exception:
            if attempt == 2:
                raise
            await asyncio.sleep(2.0)
    await link.takeoff(2.0)
    await link.wait_for(
        lambda t: (
            t.in_air and abs(t.relative_altitude_m - 2.0) < 0.3 and t.flight_mode != "TAKEOFF"
        ),
        timeout_s=60.0,
        what="hover at 2 m",
    )
    await asyncio.sleep(2.0)  # the climb's transient settles


async def _sample(link: VehicleLink) -> tuple[list, list, float]:
    """Pairs (truth, estimate) at 20 Hz for SAMPLE_S, and the truth's rate over that time."""
    pairs_truth, pairs_estimate = [], []
    count0, t0 = link.truth_messages, time.monotonic()
    while time.monotonic() - t0 < SAMPLE_S:
        truth = link.truth
        if truth is not None and truth.position_known:
            pairs_truth.append(truth.state)
            pairs_estimate.append(link.telemetry.state)
        await asyncio.sleep(0.05)
    rate_hz = (link.truth_messages - count0) / (time.monotonic() - t0)
    return pairs_truth, pairs_estimate, rate_hz


async def _fly(ap: SitlAutopilot) -> tuple[list, list, float, VehicleLink]:
    cfg = LinkConfig(url=ap.client_url, connect_timeout_s=20.0, truth_rate_hz=TRUTH_RATE_HZ)
    link = VehicleLink(cfg)
    await link.connect()
    try:
        assert link.rate_request_failures == [], link.rate_request_failures
        await _hover(link, ap.kind)
        await link.wait_for(lambda t: link.truth_origin is not None, 10.0, "GPS_GLOBAL_ORIGIN")
        truths, estimates, rate_hz = await _sample(link)
        await link.land()
        return truths, estimates, rate_hz, link
    finally:
        await link.close()


def test_truth_arrives_and_agrees_with_the_estimate_while_hovering(
    autopilot: SitlAutopilot, kind: str
) -> None:
    truths, estimates, rate_hz, link = asyncio.run(_fly(autopilot))
    assert rate_hz >= 0.8 * TRUTH_RATE_HZ, f"{kind}: the truth came at {rate_hz:.1f} Hz"
    assert len(truths) >= 40
    pos_t = np.array([s.pos_ned_m for s in truths])
    pos_e = np.array([s.pos_ned_m for s in estimates])
    gap_m = np.linalg.norm(pos_t - pos_e, axis=1)
    # the position: 0.15-0.46 m apart at the largest in 6 PX4 hovers here (the estimate's origin
    # height and the sinking after take-off), while mm or an AMSL height would be metres
    assert gap_m.max() < POSITION_GAP_MAX_M, f"{kind}: truth - estimate up to {gap_m.max():.2f} m"
    # the truth at the take-off height, metres down from the estimate's origin (not AMSL, not mm,
    # not up): its median 1.44-1.72 m up in those hovers, of the 2 m asked
    truth_down_m = float(np.median(pos_t[:, 2]))
    assert -3.0 < truth_down_m < -0.8, f"{kind}: the truth hovers {truth_down_m:.2f} m down"
    vel_gap = np.linalg.norm(
        np.array([s.vel_ned_m_s for s in truths]) - np.array([s.vel_ned_m_s for s in estimates]),
        axis=1,
    )
    # the velocity's units on the median: PX4 SIH's truth and EKF2's estimate of a vehicle still
    # settling after its take-off, 0.19-0.54 m/s apart on the median in those hovers (the truth
    # drifting at up to 0.46 m/s while the estimate held still), while a unit error (cm/s) would
    # put them a hundredfold apart
    vel_gap_median = float(np.median(vel_gap))
    assert vel_gap_median < VELOCITY_GAP_MEDIAN_MAX_M_S, (
        f"{kind}: velocity apart by {vel_gap_median:.2f} m/s (median)"
    )
    # the heading: PX4 SIH's truth and EKF2's estimate just after the in-air heading realignment,
    # the largest gap of each of 12 runs here: 2.4-3.5 degrees in 11, 13.4 in one (which
    # held its estimate 12.6 degrees off on the median), and 6.6 in one CI run; ArduPilot's own
    # pre-arm check lets its estimators disagree by 15 degrees of yaw
    yaw_gap = [
        abs(math.degrees(math.remainder(t.yaw_rad - e.yaw_rad, 2 * math.pi)))
        for t, e in zip(truths, estimates, strict=True)
    ]
    assert max(yaw_gap) < YAW_GAP_MAX_DEG, f"{kind}: yaw apart by up to {max(yaw_gap):.1f} deg"
    # the control path's snapshot carries the estimate only
    assert "truth" not in {f for f in LinkTelemetry.__dataclass_fields__}
    assert link.streams_touched == frozenset()  # the truth's rate given back on close too
