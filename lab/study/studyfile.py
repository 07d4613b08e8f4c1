"""The study file: a YAML protocol for flying the paper's experiment with a person at the stick.

``TABLE`` is the one statement of every key (type, range or choices, default, meaning), in the
daemon config's ``Key`` form, so a study file is checked exactly like a daemon config: any
problem raises ``daemon.config.ConfigError`` naming the key path, the value and what is allowed,
and the command exits 2 before anything starts. Beyond the table: ``course.params`` go through
``sim.paths.make_path``'s own table, ``conditions`` must name conditions of
``sim.conditions`` (or ones defined under ``custom_conditions``, in that module's YAML form),
and ``daemon.config`` must be a valid daemon config.

Public API: ``load_study(path)``, ``study_from_mapping(data, source)``, ``Study``, ``TABLE``.
configs/study-example.yaml is a commented example.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from daemon.config import ConfigError, Key

RATING_QUESTIONS = ("smooth", "in_control")

TABLE: dict[str, dict[str, Key]] = {
    "study": {
        "name": Key("str", "study", "name of the study (written to every participant's manifest)"),
        "seed": Key(
            "int",
            1,
            "seed of the randomisation (condition order, engine and pilot seeds); with the "
            "participant index it fixes every participant's order",
            0,
            2**31 - 1,
        ),
    },
    "course": {
        "path": Key(
            "choice",
            "lemniscate",
            "the course flown (sim/paths.py); seen from above in the window",
            choices=(
                "lemniscate",
                "circle",
                "rounded_square",
                "slalom",
                "climbing_lemniscate",
                "gate_slalom",
            ),
        ),
        "laps": Key(
            "int", 1, "a trial ends once this many laps are flown (open courses: 1 pass)", 1, 100
        ),
        "time_limit_s": Key(
            "float", 120.0, "... or after this long in offboard, whichever comes first", 1.0, 3600.0
        ),
        "gates": Key(
            "int",
            4,
            "checkpoints drawn across the course, evenly spaced in arc length (the start line is "
            "the first)",
            1,
            50,
        ),
    },
    "trials": {
        "per_condition": Key("int", 10, "counted trials of each condition", 1, 1000),
        "practice": Key(
            "int",
            2,
            "practice trials before the counted ones (not in the report); they cycle through "
            "the participant's condition order",
            0,
            100,
        ),
        "rest_s": Key("float", 10.0, "rest between trials (a countdown in the window)", 0.0, 600.0),
    },
    "order": {
        "counterbalance": Key(
            "choice",
            "latin",
            "latin: the participant index picks a row of a balanced Latin square over the "
            "conditions (the seed maps conditions to its symbols); shuffle: an order drawn from "
            "the seed and the participant index",
            choices=("latin", "shuffle"),
        ),
        "blocking": Key(
            "choice",
            "interleaved",
            "interleaved: rounds of one trial per condition (each round the next Latin row); "
            "blocked: all trials of a condition in a row",
            choices=("interleaved", "blocked"),
        ),
    },
    "ratings": {
        "enabled": Key(
            "bool",
            True,
            "after each trial ask 1-7 'smooth' and 'in control' (stick: yaw to choose, hold "
            "engage to confirm; keyboard: 1-7 or arrows, Enter)",
        ),
    },
    "vehicle": {
        "autopilot": Key(
            "choice", "px4", "flavour of the mock autopilot flown", choices=("px4", "ardupilot")
        ),
        "takeoff_alt_m": Key("float", 2.0, "take-off altitude before a trial", 0.5, 100.0),
    },
    "daemon": {
        "config": Key(
            "path",
            None,
            "the daemon config flown (default: the embedded configs/sim.yaml); its link URL, "
            "log dir and sim section are set by the study",
            nullable=True,
        ),
    },
    "pilot": {
        "profile": Key(
            "choice",
            "expert",
            "the simulated pilot of --pilot sim (sim/pilot.py)",
            choices=("expert", "novice", "fatigued"),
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
    table = TABLE[name]
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"study key {name}: value {data!r} is not allowed; expected a mapping of "
            f"{', '.join((*table, *extra))}"
        )
    unknown = sorted(str(k) for k in data if k not in table and k not in extra)
    if unknown:
        raise ConfigError(
            f"study key {name}.{unknown[0]}: unknown key; allowed keys are "
            f"{', '.join((*table, *extra))}"
        )
    out = {}
    for key, spec in table.items():
        out[key] = _check(spec, f"{name}.{key}", data[key]) if key in data else spec.default
    return out


def _check(spec: Key, path: str, value: Any) -> Any:
    """``Key.check`` with the message saying "study key" (it is a study file, not a config)."""
    try:
        return spec.check(path, value)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("config key ", "study key ", 1)) from None


def _course_params(name: str, data: Any) -> dict[str, float]:
    from sim.paths import make_path

    params = {} if data is None else data
    if not isinstance(params, Mapping):
        raise ConfigError(
            f"study key course.params: value {params!r} is not allowed; expected a mapping of "
            f"the {name} course's parameters"
        )
    try:
        make_path(name, **dict(params))
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"study key course.params: {exc}") from None
    return {str(k): v for k, v in params.items()}


def _conditions(names: Any, custom: Any) -> tuple[tuple[str, ...], dict[str, Any]]:
    from sim.conditions import BUILTIN_CONDITIONS, resolve_conditions

    custom = {} if custom is None else custom
    if not isinstance(custom, Mapping):
        raise ConfigError(
            f"study key custom_conditions: value {custom!r} is not allowed; expected a mapping "
            "of name -> {filter: KIND, ...} | {engine: {...}} | {raw: true}"
        )
    known = [*BUILTIN_CONDITIONS, *(str(k) for k in custom)]
    if names is None:
        names = ["raw", "adaptive", "lpf"]
    if not isinstance(names, list) or len(names) < 1 or not all(isinstance(n, str) for n in names):
        raise ConfigError(
            f"study key conditions: value {names!r} is not allowed; expected a list of one or "
            f"more condition names from {', '.join(known)}"
        )
    if len(set(names)) != len(names):
        raise ConfigError(
            f"study key conditions: value {names!r} is not allowed; each condition once"
        )
    for n in names:
        if n not in known:
            raise ConfigError(
                f"study key conditions: value {n!r} is not allowed; expected one of "
                f"{', '.join(known)}"
            )
    try:
        resolve_conditions(list(names), dict(custom))
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"study key custom_conditions: {exc}") from None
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
    unknown = sorted(str(k) for k in data if k not in allowed)
    if unknown:
        raise ConfigError(
            f"study key {unknown[0]}: unknown key; allowed keys are {', '.join(allowed)}"
        )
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
            raise ConfigError(f"study key daemon.config: {exc}") from None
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
