"""One way to validate: a table of ``Spec`` per config, checked once, one error format.

Every table of the house (the daemon config, the mock's config, a study file, the vehicle's
ranges, the engine, the filters, the courses) states each key's kind, allowed range or choices,
default and meaning as a ``Spec``, and is checked with the functions here. A bad key raises
``SpecError`` (a ``ValueError``) whose message names the dotted key path and what is allowed,
in the same words everywhere::

    control.rate_hz: value 0 is not allowed; expected a finite number in [1, 1000]
    control.warp: unknown key; allowed keys are deadline_ms, rate_hz, ...

Checking returns new values and changes nothing it is given, so a refused input leaves every
object as it was. This module is the lowest room: pure, standard library only, and it imports
nothing of the project, so ``intent/`` and ``vehicle/`` (which never import each other) and
everything above them share it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

#: the kinds a Spec may have (``float``, ``int`` and ``bool`` may be given as the types)
KINDS = ("float", "int", "bool", "str", "path", "choice", "index_or_name")
_TYPE_KINDS = {float: "float", int: "int", bool: "bool", str: "str"}


class SpecError(ValueError):
    """A value or key is not acceptable; the message names the key path and what is allowed."""


def bad_value(
    path: str, value: Any, expected: str, error: type[SpecError] = SpecError
) -> SpecError:
    """The error for ``value`` at ``path``, saying what is ``expected`` instead (as ``error``,
    a SpecError or a subclass of it, e.g. a config loader's own)."""
    return error(f"{path}: value {value!r} is not allowed; expected {expected}")


def unknown_key(path: str, allowed: Iterable[Any], error: type[SpecError] = SpecError) -> SpecError:
    """The error for a key ``path`` that its table does not have; ``allowed`` lists the keys."""
    return error(f"{path}: unknown key; allowed keys are {', '.join(map(str, allowed))}")


def one_of(choices: Iterable[Any]) -> str:
    """The words for a choice among ``choices``, as every error says it."""
    return "one of " + ", ".join(repr(c) for c in choices)


@dataclass(frozen=True)
class Spec:
    """Allowed values of one key: a number in an interval, a bool, a string, a path, one of a
    set of choices, or an index-or-name; with its default and meaning for the tables that
    document themselves (``default`` is not checked: the table's author states it)."""

    kind: Any  # one of KINDS, or float / int / bool / str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    doc: str = ""
    default: Any = None
    nullable: bool = False

    def __post_init__(self) -> None:
        kind = _TYPE_KINDS.get(self.kind, self.kind)
        if kind not in KINDS:
            raise SpecError(f"Spec kind {self.kind!r} is not one of {', '.join(KINDS)}")
        if (kind == "choice") != bool(self.choices):
            raise SpecError("a Spec has choices exactly when its kind is 'choice'")
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "choices", tuple(self.choices))

    def describe(self) -> str:
        """What values are allowed, in the words every error message uses."""
        if self.kind == "choice":
            text = one_of(self.choices)
        elif self.kind == "bool":
            text = "true or false"
        elif self.kind in ("str", "path"):
            text = "a non-empty string"
        elif self.kind == "index_or_name":
            text = "an index (an integer >= 0) or a name"
        else:
            text = "an integer" if self.kind == "int" else "a finite number"
            if self.lo is not None or self.hi is not None:
                left = "(" if self.lo_open else "["
                right = ")" if self.hi_open else "]"
                lo = "-inf" if self.lo is None else f"{self.lo:g}"
                hi = "inf" if self.hi is None else f"{self.hi:g}"
                text += f" in {left}{lo}, {hi}{right}"
        return text + (" or null" if self.nullable else "")

    def check(self, path: str, value: Any) -> Any:
        """Return ``value`` normalised to this spec's kind, or raise SpecError naming ``path``."""
        if value is None and self.nullable:
            return None
        normal = _NORMALISE[self.kind](self, value)
        if normal is _BAD:
            raise bad_value(path, value, self.describe())
        return normal


_BAD = object()


def _choice(spec: Spec, value: Any) -> Any:
    if isinstance(value, bool) and not any(isinstance(c, bool) for c in spec.choices):
        return _BAD
    try:
        return value if value in spec.choices else _BAD
    except TypeError:  # an unhashable or uncomparable value
        return _BAD


def _bool(spec: Spec, value: Any) -> Any:
    return value if isinstance(value, bool) else _BAD


def _string(spec: Spec, value: Any) -> Any:
    if not isinstance(value, str) or not value.strip() or "\x00" in value:
        return _BAD
    return value


def _index_or_name(spec: Spec, value: Any) -> Any:
    if isinstance(value, bool):
        return _BAD
    if isinstance(value, int):
        return value if value >= 0 else _BAD
    if _string(spec, value) is _BAD:
        return _BAD
    return int(value) if value.isdigit() else value


def _number(spec: Spec, value: Any) -> Any:
    if not isinstance(value, bool) and not isinstance(value, int | float):
        value = value.item() if hasattr(value, "item") else value  # a numpy scalar
    if isinstance(value, bool) or not isinstance(value, int | float):
        return _BAD
    if spec.kind == "int":
        if isinstance(value, float) and not value.is_integer():
            return _BAD
        value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            return _BAD
    lo, hi = spec.lo, spec.hi
    if lo is not None and (value < lo or (spec.lo_open and value == lo)):
        return _BAD
    if hi is not None and (value > hi or (spec.hi_open and value == hi)):
        return _BAD
    return value


_NORMALISE = {
    "float": _number,
    "int": _number,
    "bool": _bool,
    "str": _string,
    "path": _string,
    "choice": _choice,
    "index_or_name": _index_or_name,
}


def check_keys(values: Mapping[Any, Any], allowed: Iterable[Any], where: str = "") -> None:
    """Raise SpecError for the first key of ``values`` not in ``allowed`` (sorted by name);
    ``where`` prefixes the key path (e.g. ``"engine."``)."""
    allowed = list(allowed)
    unknown = sorted(str(k) for k in values if k not in allowed)
    if unknown:
        raise unknown_key(f"{where}{unknown[0]}", sorted(map(str, allowed)))


def validate(table: Mapping[str, Spec], values: Mapping[str, Any], where: str = "") -> dict:
    """Check every entry of ``values`` against ``table``; unknown keys are errors too.

    Returns a new dict of the normalised values (``values`` is not changed). ``where``
    prefixes the names in messages (e.g. ``"engine."``) so that a nested table reports the
    full key path.
    """
    check_keys(values, table, where)
    return {name: table[name].check(where + name, value) for name, value in values.items()}


def validate_fields(obj: object, table: Mapping[str, Spec], where: str = "") -> None:
    """Check and normalise the fields of the frozen dataclass ``obj`` named in ``table``.

    Meant for ``__post_init__``: every field is checked before any is normalised, so a
    refused object is never half-changed (and, raising, is never handed out).
    """
    normal = {name: spec.check(where + name, getattr(obj, name)) for name, spec in table.items()}
    for name, value in normal.items():
        object.__setattr__(obj, name, value)
