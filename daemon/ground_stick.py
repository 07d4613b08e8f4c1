"""The stick at the ground station: MANUAL_CONTROL as a stick source for the control loop.

``GroundStickReader(cfg, centre_tolerance, vehicle_system_id, autopilot)`` offers the same
``poll(now_s) -> StickSample`` as the USB ``JoystickReader``. The link hands it every
MANUAL_CONTROL from a system other than the autopilot (``offer``, on the event loop, from
``VehicleLink.watch_other_systems``); only the configured ground station's
(``joystick.gcs_system_id`` / ``gcs_component_id``) addressed to this vehicle or broadcast
count. Others are dropped and counted per sender and reason; malformed ones (a field missing,
not an integer, an axis beyond +-1000 other than INT16_MAX "invalid") are dropped and counted
too, so that nothing of them is flown.

Each tick reads the latest accepted message (the loop runs at 50 Hz, QGroundControl sends at
about 25 Hz: the engine sees each message about twice), by its age on this computer's clock:

- age <= ``mavlink_stale_s``: fresh, flown as is.
- ``mavlink_stale_s`` < age <= ``mavlink_lost_s``: stale. Counted (ticks and episodes, event
  ``gcs_stick_stale``) and still flown as the last value, with every button read released
  (nothing engages or toggles on old data). The last value and not hover, because short gaps
  are what a telemetry radio does all the time (a SiK link loses about 5 % of its packets, in
  bursts): a hover for each would jerk the vehicle level and back several times a minute,
  exactly the abrupt commands the assistance exists to remove, while the loss threshold bounds
  how long an old value is flown (0.5 s by default).
- age > ``mavlink_lost_s`` (or nothing received yet): input loss. ``connected`` is False (event
  ``unplugged``), which the service treats as an unplugged USB stick: hover at the next tick,
  offboard stopped after ``control.input_loss_s``. When messages come back (event
  ``plugged``) the stick counts again only once it has been seen centred, and engaging needs
  the engage button held again, as after a USB replug.

Axes and shaping: (speed, yaw, climb) = (x, r, z) in QGroundControl's conventions
(``vehicle.manual_control``), then each axis's ``deadzone`` and ``expo`` from the config. No
calibration (the ground station calibrated its own stick) and no ``invert``: that key undoes
SDL's forward-is-negative on USB, while MANUAL_CONTROL is already forward-, right- and
up-positive (a reversed axis is set in QGroundControl's calibration).
Buttons: ``engage_button``, ``assist_button`` and ``arm_button`` are bit numbers of
``buttons`` (0-15) and ``buttons2`` (16-31), with the USB path's hold rules.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from daemon.config import JoystickConfig
from daemon.joystick import StickSample, button_actions
from daemon.shaping import IDENTITY, AxisShaping
from vehicle.manual_control import (
    GroundStation,
    MalformedManualControl,
    ManualControl,
    invalid_axes,
    parse_manual_control,
    stick_axes,
    z_range_for,
)

log = logging.getLogger("teleopd")


@dataclass
class GroundStickCounters:
    """What the reader saw: accepted, dropped per reason and sender, stale and lost episodes."""

    accepted: int = 0
    dropped: Counter = field(default_factory=Counter)  # "reason sysid/compid" -> count
    invalid_axis_messages: int = 0
    stale_ticks: int = 0
    stale_episodes: int = 0
    lost_episodes: int = 0

    @property
    def dropped_total(self) -> int:
        """Messages that did not count, for any reason."""
        return sum(self.dropped.values())

    def as_dict(self) -> dict[str, Any]:
        """Plain data for summaries and benchmarks."""
        return {
            "accepted": self.accepted,
            "dropped": dict(sorted(self.dropped.items())),
            "dropped_total": self.dropped_total,
            "invalid_axis_messages": self.invalid_axis_messages,
            "stale_ticks": self.stale_ticks,
            "stale_episodes": self.stale_episodes,
            "lost_episodes": self.lost_episodes,
        }


def axis_shaping(cfg: JoystickConfig) -> tuple[AxisShaping, AxisShaping, AxisShaping]:
    """Per-axis shaping for the ground stick: the config's deadzone and expo, no calibration,
    no inversion (MANUAL_CONTROL is already forward-, right- and up-positive)."""
    return tuple(AxisShaping(IDENTITY, False, a.deadzone, a.expo) for a in cfg.axes)


class GroundStickReader:
    """MANUAL_CONTROL from the configured ground station as the loop's stick (module doc)."""

    def __init__(
        self,
        cfg: JoystickConfig,
        centre_tolerance: float = 0.05,
        vehicle_system_id: int = 1,
        autopilot: str = "px4",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.cfg = cfg
        self.centre_tolerance = centre_tolerance
        self.vehicle_system_id = int(vehicle_system_id)
        self.z_range = z_range_for(autopilot, cfg.mavlink_z_range)
        self.station = GroundStation(cfg.gcs_system_id, cfg.gcs_component_id)
        self.clock = clock
        self.counters = GroundStickCounters()
        self._shaping = axis_shaping(cfg)
        self._buttons = button_actions(cfg)
        self._latest: ManualControl | None = None
        self._latest_arrival_s = -float("inf")
        self._connected = False
        self._stale = False
        self._needs_centre = True
        #: test and benchmark seam: called with (arrival_s, message) for each accepted message
        self.on_accept: Callable[[float, ManualControl], None] | None = None

    @property
    def connected(self) -> bool:
        """Whether the ground stick counted as present at the last poll."""
        return self._connected

    def offer(
        self, system_id: int, component_id: int, fields: Mapping[str, Any] | None, arrival_s: float
    ) -> bool:
        """One MANUAL_CONTROL from another system; True if it counts (the latest stick now)."""
        sender = f"{int(system_id)}/{int(component_id)}"
        if fields is None:
            self.counters.dropped[f"malformed {sender}"] += 1
            return False
        try:
            msg = parse_manual_control(system_id, component_id, fields)
        except MalformedManualControl:
            self.counters.dropped[f"malformed {sender}"] += 1
            return False
        reason = self.station.verdict(msg, self.vehicle_system_id)
        if reason is not None:
            self.counters.dropped[f"{reason} {sender}"] += 1
            return False
        self.counters.accepted += 1
        if invalid_axes(msg):
            self.counters.invalid_axis_messages += 1
        if arrival_s >= self._latest_arrival_s:
            self._latest, self._latest_arrival_s = msg, arrival_s
        if self.on_accept is not None:
            self.on_accept(arrival_s, msg)
        return True

    def _freshness(self) -> str:
        """fresh, stale or lost, from the latest message's age."""
        if self._latest is None:
            return "lost"
        age_s = self.clock() - self._latest_arrival_s
        if age_s > self.cfg.mavlink_lost_s:
            return "lost"
        return "stale" if age_s > self.cfg.mavlink_stale_s else "fresh"

    def poll(self, now_s: float) -> StickSample:
        """This tick's ground stick (see the module doc for fresh, stale and lost)."""
        events: list[str] = []
        freshness = self._freshness()
        if freshness == "lost":
            if self._connected:
                events.append("unplugged")
                self.counters.lost_episodes += 1
            self._connected = self._stale = False
            self._needs_centre = True
            for button in self._buttons:
                button.update(False, now_s)
            return StickSample(now_s, False, False, False, (0.0, 0.0, 0.0), tuple(events))
        if not self._connected:
            events.append("plugged")
            self._connected = True
        stale = freshness == "stale"
        if stale:
            self.counters.stale_ticks += 1
            if not self._stale:
                self.counters.stale_episodes += 1
                events.append("gcs_stick_stale")
        self._stale = stale
        msg = self._latest
        raw = stick_axes(msg, self.z_range)
        values = tuple(s.apply(v)[0] for s, v in zip(self._shaping, raw, strict=True))
        stick = (values[0], values[1], values[2])
        centred = all(abs(v) <= self.centre_tolerance for v in stick)
        if self._needs_centre and centred and not stale:
            self._needs_centre = False
        usable = not self._needs_centre
        for button in self._buttons:
            pressed = not stale and msg.pressed(button.index)
            if button.update(pressed, now_s) and usable:
                events.append(button.action)
        return StickSample(now_s, True, usable, centred, stick, tuple(events), self.name)

    @property
    def name(self) -> str:
        """What the status and the log call this stick."""
        return f"ground station {self.station.system_id}/{self.station.component_id}"

    def close(self) -> None:
        """Nothing to release (the link owns the subscription)."""


def ground_stick_on(link: Any, cfg: JoystickConfig, centre_tolerance: float) -> GroundStickReader:
    """A reader fed by ``link`` (connected): every MANUAL_CONTROL from another system.

    Warns when the link speaks with another system id than the autopilot's: PX4 then never
    forwards a MANUAL_CONTROL addressed to the vehicle to this link (only broadcast ones)."""
    own = getattr(getattr(link, "config", None), "system_id", None)
    if own is not None and own != link.source.system_id:
        log.warning(
            "link.system_id is %d but the autopilot is system %d: PX4 forwards the ground "
            "station's MANUAL_CONTROL (addressed to system %d) only to a link where it heard "
            "that system id; set link.system_id: %d",
            own,
            link.source.system_id,
            link.source.system_id,
            link.source.system_id,
        )
    reader = GroundStickReader(cfg, centre_tolerance, link.source.system_id, link.autopilot)
    link.watch_other_systems("MANUAL_CONTROL", reader.offer)
    return reader
