"""The daemon's configuration: YAML loaded once into frozen dataclasses, validated from one table.

``TABLE`` below is the single statement of every daemon key: its type, range or choices,
default and meaning. The ``engine``, ``setpoints`` and ``link`` sections are handed to
their owners' validators (``EngineConfig.from_mapping``, ``SetpointConfig``,
``LinkConfig``), so the whole file is checked before anything connects. Any problem
raises :class:`ConfigError` (a ``ValueError``) naming the key path, the value and what
is allowed; the CLI turns it into exit code 2.

Public API: ``load_config(path)``, ``config_from_mapping(data, source)``,
``default_mapping()``, ``resolved_mapping(cfg)``, ``SIM_CONFIG_PATH``, ``DaemonConfig``.
Every section in ``REQUIRED_SECTIONS`` must be present in a file (keys inside a
section default from the table); ``sim`` and ``gcs`` are optional. A ``faults`` section is
refused: fault injection is a lab-only hook, handed to the service as an object.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from spec import Spec, SpecError, bad_value, check_keys
from vehicle.flight_modes import AUTOPILOTS
from vehicle.severity import STATUS_TEXT_SEVERITIES

REPO_CONFIGS = Path(__file__).resolve().parents[1] / "configs"
SIM_CONFIG_PATH = REPO_CONFIGS / "sim.yaml"


class ConfigError(SpecError):
    """A config file or key is not acceptable; the message names the key path and what is
    allowed (a key's message is ``spec``'s, the one format of every table)."""


def _axis(axis: int, invert: bool, expo: float) -> dict[str, Spec]:
    return {
        "axis": Spec(
            "int",
            0,
            15,
            default=axis,
            doc="SDL axis index (raw joystick) or SDL GameController axis (0 leftx, 1 lefty, 2 "
            "rightx, 3 righty, 4/5 triggers)",
        ),
        "invert": Spec(
            "bool",
            default=invert,
            doc="flip the sign after calibration (SDL reports stick-forward as negative)",
        ),
        "deadzone": Spec(
            "float",
            0.0,
            0.5,
            default=0.05,
            doc="PX4-style deadzone: |x| below it reads 0, the rest is rescaled to reach 1 at full "
            "deflection",
        ),
        "expo": Spec(
            "float",
            0.0,
            1.0,
            default=expo,
            doc="PX4 expo e in (1-e)x + e x^3: 0 linear, 1 fully cubic",
        ),
    }


# The one table: section -> key -> Spec (nested once more for joystick axes).
TABLE: dict[str, dict[str, Any]] = {
    "control": {
        "rate_hz": Spec(
            "float",
            10.0,
            200.0,
            default=50.0,
            doc="control tick rate; setpoints are sent once per tick",
        ),
        "deadline_ms": Spec(
            "float",
            1.0,
            100.0,
            default=15.0,
            doc="the next available set must be ready this long after the tick started, else the "
            "tick flies raw (counted)",
        ),
        "stall_ms": Spec(
            "float",
            20.0,
            5000.0,
            default=200.0,
            doc="the independent watchdog thread commands hover and stops offboard if no tick for "
            "this long",
        ),
        "input_loss_s": Spec(
            "float",
            0.0,
            30.0,
            default=1.0,
            doc="after this long without a joystick in offboard, offboard is stopped so the "
            "autopilot's failsafe takes over (hover meanwhile)",
        ),
        "link_loss_s": Spec(
            "float",
            0.1,
            30.0,
            default=1.0,
            doc="no telemetry from the autopilot for this long (or the link says lost) is link "
            "loss (FAILSAFE)",
        ),
        "centre_tolerance": Spec(
            "float",
            0.0,
            0.5,
            default=0.05,
            doc="every axis within this of 0 (after shaping) counts as a centred stick for "
            "engaging",
        ),
        "auto_engage": Spec(
            "bool",
            default=False,
            doc="engage offboard without a button press once READY and centred (sim only)",
        ),
        "engage_max_speed_m_s": Spec(
            "float",
            0.0,
            10.0,
            default=0.2,
            doc="offboard engages only on a settled vehicle: ground speed at most this (a press on "
            "a drifting vehicle waits for it, up to engage_wait_s)",
        ),
        "engage_max_rate_rad_s": Spec(
            "float",
            0.0,
            10.0,
            default=0.2,
            doc="offboard engages only on a settled vehicle: every body rate at most this",
        ),
        "engage_settle_s": Spec(
            "float",
            0.0,
            30.0,
            default=0.5,
            doc="the vehicle must stay within the engage limits this long before offboard engages",
        ),
        "engage_wait_s": Spec(
            "float",
            0.0,
            120.0,
            default=20.0,
            doc="an engage press on an unsettled vehicle waits this long for it to settle, then is "
            "refused (press again)",
        ),
        "lag_warn_ms": Spec(
            "float",
            0.1,
            1000.0,
            default=5.0,
            doc="a tick starting this late is counted as lagging and logged",
        ),
        "realtime_priority": Spec(
            "int",
            0,
            99,
            default=0,
            doc="SCHED_FIFO priority for the control loop if allowed (0 = leave the scheduler "
            "alone)",
        ),
    },
    "worker": {
        "mode": Spec(
            "choice",
            default="process",
            doc="where observe_and_prepare runs: its own process (default), a thread, or inline in "
            "the loop",
            choices=("process", "thread", "inline"),
        ),
        "restart_after_misses": Spec(
            "int",
            2,
            10000,
            default=50,
            doc="a worker whose answer is this many ticks overdue is considered hung and restarted",
        ),
        "restart_backoff_s": Spec(
            "float",
            0.0,
            30.0,
            default=0.5,
            doc="wait this long before starting a replacement worker",
        ),
        "seed": Spec(
            "int",
            0,
            2**31 - 1,
            default=0,
            doc="seed of the intent engine (deterministic given the seed)",
        ),
    },
    "joystick": {
        "source": Spec(
            "choice",
            default="usb",
            doc="where the stick comes from: usb (a stick on this computer, through SDL) or "
            "mavlink (the ground station's MANUAL_CONTROL, forwarded by the autopilot; README 'The "
            "stick at the ground station')",
            choices=("usb", "mavlink"),
        ),
        "device": Spec(
            "index_or_name", default=0, doc="which stick: SDL index, exact name, or SDL GUID"
        ),
        "mapping": Spec(
            "choice",
            default="auto",
            doc="auto: SDL GameController mapping if SDL knows the stick, else raw axes",
            choices=("auto", "gamecontroller", "raw"),
        ),
        "speed": _axis(3, True, 0.0),
        "yaw": _axis(0, False, 0.0),
        "climb": _axis(1, True, 0.0),
        "engage_button": Spec(
            "int",
            -1,
            31,
            default=0,
            doc="hold to engage offboard, hold again to disengage (-1 none); usb: the SDL button, "
            "mavlink: the bit of MANUAL_CONTROL buttons (0-15) and buttons2 (16-31)",
        ),
        "assist_button": Spec(
            "int", -1, 31, default=1, doc="press to toggle assistance on/off (-1 none)"
        ),
        "arm_button": Spec(
            "int", -1, 31, default=-1, doc="hold to arm/disarm (-1 = off, the default)"
        ),
        "engage_hold_s": Spec(
            "float", 0.0, 5.0, default=0.5, doc="how long the engage button must be held"
        ),
        "arm_hold_s": Spec(
            "float", 0.0, 5.0, default=1.0, doc="how long the arm button must be held"
        ),
        "calibration_file": Spec(
            "path",
            default=None,
            doc="JSON file written by `teleopd joysticks --calibrate` (centre and range per axis)",
            nullable=True,
        ),
        "gcs_system_id": Spec(
            "int",
            1,
            255,
            default=255,
            doc="source mavlink: the ground station whose MANUAL_CONTROL counts (MAVLink system "
            "id; QGroundControl's is 255); other senders are dropped and counted",
        ),
        "gcs_component_id": Spec(
            "int",
            0,
            255,
            default=190,
            doc="source mavlink: the ground station's component id (QGroundControl: 190); 0 = any "
            "component of gcs_system_id",
        ),
        "mavlink_stale_s": Spec(
            "float",
            0.02,
            5.0,
            default=0.25,
            doc="source mavlink: the latest MANUAL_CONTROL older than this is stale (counted; the "
            "last value is still flown, buttons read released)",
        ),
        "mavlink_lost_s": Spec(
            "float",
            0.04,
            10.0,
            default=0.5,
            doc="source mavlink: no MANUAL_CONTROL for this long is input loss (hover at once, "
            "offboard stopped after control.input_loss_s); more than mavlink_stale_s",
        ),
        "mavlink_z_range": Spec(
            "choice",
            default="auto",
            doc="source mavlink: the throttle (z) range: zero_to_1000 (centre 500: "
            "QGroundControl's full-range throttle, as PX4 and ArduCopter read it), symmetric "
            "(-1000..1000, centre 0), auto = zero_to_1000",
            choices=("auto", "zero_to_1000", "symmetric"),
        ),
    },
    "log": {
        "enabled": Spec("bool", default=True, doc="write a flight log (one gzip CSV per flight)"),
        "dir": Spec(
            "path", default="flightlogs", doc="directory for flight logs (created 0750; files 0640)"
        ),
        "max_file_mb": Spec(
            "float",
            0.01,
            4096.0,
            default=64.0,
            doc="rotate to a new file of the same flight past this size",
        ),
        "max_files": Spec(
            "int",
            1,
            100000,
            default=50,
            doc="keep at most this many log files; the oldest are deleted",
        ),
        "flush_every_ticks": Spec(
            "int",
            1,
            100000,
            default=50,
            doc="flush a complete gzip block every this many ticks (a SIGKILL loses at most one "
            "block)",
        ),
    },
    "sim": {
        "duration_s": Spec(
            "float", 1.0, 86400.0, default=60.0, doc="length of `teleopd sim` in seconds"
        ),
        "autopilot": Spec(
            "choice", default="px4", doc="flavour of the mock autopilot", choices=AUTOPILOTS
        ),
        # the lab's names (the daemon flies no course): the sim checks them against the
        # registries that own them, sim/pilot.py's profiles and sim/paths.py's courses
        "pilot_profile": Spec(
            "str", default="expert", doc="simulated pilot profile (sim/pilot.py)"
        ),
        "path": Spec(
            "str",
            default="lemniscate",
            doc="reference path the simulated pilot flies (sim/paths.py)",
        ),
        "seed": Spec("int", 0, 2**31 - 1, default=1, doc="seed of the simulated pilot"),
        "takeoff_alt_m": Spec(
            "float", 0.5, 100.0, default=5.0, doc="take-off altitude before offboard is engaged"
        ),
    },
    # ground-station texts (daemon/gcstext.py); they reach QGroundControl / Mission Planner only
    # if the autopilot forwards the companion link (PX4: MAV_<n>_FORWARD=1 on that instance)
    "gcs": {
        "status_text": Spec(
            "bool",
            default=True,
            doc="send the daemon's state changes to the ground station as STATUSTEXT",
        ),
        "min_severity": Spec(
            "choice",
            default="info",
            doc="least severe MAV_SEVERITY that is sent",
            choices=STATUS_TEXT_SEVERITIES,
        ),
        "rate_limit_s": Spec(
            "float",
            0.1,
            600.0,
            default=1.0,
            doc="at most one text per condition (engage, assist, stick, ...) per this many seconds",
        ),
        "raw_fallback_s": Spec(
            "float",
            0.02,
            600.0,
            default=0.5,
            doc="a run of deadline misses (ticks flown raw while assisted) this long is announced",
        ),
    },
}

# Sections owned by other parts; validated by their own config classes.
FOREIGN_SECTIONS = ("engine", "setpoints", "link")
REQUIRED_SECTIONS = ("control", "worker", "joystick", "log", "engine", "setpoints", "link")
OPTIONAL_SECTIONS = ("sim", "gcs")
#: Sections of the lab's that a field config may not have: fault injection is handed to the
#: service as an object by the lab's runners (``lab.faultplan``), never read from a file.
LAB_ONLY_SECTIONS = ("faults",)


@dataclass(frozen=True)
class ControlConfig:
    """Tick rate, deadlines and loss timeouts of the control loop."""

    rate_hz: float
    deadline_ms: float
    stall_ms: float
    input_loss_s: float
    link_loss_s: float
    centre_tolerance: float
    auto_engage: bool
    engage_max_speed_m_s: float
    engage_max_rate_rad_s: float
    engage_settle_s: float
    engage_wait_s: float
    lag_warn_ms: float
    realtime_priority: int

    @property
    def period_s(self) -> float:
        """Tick period in seconds."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class WorkerConfig:
    """Where the inference worker runs and when it is restarted."""

    mode: str
    restart_after_misses: int
    restart_backoff_s: float
    seed: int


