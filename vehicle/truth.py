"""The simulator's true state beside the autopilot's estimate, in the estimate's frames and units.

In software-in-the-loop the simulator knows where the vehicle really is; the autopilot streams
only what its estimator believes (ATTITUDE, LOCAL_POSITION_NED), and that is all the daemon flies
on, in SITL as in the field. A person at the stick watches the vehicle itself, so the lab's
simulated pilot, its figures and the flight log's ``truth_*`` columns read the truth, parsed here.
Nothing of the service's control path reads it (``VehicleLink.truth`` is a property of its own,
never part of ``LinkTelemetry``).

Which message carries the truth
-------------------------------
- PX4 v1.16 SIH: ``HIL_STATE_QUATERNION`` (id 115). PX4's mavlink stream of that name is filled
  from the simulator's ``vehicle_attitude_groundtruth``, ``vehicle_angular_velocity_groundtruth``,
  ``vehicle_global_position_groundtruth`` and ``vehicle_local_position_groundtruth`` topics, which
  SIH publishes; it is in no default stream set of the onboard link and is switched on from the
  companion link with ``MAV_CMD_SET_MESSAGE_INTERVAL`` (param1 115). Units: attitude quaternion
  (w, x, y, z; body FRD to NED), body rates rad/s (FRD), latitude/longitude degE7, altitude mm
  above mean sea level, velocity north/east/down in cm/s (int16: a 1 cm/s step), ``time_usec``
  the autopilot's boot time.
- ArduCopter SITL: ``SIM_STATE`` (id 108), the SITL physics' own state (``SIM::sim_state_send``),
  also switched on with ``MAV_CMD_SET_MESSAGE_INTERVAL`` (param1 108). Units: quaternion
  ``q1..q4`` (w, x, y, z) and roll/pitch/yaw in rad, body rates ``xgyro..zgyro`` rad/s (FRD),
  ``lat_int``/``lon_int`` degE7 (the float ``lat``/``lon``, which ArduCopter 4.7-dev fills with
  degE7 as well, are used only when those are absent: a float32 holds a latitude to about 0.5 m),
  ``alt`` metres above mean sea level, ``vn, ve, vd`` m/s. It carries no time: the arrival time
  stands in. ArduCopter's one stream for id 108 sends ``SIMSTATE`` (id 164) with it, which has
  neither the altitude nor the velocity and is not read.

Measured on the bundled SITLs (``../shared/sitl``, on the ground, 20 Hz asked): PX4 v1.16 acks
the interval for 115 and streams it at 19.9 Hz, with ``time_usec`` 0 (its ground-truth attitude
carries no timestamp: the arrival time stands in there too), and refuses 108 and 164 (FAILED);
ArduCopter acks 108 (19.6 Hz of each of SIM_STATE and SIMSTATE) and denies 115 ("No ap_message
for mavlink id (115)"). Both answer MAV_CMD_REQUEST_MESSAGE for GPS_GLOBAL_ORIGIN. The truth and
the estimate agreed on the ground to 2 cm in one run (PX4: -0.200 / -0.219 m north, 0.045 /
0.063 m east, -0.41 / -0.42 m down) and to 1.5 degrees of yaw (ArduCopter's compass heading); in
another PX4's estimate stood 0.39 m higher on the ground (EKF2 takes its origin's height from a
GPS fix), and in the hover after take-off EKF2 was 0.45 m, 0.5 m/s and up to 13 degrees of
heading off the truth (``tests/sitl/test_truth_stream.py`` gives the figures); ArduCopter 3 cm,
0.03 m/s and 2 degrees.

The frame: the estimate's ``LOCAL_POSITION_NED`` is relative to the estimator's origin, which
both autopilots report in ``GPS_GLOBAL_ORIGIN`` (id 49: degE7, mm above mean sea level). The true
position is projected onto that same origin (azimuthal equidistant, as PX4's ``MapProjection``;
at the tens of metres flown here every flat-earth projection agrees to well under a millimetre)
with each autopilot's own earth radius (``EARTH_RADIUS_M``), so truth minus estimate is the
estimator's error. Until the origin is known the true position is NaN (velocity and attitude
need no origin). Velocities are NED (m/s), attitude the ZYX Euler angles of ``vehicle.state``,
rates FRD; everything SI and radians, as the estimate's ``VehicleState``.

Public API: ``TRUTH_MESSAGES`` (autopilot -> (message name, id)), ``GPS_GLOBAL_ORIGIN_ID``,
``GeodeticOrigin`` (``from_gps_global_origin(fields)``), ``ned_from_geodetic``,
``GroundTruth`` (frozen: ``state``, ``source``, ``received_s``, ``position_known``),
``truth_from_message(name, fields, origin, autopilot, received_s)``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from vehicle.state import VehicleState, quaternion_to_euler

#: the message that carries the simulator's true state, per autopilot (see the module docstring)
TRUTH_MESSAGES: dict[str, tuple[str, int]] = {
    "px4": ("HIL_STATE_QUATERNION", 115),
    "ardupilot": ("SIM_STATE", 108),
}
GPS_GLOBAL_ORIGIN_ID = 49
#: the sphere each autopilot projects its local frame on: PX4 CONSTANTS_RADIUS_OF_EARTH;
#: ArduPilot's LOCATION_SCALING_FACTOR (0.011131884502145034 m per 1e-7 degree)
EARTH_RADIUS_M: dict[str, float] = {"px4": 6_371_000.0, "ardupilot": 6_378_100.0}


@dataclass(frozen=True)
class GeodeticOrigin:
    """The estimator's local-frame origin: degrees and metres above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    @classmethod
    def from_gps_global_origin(cls, fields: Mapping[str, Any]) -> GeodeticOrigin | None:
        """From GPS_GLOBAL_ORIGIN's fields (degE7, mm); None for missing or non-finite ones."""
        try:
            lat = float(fields["latitude"]) * 1e-7
            lon = float(fields["longitude"]) * 1e-7
            alt = float(fields["altitude"]) * 1e-3
        except (KeyError, TypeError, ValueError):
            return None
        if not all(math.isfinite(v) for v in (lat, lon, alt)) or abs(lat) > 90 or abs(lon) > 180:
            return None
        return cls(lat, lon, alt)


