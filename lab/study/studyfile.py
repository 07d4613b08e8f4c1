"""The study file: a YAML protocol for flying the paper's experiment with a person at the stick.

``TABLE`` is the one statement of every key (type, range or choices, default, meaning), as
``spec.Spec`` tables like every table of the house, so a study file is checked exactly like a
daemon config: any problem raises ``daemon.config.ConfigError`` naming the key path, the value
and what is allowed (spec's one format), and the command exits 2 before anything starts. The
choices come from their owners: the courses from ``sim.paths``, the pilot profiles from
``sim.pilot``, the autopilots from ``vehicle.flight_modes``. Beyond the table:
``course.params`` go through the course's own table in ``sim.paths``, ``conditions`` must name
conditions of ``sim.conditions`` (or ones defined under ``custom_conditions``, in that
module's YAML form), and ``daemon.config`` must be a valid daemon config.

Public API: ``load_study(path)``, ``study_from_mapping(data, source)``, ``Study``, ``TABLE``.
configs/study-example.yaml is a commented example.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from daemon.config import ConfigError
from sim.paths import PATH_NAMES, PATH_PARAMS
from sim.pilot import PROFILE_NAMES
from spec import Spec, SpecError, bad_value, check_keys, one_of, validate
from vehicle.flight_modes import AUTOPILOTS

RATING_QUESTIONS = ("smooth", "in_control")

TABLE: dict[str, dict[str, Spec]] = {
    "study": {
        "name": Spec(
            "str",
            default="study",
            doc="name of the study (written to every participant's manifest)",
        ),
        "seed": Spec(
            "int",
            0,
            2**31 - 1,
            default=1,
            doc="seed of the randomisation (condition order, engine and pilot seeds); with the "
            "participant index it fixes every participant's order",
        ),
    },
    "course": {
        "path": Spec(
            "choice",
            default="lemniscate",
            doc="the course flown (sim/paths.py); seen from above in the window",
            choices=PATH_NAMES,
        ),
        "laps": Spec(
            "int",
            1,
            100,
            default=1,
            doc="a trial ends once this many laps are flown (open courses: 1 pass)",
        ),
        "time_limit_s": Spec(
            "float",
            1.0,
            3600.0,
            default=120.0,
            doc="... or after this long in offboard, whichever comes first",
        ),
        "gates": Spec(
            "int",
            1,
            50,
            default=4,
            doc="checkpoints drawn across the course, evenly spaced in arc length (the start line "
            "is the first)",
        ),
    },
    "trials": {
        "per_condition": Spec("int", 1, 1000, default=10, doc="counted trials of each condition"),
        "practice": Spec(
            "int",
            0,
            100,
            default=2,
            doc="practice trials before the counted ones (not in the report); they cycle through "
            "the participant's condition order",
        ),
        "rest_s": Spec(
            "float", 0.0, 600.0, default=10.0, doc="rest between trials (a countdown in the window)"
        ),
        "carry_state": Spec(
            "bool",
            default=True,
            doc="one engine per condition through the participant's trials (practice included), "
            "as the paper's model learned across them: each trial of an engine condition "
            "continues the engine its last complete trial ended with (saved in that trial's "
            "folder, so --resume restores it); false: a fresh engine every trial",
        ),
    },
    "order": {
        "counterbalance": Spec(
            "choice",
            default="latin",
            doc="latin: the participant index picks a row of a balanced Latin square over the "
            "conditions (the seed maps conditions to its symbols); shuffle: an order drawn from "
            "the seed and the participant index",
            choices=("latin", "shuffle"),
        ),
        "blocking": Spec(
            "choice",
            default="interleaved",
            doc="interleaved: rounds of one trial per condition (each round the next Latin row); "
            "blocked: all trials of a condition in a row",
            choices=("interleaved", "blocked"),
        ),
    },
    "ratings": {
        "enabled": Spec(
            "bool",
            default=True,
            doc="after each trial ask 1-7 'smooth' and 'in control' (stick: yaw to choose, hold "
            "engage to confirm; keyboard: 1-7 or arrows, Enter)",
        ),
    },
    "vehicle": {
        "autopilot": Spec(
            "choice", default="px4", doc="flavour of the mock autopilot flown", choices=AUTOPILOTS
        ),
        "takeoff_alt_m": Spec(
            "float", 0.5, 100.0, default=2.0, doc="take-off altitude before a trial"
        ),
    },
    "daemon": {
        "config": Spec(
            "path",
            default=None,
            doc="the daemon config flown (default: the embedded configs/sim.yaml); its link URL, "
            "log dir and sim section are set by the study",
            nullable=True,
        ),
    },
    "pilot": {
        "profile": Spec(
            "choice",
            default="expert",
            doc="the simulated pilot of --pilot sim (sim/pilot.py)",
            choices=PROFILE_NAMES,
        ),
    },
}

#: top-level keys that are not table sections
FREE_KEYS = ("conditions", "custom_conditions")
COURSE_PARAMS_KEY = "params"


@dataclass(frozen=True)
class Study:
    """A validated study file."""

    name: str
    seed: int
    course: str
    course_params: dict[str, float]
    laps: int
    time_limit_s: float
    gates: int
    conditions: tuple[str, ...]
    custom_conditions: dict[str, Any]
    per_condition: int
    practice: int
    rest_s: float
    carry_state: bool
    counterbalance: str
    blocking: str
    ratings: bool
    autopilot: str
    takeoff_alt_m: float
    daemon_config: str | None
    pilot_profile: str
    source: str = "<mapping>"

    def path(self) -> Any:
        """The course as a ``sim.paths.Path``."""
        from sim.paths import make_path

        return make_path(self.course, **self.course_params)

    def resolved_conditions(self) -> list[Any]:
        """The study's conditions as ``sim.conditions.Condition`` objects, in file order."""
        from sim.conditions import resolve_conditions

        return resolve_conditions(list(self.conditions), self.custom_conditions)

    @property
    def counted_trials(self) -> int:
        """Trials that count (practice excluded)."""
        return self.per_condition * len(self.conditions)