@dataclass(frozen=True)
class AxisConfig:
    """Mapping and shaping of one stick axis."""

    axis: int
    invert: bool
    deadzone: float
    expo: float


@dataclass(frozen=True)
class JoystickConfig:
    """Which stick (a USB one or the ground station's), its axes (speed, yaw, climb) and its
    buttons."""

    source: str
    device: int | str
    mapping: str
    speed: AxisConfig
    yaw: AxisConfig
    climb: AxisConfig
    engage_button: int
    assist_button: int
    arm_button: int
    engage_hold_s: float
    arm_hold_s: float
    calibration_file: str | None
    gcs_system_id: int = 255
    gcs_component_id: int = 190
    mavlink_stale_s: float = 0.25
    mavlink_lost_s: float = 0.5
    mavlink_z_range: str = "auto"

    @property
    def axes(self) -> tuple[AxisConfig, AxisConfig, AxisConfig]:
        """The three axes in action order (speed, yaw, climb)."""
        return (self.speed, self.yaw, self.climb)


@dataclass(frozen=True)
class LogConfig:
    """Flight-log location, rotation and flushing."""

    enabled: bool
    dir: str
    max_file_mb: float
    max_files: int
    flush_every_ticks: int


@dataclass(frozen=True)
class SimConfig:
    """What `teleopd sim` flies."""

    duration_s: float
    autopilot: str
    pilot_profile: str
    path: str
    seed: int
    takeoff_alt_m: float