def ned_from_geodetic(
    lat_deg: float, lon_deg: float, alt_m: float, origin: GeodeticOrigin, earth_radius_m: float
) -> tuple[float, float, float]:
    """North, east, down (m) of a point from ``origin``: the azimuthal equidistant projection on
    a sphere of ``earth_radius_m`` (PX4's ``MapProjection::project``), down from the altitudes."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    cos_dlon = math.cos(lon - lon0)
    arg = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * cos_dlon
    c = math.acos(min(1.0, max(-1.0, arg)))
    k = c / math.sin(c) if c > 1e-12 else 1.0
    north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * cos_dlon)
    east = k * math.cos(lat) * math.sin(lon - lon0)
    return north * earth_radius_m, east * earth_radius_m, origin.alt_m - alt_m


@dataclass(frozen=True)
class GroundTruth:
    """The simulator's true state at one instant, in the estimate's frames (module docstring).

    ``state`` is a ``VehicleState`` (NED position from the estimator's origin, NaN while that
    origin is unknown; NED velocity; ZYX attitude; FRD body rates; ``timestamp_s`` the autopilot's
    boot time where the message has one, else the arrival time); ``source`` the message name;
    ``received_s`` the link clock at arrival.
    """

    state: VehicleState
    source: str
    received_s: float
    position_known: bool


def _finite(values: tuple) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _quaternion(fields: Mapping[str, Any], names: tuple[str, ...]) -> tuple[float, ...] | None:
    if len(names) == 1:
        q = fields.get(names[0])
        q = tuple(q) if isinstance(q, (list, tuple)) and len(q) == 4 else None
    else:
        q = tuple(fields.get(n) for n in names)
    if q is None or not _finite(q) or abs(sum(v * v for v in q) - 1.0) > 0.1:
        return None
    return tuple(float(v) for v in q)


def _hil_state_quaternion(f: Mapping[str, Any]) -> tuple | None:
    """(q, rates, lat, lon, alt, vel, time_s) of HIL_STATE_QUATERNION, or None."""
    q = _quaternion(f, ("attitude_quaternion",))
    rates = (f.get("rollspeed"), f.get("pitchspeed"), f.get("yawspeed"))
    geo = (f.get("lat"), f.get("lon"), f.get("alt"))
    vel = (f.get("vx"), f.get("vy"), f.get("vz"))
    t_us = f.get("time_usec")
    if q is None or not (_finite(rates) and _finite(geo) and _finite(vel)):
        return None
    geo_si = (geo[0] * 1e-7, geo[1] * 1e-7, geo[2] * 1e-3)
    vel_si = tuple(v * 1e-2 for v in vel)
    time_s = t_us * 1e-6 if _finite((t_us,)) and t_us > 0 else None
    return q, rates, geo_si, vel_si, time_s


def _sim_state(f: Mapping[str, Any]) -> tuple | None:
    """(q, rates, lat, lon, alt, vel, None) of ArduPilot's SIM_STATE, or None."""
    q = _quaternion(f, ("q1", "q2", "q3", "q4"))
    rates = (f.get("xgyro"), f.get("ygyro"), f.get("zgyro"))
    vel = (f.get("vn"), f.get("ve"), f.get("vd"))
    lat_int, lon_int = f.get("lat_int"), f.get("lon_int")
    if _finite((lat_int, lon_int)) and (lat_int or lon_int):
        lat, lon = lat_int * 1e-7, lon_int * 1e-7
    else:  # ArduCopter 4.7-dev fills these float "deg" fields with degE7 too: told by size
        lat, lon = f.get("lat"), f.get("lon")
        if _finite((lat, lon)) and (abs(lat) > 90.0 or abs(lon) > 180.0):
            lat, lon = lat * 1e-7, lon * 1e-7
    geo = (lat, lon, f.get("alt"))
    if q is None or not (_finite(rates) and _finite(vel) and _finite(geo)):
        return None
    return q, rates, geo, vel, None