def _section(name: str, data: Any, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """One section of ``TABLE`` from ``data`` (absent keys take their defaults)."""
    table = TABLE[name]
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise bad_value(name, data, f"a mapping of {', '.join((*table, *extra))}", ConfigError)
    try:
        check_keys(data, (*table, *extra), f"{name}.")
        return {
            key: spec.check(f"{name}.{key}", data[key]) if key in data else spec.default
            for key, spec in table.items()
        }
    except SpecError as exc:
        raise ConfigError(str(exc)) from None


def _course_params(name: str, data: Any) -> dict[str, float]:
    """The course's parameters, checked against its table in ``sim.paths``."""
    params = {} if data is None else data
    if not isinstance(params, Mapping):
        raise bad_value(
            "course.params", params, f"a mapping of the {name} course's parameters", ConfigError
        )
    try:
        validate(PATH_PARAMS[name], dict(params), "course.params.")
    except SpecError as exc:
        raise ConfigError(str(exc)) from None
    return {str(k): v for k, v in params.items()}


def _conditions(names: Any, custom: Any) -> tuple[tuple[str, ...], dict[str, Any]]:
    from sim.conditions import BUILTIN_CONDITIONS, resolve_conditions

    custom = {} if custom is None else custom
    if not isinstance(custom, Mapping):
        raise bad_value(
            "custom_conditions",
            custom,
            "a mapping of name -> {filter: KIND, ...} | {engine: {...}} | {raw: true}",
            ConfigError,
        )
    known = [*BUILTIN_CONDITIONS, *(str(k) for k in custom)]
    if names is None:
        names = ["raw", "adaptive", "lpf"]
    if not isinstance(names, list) or len(names) < 1 or not all(isinstance(n, str) for n in names):
        raise bad_value(
            "conditions", names, f"a list of one or more of {', '.join(known)}", ConfigError
        )
    if len(set(names)) != len(names):
        raise bad_value("conditions", names, "each condition once", ConfigError)
    for n in names:
        if n not in known:
            raise bad_value("conditions", n, one_of(known), ConfigError)
    try:
        resolve_conditions(list(names), dict(custom))
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"custom_conditions: {exc}") from None
    return tuple(names), {str(k): v for k, v in custom.items()}


def study_from_mapping(data: Any, source: str = "<mapping>") -> Study:
    """Validate a whole study mapping (as read from YAML) into a ``Study``, or raise
    ConfigError."""
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"study file {source}: the top level must be a mapping of "
            f"{', '.join((*TABLE, *FREE_KEYS))}, got {type(data).__name__}"
        )
    allowed = (*TABLE, *FREE_KEYS)
    try:
        check_keys(data, allowed)
    except SpecError as exc:
        raise ConfigError(str(exc)) from None
    course_raw = data.get("course") or {}
    values = {
        name: _section(name, data.get(name), (COURSE_PARAMS_KEY,) if name == "course" else ())
        for name in TABLE
    }
    course = values["course"]
    raw_params = course_raw.get(COURSE_PARAMS_KEY) if isinstance(course_raw, Mapping) else None
    params = _course_params(course["path"], raw_params)
    conditions, custom = _conditions(data.get("conditions"), data.get("custom_conditions"))
    config_path = values["daemon"]["config"]
    if config_path is not None:
        from daemon.config import load_config

        resolved = Path(config_path)
        if not resolved.is_absolute() and source not in ("<mapping>",):
            resolved = Path(source).resolve().parent / resolved
        try:
            load_config(resolved)
        except ConfigError as exc:
            raise ConfigError(f"daemon.config: {exc}") from None
        config_path = str(resolved)
    return Study(
        name=values["study"]["name"],
        seed=values["study"]["seed"],
        course=course["path"],
        course_params=params,
        laps=course["laps"],
        time_limit_s=course["time_limit_s"],
        gates=course["gates"],
        conditions=conditions,
        custom_conditions=custom,
        per_condition=values["trials"]["per_condition"],
        practice=values["trials"]["practice"],
        rest_s=values["trials"]["rest_s"],
        carry_state=values["trials"]["carry_state"],
        counterbalance=values["order"]["counterbalance"],
        blocking=values["order"]["blocking"],
        ratings=values["ratings"]["enabled"],
        autopilot=values["vehicle"]["autopilot"],
        takeoff_alt_m=values["vehicle"]["takeoff_alt_m"],
        daemon_config=config_path,
        pilot_profile=values["pilot"]["profile"],
        source=source,
    )


def read_study_text(path: str | Path) -> tuple[str, Any]:
    """The file's text and its parsed YAML; an unreadable file or bad YAML raises ConfigError."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ConfigError(f"study file {path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"study file {path}: is not UTF-8 text (expected YAML)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"study file {path}: is not valid YAML{where}") from None
    if data is None:
        raise ConfigError(f"study file {path}: is empty; expected a mapping of {', '.join(TABLE)}")
    return text, data


def load_study(path: str | Path) -> tuple[Study, str]:
    """Read and validate a study file; returns the study and the file's text (kept as used)."""
    text, data = read_study_text(path)
    return study_from_mapping(data, source=str(path)), text