@dataclass(frozen=True)
class GcsConfig:
    """Ground-station STATUSTEXT: on/off, least severity sent, per-condition rate limit."""

    status_text: bool = True
    min_severity: str = "info"
    rate_limit_s: float = 1.0
    raw_fallback_s: float = 0.5


@dataclass(frozen=True)
class DaemonConfig:
    """The whole resolved configuration; the engine, setpoint and link sections are their owners'
    types."""

    control: ControlConfig
    worker: WorkerConfig
    joystick: JoystickConfig
    log: LogConfig
    sim: SimConfig
    engine: Any
    setpoints: Any
    link: Any
    source: str = "<defaults>"
    gcs: GcsConfig = GcsConfig()


_SECTION_TYPES = {
    "control": ControlConfig,
    "worker": WorkerConfig,
    "joystick": JoystickConfig,
    "log": LogConfig,
    "sim": SimConfig,
    "gcs": GcsConfig,
}


def _build(table: Mapping[str, Any], data: Any, path: str, cls: type) -> Any:
    """One section (or axis) of ``table`` from ``data``, every key checked, into ``cls``."""
    if not isinstance(data, Mapping):
        raise bad_value(path, data, f"a mapping of {', '.join(table)}", ConfigError)
    values = {}
    try:
        check_keys(data, table, f"{path}.")
        for name, spec in table.items():
            sub = f"{path}.{name}"
            if isinstance(spec, dict):
                values[name] = _build(spec, data.get(name, {}), sub, AxisConfig)
            else:
                values[name] = spec.check(sub, data[name]) if name in data else spec.default
    except ConfigError:
        raise
    except SpecError as exc:
        raise ConfigError(str(exc)) from None
    return cls(**values)