_PARSERS = {"HIL_STATE_QUATERNION": _hil_state_quaternion, "SIM_STATE": _sim_state}


def truth_from_message(
    name: str,
    fields: Mapping[str, Any],
    origin: GeodeticOrigin | None,
    autopilot: str,
    received_s: float,
) -> GroundTruth | None:
    """The ``GroundTruth`` in message ``name`` (``HIL_STATE_QUATERNION`` or ``SIM_STATE``), its
    position projected on ``origin`` with ``autopilot``'s earth radius; None if a field is
    missing or not finite (a bad message is dropped, never half used)."""
    parser = _PARSERS.get(name)
    if parser is None:
        allowed = ", ".join(sorted(_PARSERS))
        raise ValueError(f"truth message {name!r} is not allowed: expected one of {allowed}")
    parsed = parser(fields)
    if parsed is None:
        return None
    q, rates, geo, vel, time_s = parsed
    roll, pitch, yaw = quaternion_to_euler(q)
    radius = EARTH_RADIUS_M.get(autopilot, EARTH_RADIUS_M["px4"])
    pos = ned_from_geodetic(*geo, origin, radius) if origin is not None else (math.nan,) * 3
    state = VehicleState.from_ned(
        roll_rad=roll,
        pitch_rad=pitch,
        yaw_rad=yaw,
        roll_rate_rad_s=rates[0],
        pitch_rate_rad_s=rates[1],
        yaw_rate_rad_s=rates[2],
        vel_ned_m_s=vel,
        pos_ned_m=pos,
        timestamp_s=received_s if time_s is None else time_s,
    )
    return GroundTruth(state, name, float(received_s), origin is not None)
