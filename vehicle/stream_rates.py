"""Which MAVLink streams the daemon asks the autopilot for, and putting them back on exit.

An autopilot streams far more than the daemon reads: PX4 v1.16's onboard link sends about
400 messages a second by default (SITL, measured), ATTITUDE at 100 Hz, ATTITUDE_QUATERNION,
HIGHRES_IMU and GLOBAL_POSITION_INT at 50, ODOMETRY at 30..., and MAVSDK parses every one of them
on the companion computer. With ``link.streams: daemon`` the link sets, with
MAV_CMD_SET_MESSAGE_INTERVAL on this link only, the streams the daemon and MAVSDK's telemetry
read to the rates they need (``daemon_streams``) and turns off the high-rate ones nothing reads
(``UNUSED_STREAMS``); on close it sets every stream it touched back to the autopilot's default
(interval 0, which both PX4 and ArduPilot read as "the default rate"; ArduPilot's default is the
port's SRn_ rate, PX4's its mavlink mode's). ``link.streams: mavsdk`` keeps the earlier way:
MAVSDK's ``set_rate_*`` calls, other streams left as the autopilot sends them, nothing restored.

The plan is pure (``daemon_streams``); ``StreamRates`` applies and restores it through a
``send(msg_id, interval_us) -> MAV_RESULT`` coroutine the link provides.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_RESULT_ACCEPTED = 0
INTERVAL_OFF_US = -1.0  # MAV_CMD_SET_MESSAGE_INTERVAL: stop sending
INTERVAL_DEFAULT_US = 0.0  # ... the autopilot's default rate
STREAM_CHOICES = ("daemon", "mavsdk")
SENT_UNCONFIRMED = -2  # a sender's answer: the command went out, no acknowledgement awaited


@dataclass(frozen=True)
class StreamRequest:
    """One stream and the rate to ask for (``rate_hz`` 0: off)."""

    msg_id: int
    name: str
    rate_hz: float
    reader: str  # who reads it (why it is asked for)

    @property
    def interval_us(self) -> float:
        """The MAV_CMD_SET_MESSAGE_INTERVAL param2 for this request."""
        return INTERVAL_OFF_US if self.rate_hz <= 0 else 1e6 / self.rate_hz


#: streamed by PX4 v1.16 on its onboard link by default (SITL capture), read by nothing here:
#: neither the daemon's MAVLink-direct handlers nor MAVSDK's telemetry the link subscribes to
UNUSED_STREAMS: tuple[tuple[int, str], ...] = (
    (31, "ATTITUDE_QUATERNION"),
    (105, "HIGHRES_IMU"),
    (331, "ODOMETRY"),
    (141, "ALTITUDE"),
    (132, "DISTANCE_SENSOR"),
    (83, "ATTITUDE_TARGET"),
    (85, "POSITION_TARGET_LOCAL_NED"),
    (36, "SERVO_OUTPUT_RAW"),
    (74, "VFR_HUD"),
    (29, "SCALED_PRESSURE"),
    (241, "VIBRATION"),
)


def daemon_streams(
    autopilot: str, telemetry_rate_hz: float, status_rate_hz: float
) -> tuple[StreamRequest, ...]:
    """The streams to ask ``autopilot`` ("px4" | "ardupilot") for: the ones read at their
    rates first, then the unused ones off. Raises ValueError for a rate that is not a finite
    positive number."""
    rates = (("telemetry_rate_hz", telemetry_rate_hz), ("status_rate_hz", status_rate_hz))
    for name, rate in rates:
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise ValueError(f"{name}={rate!r} is not allowed: expected a finite number > 0")
    fast, slow = float(telemetry_rate_hz), float(status_rate_hz)
    wanted = [
        StreamRequest(30, "ATTITUDE", fast, "daemon: attitude and body rates"),
        StreamRequest(32, "LOCAL_POSITION_NED", fast, "daemon: position and velocity"),
        StreamRequest(33, "GLOBAL_POSITION_INT", min(fast, 10.0), "daemon: relative altitude"),
        StreamRequest(245, "EXTENDED_SYS_STATE", slow, "daemon: landed state"),
        StreamRequest(1, "SYS_STATUS", slow, "MAVSDK: health"),
        StreamRequest(147, "BATTERY_STATUS", 1.0, "MAVSDK: battery"),
        StreamRequest(242, "HOME_POSITION", 1.0, "MAVSDK: health (home position)"),
    ]
    if autopilot == "ardupilot":
        wanted.append(StreamRequest(193, "EKF_STATUS_REPORT", slow, "MAVSDK: health (EKF)"))
    off = [StreamRequest(mid, name, 0.0, "nobody: off") for mid, name in UNUSED_STREAMS]
    return tuple(wanted + off)


def truth_streams(autopilot: str, truth_rate_hz: float) -> tuple[StreamRequest, ...]:
    """The ground-truth stream of a simulator (``vehicle.truth.TRUTH_MESSAGES``: PX4 SIH's
    HIL_STATE_QUATERNION, ArduPilot SITL's SIM_STATE) at ``truth_rate_hz``; nothing for an
    autopilot without one or a rate of 0. Read by the lab (simulated pilot, figures, flight log),
    never by the control path. (Its origin, GPS_GLOBAL_ORIGIN, is asked for by
    MAV_CMD_REQUEST_MESSAGE: the link, ``VehicleLink.truth``.)"""
    from vehicle.truth import TRUTH_MESSAGES

    if not (isinstance(truth_rate_hz, (int, float)) and math.isfinite(truth_rate_hz)):
        raise ValueError(f"truth_rate_hz={truth_rate_hz!r} is not allowed: expected a number >= 0")
    if truth_rate_hz <= 0 or autopilot not in TRUTH_MESSAGES:
        return ()
    name, msg_id = TRUTH_MESSAGES[autopilot]
    return (StreamRequest(msg_id, name, float(truth_rate_hz), "lab: ground truth (vehicle.truth)"),)


SendInterval = Callable[[int, float], Awaitable[int]]


class StreamRates:
    """Applies a stream plan through ``send(msg_id, interval_us) -> MAV_RESULT`` and restores
    every stream it set to the autopilot's default."""

    def __init__(self, send: SendInterval) -> None:
        self._send = send
        self.touched: set[int] = set()  # changed by this link (accepted): restored at close
        self.failures: list[str] = []
        #: streams the autopilot refused to turn off: it does not have them (not a failure)
        self.not_offered: set[int] = set()

    async def apply(self, plan: tuple[StreamRequest, ...]) -> list[str]:
        """Send every request; returns (and keeps) the wanted streams the autopilot refused, in
        words. A refused or unanswered request degrades telemetry, it does not stop the link."""
        failed = []
        for req in plan:
            reason = await self._one(req.msg_id, req.interval_us)
            if not reason:
                self.touched.add(req.msg_id)
            elif req.rate_hz <= 0:
                self.not_offered.add(req.msg_id)
            else:
                failed.append(f"{req.name} ({req.msg_id}) at {req.rate_hz:g} Hz: {reason}")
        self.failures.extend(failed)
        return failed

    async def restore(self, send: SendInterval | None = None) -> list[str]:
        """Set every stream this link touched back to the autopilot's default rate, through
        ``send`` if given (the link's unacknowledged sender when the autopilot has gone quiet);
        returns what was refused or is not confirmed."""
        ids = sorted(self.touched)
        # all at once: a service stop has about a second for everything (daemon.app)
        reasons = await asyncio.gather(*(self._one(m, INTERVAL_DEFAULT_US, send) for m in ids))
        failed = []
        for msg_id, reason in zip(ids, reasons, strict=True):
            if reason:
                failed.append(f"restore {msg_id}: {reason}")
            else:
                self.touched.discard(msg_id)
        self.failures.extend(failed)
        return failed

    async def _one(self, msg_id: int, interval_us: float, send: SendInterval | None = None) -> str:
        try:
            result = await (send or self._send)(msg_id, interval_us)
        except Exception as exc:  # VehicleError, a timeout: say it, go on with the next
            return getattr(exc, "reason", None) or f"{type(exc).__name__}: {exc}"
        if result == SENT_UNCONFIRMED:
            return "sent without waiting for an answer (the autopilot had gone quiet)"
        return "" if result == MAV_RESULT_ACCEPTED else f"MAV_RESULT {result}"