def _defaults(table: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _defaults(v) if isinstance(v, dict) else v.default for k, v in table.items()}


def _foreign(section: str, data: Any) -> Any:
    """Validate one foreign section with its owner's class; errors are re-raised with the key
    path."""
    if not isinstance(data, Mapping):
        raise bad_value(section, data, "a mapping", ConfigError)
    try:
        if section == "engine":
            from intent.config import EngineConfig

            return EngineConfig.from_mapping(dict(data))
        if section == "setpoints":
            from vehicle.setpoints import SetpointConfig

            return _from_mapping(SetpointConfig, dict(data))
        from vehicle.link import LinkConfig

        return _from_mapping(LinkConfig, dict(data))
    except ConfigError:
        raise
    except SpecError as exc:  # the owner's table names the key path already
        raise ConfigError(str(exc)) from None
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{section}: {exc}") from None


def _from_mapping(cls: type, data: dict[str, Any]) -> Any:
    """``cls.from_mapping(data)``: the owner's table checks every key and value."""
    return cls.from_mapping(data)


def config_from_mapping(data: Any, source: str = "<mapping>") -> DaemonConfig:
    """Validate a whole config mapping (as read from YAML) into a DaemonConfig, or raise
    ConfigError."""
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"config {source}: the top level must be a mapping of sections "
            f"({', '.join(REQUIRED_SECTIONS + OPTIONAL_SECTIONS)}), got {type(data).__name__}"
        )
    lab_only = [str(k) for k in data if k in LAB_ONLY_SECTIONS]
    if lab_only:
        raise ConfigError(
            f"config key {lab_only[0]}: a lab-only hook (fault injection is handed to the service "
            "by the lab's runners), not allowed in a config for teleopd run; remove the section"
        )
    allowed = REQUIRED_SECTIONS + OPTIONAL_SECTIONS
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ConfigError(
            f"{unknown[0]}: unknown section; allowed sections are {', '.join(allowed)}"
        )
    missing = [s for s in REQUIRED_SECTIONS if s not in data]
    if missing:
        raise ConfigError(
            f"{missing[0]}: required section is missing; required sections are "
            f"{', '.join(REQUIRED_SECTIONS)}"
        )
    values: dict[str, Any] = {}
    for section, cls in _SECTION_TYPES.items():
        raw = data.get(section, {})
        values[section] = _build(
            TABLE[section],
            {} if raw is None and section in OPTIONAL_SECTIONS else raw,
            section,
            cls,
        )
    control = values["control"]
    if control.deadline_ms >= 1000.0 * control.period_s:
        raise bad_value(
            "control.deadline_ms",
            control.deadline_ms,
            f"less than one tick period ({1000.0 * control.period_s:g} ms at "
            f"control.rate_hz={control.rate_hz:g})",
            ConfigError,
        )
    if control.stall_ms <= 1000.0 * control.period_s:
        raise bad_value(
            "control.stall_ms",
            control.stall_ms,
            f"more than one tick period ({1000.0 * control.period_s:g} ms)",
            ConfigError,
        )
    stick = values["joystick"]
    if stick.mavlink_lost_s <= stick.mavlink_stale_s:
        raise bad_value(
            "joystick.mavlink_lost_s",
            stick.mavlink_lost_s,
            f"more than joystick.mavlink_stale_s ({stick.mavlink_stale_s:g} s)",
            ConfigError,
        )
    for section in FOREIGN_SECTIONS:
        raw = data[section]
        raw = {} if raw is None else raw
        if section == "engine" and isinstance(raw, Mapping):
            if "rate_hz" in raw and raw["rate_hz"] != control.rate_hz:
                raise bad_value(
                    "engine.rate_hz",
                    raw["rate_hz"],
                    f"the control rate control.rate_hz={control.rate_hz:g} (or leave it out)",
                    ConfigError,
                )
            raw = {**raw, "rate_hz": control.rate_hz}
        values[section] = _foreign(section, raw)
    return DaemonConfig(**values, source=source)


