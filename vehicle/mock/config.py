"""MockConfig and FaultConfig:
the mock autopilot's settings, validated once from one table of ranges.

The mock is configured by value (frozen dataclasses); faults that tests switch at
runtime live in `vehicle.mock.faults.FaultState`, seeded from `FaultConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from spec import Spec, bad_value, validate_fields
from vehicle.flight_modes import AUTOPILOTS

# Default endpoints, as the real autopilots have them: PX4 SITL sends to the
# companion on 14540; ArduCopter SITL listens for TCP clients on 5760.
DEFAULT_URLS = {
    "px4": "udpout://127.0.0.1:14540",
    "ardupilot": "tcpin://127.0.0.1:5760",
}

#: the fault settings, checked at construction and by every ``FaultState`` setter
FAULT_SPECS: dict[str, Spec] = {
    "drop_to_vehicle": Spec(float, 0.0, 1.0),
    "drop_from_vehicle": Spec(float, 0.0, 1.0),
    "latency_s": Spec(float, 0.0, 5.0),
    "jitter_s": Spec(float, 0.0, 5.0),
    "refuse_offboard": Spec(bool),
}
#: the mock's own settings (errors name them ``mock.<name>``)
MOCK_SPECS: dict[str, Spec] = {
    "autopilot": Spec("choice", choices=AUTOPILOTS),
    "physics_hz": Spec(float, 50.0, 2000.0),
    "system_id": Spec(int, 1, 255),
    "component_id": Spec(int, 1, 255),
    "home_lat_deg": Spec(float, -90.0, 90.0),
    "home_lon_deg": Spec(float, -180.0, 180.0),
    "home_alt_m": Spec(float, -500.0, 9000.0),
    "ekf_ready_s": Spec(float, 0.0, 120.0),
    "battery_cells": Spec(int, 1, 14),
    "seed": Spec(int),
}


def check_fault(name: str, value: float) -> float:
    """One fault setting checked against its spec (what ``FaultState``'s setters call)."""
    return FAULT_SPECS[name].check(f"mock.faults.{name}", value)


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
        validate_fields(self, FAULT_SPECS, "mock.faults.")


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
    #: (PX4 v1.16 EKF2's errors on SIH, as its ULog shows them)
    estimate_errors: str = "none"
    battery_cells: int = 4
    seed: int = 0
    faults: FaultConfig = field(default_factory=FaultConfig)
    #: UDP port on 127.0.0.1 where the mock listens for a ground station (0: any free port,
    #: None: no ground-station link). What it sends is forwarded to the companion link once the
    #: companion has sent a heartbeat, as PX4 does with MAV_<n>_FORWARD on both instances.
    gcs_port: int | None = None

    def __post_init__(self) -> None:
        from vehicle.estimate import PRESETS

        if self.gcs_port is not None:
            Spec(int, 0, 65535).check("mock.gcs_port", self.gcs_port)
        Spec("choice", choices=tuple(PRESETS)).check("mock.estimate_errors", self.estimate_errors)
        if not isinstance(self.url, str):
            raise bad_value("mock.url", self.url, "a string (empty: the autopilot's default)")
        validate_fields(self, MOCK_SPECS, "mock.")
        if not isinstance(self.faults, FaultConfig):
            raise bad_value("mock.faults", self.faults, "a FaultConfig")
        if not self.url:
            object.__setattr__(self, "url", DEFAULT_URLS[self.autopilot])
        from vehicle.mock.transport import parse_url  # validates the scheme and port

        parse_url(self.url)
