"""MockConfig and FaultConfig:
the mock autopilot's settings, validated once from one table of ranges.

The mock is configured by value (frozen dataclasses); faults that tests switch at
runtime live in `vehicle.mock.faults.FaultState`, seeded from `FaultConfig`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

AUTOPILOTS = ("px4", "ardupilot")

# Default endpoints, as the real autopilots have them: PX4 SITL sends to the
# companion on 14540; ArduCopter SITL listens for TCP clients on 5760.
DEFAULT_URLS = {
    "px4": "udpout://127.0.0.1:14540",
    "ardupilot": "tcpin://127.0.0.1:5760",
}

# name -> (min, max), inclusive; one table validates every numeric field once.
_RANGES: dict[str, tuple[float, float]] = {
    "physics_hz": (50.0, 2000.0),
    "system_id": (1, 255),
    "component_id": (1, 255),
    "home_lat_deg": (-90.0, 90.0),
    "home_lon_deg": (-180.0, 180.0),
    "home_alt_m": (-500.0, 9000.0),
    "ekf_ready_s": (0.0, 120.0),
    "battery_cells": (1, 14),
    "drop_to_vehicle": (0.0, 1.0),
    "drop_from_vehicle": (0.0, 1.0),
    "latency_s": (0.0, 5.0),
    "jitter_s": (0.0, 5.0),
}


def _check_range(name: str, value: float) -> None:
    lo, hi = _RANGES[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number in [{lo}, {hi}], got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value!r}")


@dataclass(frozen=True)
class FaultConfig:
    """Faults active from the start:
    packet loss each way, added latency and jitter, offboard refusal.
    """

    drop_to_vehicle: float = 0.0
    drop_from_vehicle: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    refuse_offboard: bool = False

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in _RANGES:
                _check_range(f.name, getattr(self, f.name))
        if not isinstance(self.refuse_offboard, bool):
            raise ValueError(f"refuse_offboard must be true or false, got {self.refuse_offboard!r}")


@dataclass(frozen=True)
class MockConfig:
    """What the mock imitates (`autopilot`), where it talks (`url`), and how fast it simulates.

    url schemes: ``udpout://host:port`` (send to a listening client, as PX4 SITL does),
    ``udpin://host:port`` (listen, reply to whoever spoke last), ``tcpin://host:port``
    (TCP server, as ArduCopter SITL). An empty url picks the autopilot's default.
    ``ekf_ready_s``: seconds after boot before the position estimate is ready
    (ArduCopter refuses to arm before; the capture shows about 40 s, tests use less).
    """

    autopilot: str = "px4"
    url: str = ""
    physics_hz: float = 250.0
    system_id: int = 1
    component_id: int = 1
    home_lat_deg: float = 47.3977433
    home_lon_deg: float = 8.5455957
    home_alt_m: float = 489.33
    ekf_ready_s: float = 1.0
    #: what the streamed state estimate carries beside the truth (``vehicle.estimate.PRESETS``):
    #: ``none`` (the truth, the default, as the closed-loop experiments fly) or ``px4_ekf2``
    #: (PX4 v1.16 EKF2's errors on SIH, as its ULog shows them; issue 23)
    estimate_errors: str = "none"
    battery_cells: int = 4
    seed: int = 0
    faults: FaultConfig = field(default_factory=FaultConfig)
    #: UDP port on 127.0.0.1 where the mock listens for a ground station (0: any free port,
    #: None: no ground-station link). What it sends is forwarded to the companion link once the
    #: companion has sent a heartbeat, as PX4 does with MAV_<n>_FORWARD on both instances.
    gcs_port: int | None = None

    def __post_init__(self) -> None:
        if self.gcs_port is not None and (
            isinstance(self.gcs_port, bool)
            or not isinstance(self.gcs_port, int)
            or not 0 <= self.gcs_port <= 65535
        ):
            raise ValueError(f"gcs_port must be a UDP port 0-65535 or None, got {self.gcs_port!r}")
        from vehicle.estimate import PRESETS

        if self.estimate_errors not in PRESETS:
            raise ValueError(
                f"estimate_errors must be one of {sorted(PRESETS)}, got {self.estimate_errors!r}"
            )
        if self.autopilot not in AUTOPILOTS:
            raise ValueError(f"autopilot must be one of {AUTOPILOTS}, got {self.autopilot!r}")
        if not isinstance(self.url, str):
            raise ValueError(f"url must be a string, got {self.url!r}")
        for f in dataclasses.fields(self):
            if f.name in _RANGES:
                _check_range(f.name, getattr(self, f.name))
        if not isinstance(self.faults, FaultConfig):
            raise ValueError("faults must be a FaultConfig")
        if not self.url:
            object.__setattr__(self, "url", DEFAULT_URLS[self.autopilot])
        from vehicle.mock.transport import parse_url  # validates the scheme and port

        parse_url(self.url)