def load_config(path: str | Path) -> DaemonConfig:
    """Read and validate one YAML file; any problem (I/O, YAML, types, ranges) raises
    ConfigError."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"config file {path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(
            f"config file {path}: is not UTF-8 text (expected a YAML mapping)"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"config file {path}: is not valid YAML{where}") from None
    if data is None:
        raise ConfigError(
            f"config file {path}: is empty; expected a mapping with sections "
            f"{', '.join(REQUIRED_SECTIONS)}"
        )
    return config_from_mapping(data, source=str(path))


def default_mapping() -> dict[str, Any]:
    """The daemon-owned sections at their table defaults (a plain dict, as YAML would give it)."""
    return {section: _defaults(TABLE[section]) for section in TABLE}


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if hasattr(value, "item"):
        return value.item()
    return value


def resolved_mapping(cfg: DaemonConfig) -> dict[str, Any]:
    """The fully resolved config as plain data (what `check-config` prints)."""
    out = {name: _plain(getattr(cfg, name)) for name in REQUIRED_SECTIONS + OPTIONAL_SECTIONS}
    return out


def build_section(section: str, data: Mapping[str, Any] | None = None) -> Any:
    """Validate one daemon-owned section on its own (defaults for absent keys)."""
    if section not in _SECTION_TYPES:
        raise ConfigError(
            f"{section}: not a daemon section; allowed sections are {', '.join(_SECTION_TYPES)}"
        )
    return _build(TABLE[section], data or {}, section, _SECTION_TYPES[section])


def _foreign_docs() -> dict[str, dict[str, tuple[Any, str]]]:
    """Defaults and allowed values of the engine, setpoints and link sections, from their owners'
    tables."""
    from intent.config import ENGINE_SPECS, EngineConfig
    from vehicle import link as link_module
    from vehicle import setpoints as sp_module

    out: dict[str, dict[str, tuple[Any, str]]] = {"engine": {}, "setpoints": {}, "link": {}}
    for f in dataclasses.fields(EngineConfig):
        spec = ENGINE_SPECS[f.name]
        out["engine"][f.name] = (f.default, f"{spec.doc}; {spec.describe()}")
    for f in dataclasses.fields(sp_module.SetpointConfig):
        out["setpoints"][f.name] = (f.default, sp_module._CONFIG_RANGES[f.name].describe())
    for f in dataclasses.fields(link_module.LinkConfig):
        rng = link_module._LINK_RANGES.get(f.name)
        out["link"][f.name] = (f.default, rng.describe() if rng else "MAVSDK connection URL")
    return out


def _yaml_scalar(value: Any) -> str:
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def render_default_yaml() -> str:
    """configs/default.yaml: every key at its default with its meaning and allowed values."""
    lines = [
        "# teleopd configuration: every key, at its default, with what it means and what is "
        "allowed.",
        "# Generated from the tables in daemon/config.py, intent/config.py, vehicle/setpoints.py "
        "and",
        "# vehicle/link.py (tests/daemon/test_config.py checks it stays in sync).",
        "# Sections control, worker, joystick, log, engine, setpoints and link are required in "
        "every",
        "# config file (keys inside a section default as below); sim and gcs are optional.",
        "",
    ]

    def emit(table: Mapping[str, Any], indent: str) -> None:
        for name, spec in table.items():
            if isinstance(spec, dict):
                lines.append(f"{indent}{name}:")
                emit(spec, indent + "  ")
                continue
            lines.append(f"{indent}# {spec.doc}; {spec.describe()}")
            lines.append(f"{indent}{name}: {_yaml_scalar(spec.default)}")

    foreign = _foreign_docs()
    order = (
        "control",
        "worker",
        "joystick",
        "log",
        "engine",
        "setpoints",
        "link",
        "sim",
        "gcs",
    )
    for section in order:
        lines.append(f"{section}:")
        if section in TABLE:
            emit(TABLE[section], "  ")
        else:
            for name, (default, doc) in foreign[section].items():
                if section == "engine" and name == "rate_hz":
                    lines.append(
                        "  # rate_hz is taken from control.rate_hz (set it here only to the same "
                        "value)"
                    )
                    continue
                lines.append(f"  # {doc}")
                lines.append(f"  {name}: {_yaml_scalar(default)}")
        lines.append("")
    return "\n".join(lines)
