"""Declarative parameter tables: one place states each parameter's type and allowed range.

Learners and configs validate once, at construction, against such a table; a bad
value raises ``ValueError`` naming the parameter and what is allowed, and nothing
is changed. Hot paths never re-validate.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Spec:
    """Allowed values of one parameter: a numeric interval, a bool, or a set of choices."""

    kind: type | str  # float, int, bool, or "choice"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[Any, ...] = ()
    doc: str = ""

    def describe(self) -> str:
        """Human-readable statement of the allowed values, for error messages."""
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind is bool:
            return "true or false"
        name = "an integer" if self.kind is int else "a finite number"
        if self.lo is None and self.hi is None:
            return name
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{name} in {left}{lo}, {hi}{right}"

    def check(self, name: str, value: Any) -> Any:
        """Return ``value`` normalised to the spec's type, or raise ValueError naming ``name``."""
        bad = ValueError(f"{name}={value!r} is not allowed: expected {self.describe()}")
        if self.kind == "choice":
            if value not in self.choices:
                raise bad
            return value
        if self.kind is bool:
            if isinstance(value, bool):
                return value
            raise bad
        if isinstance(value, bool) or not isinstance(value, int | float):
            # numpy scalars are accepted through their Python value
            if hasattr(value, "item") and not isinstance(value, bool):
                value = value.item()
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise bad
            else:
                raise bad
        if self.kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise bad
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise bad
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise bad
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            raise bad
        return value


def validate(
    table: Mapping[str, Spec], values: Mapping[str, Any], where: str = ""
) -> dict[str, Any]:
    """Check every entry of ``values`` against ``table``; unknown names are errors too.

    ``where`` prefixes the names in messages (e.g. ``"engine."``) so that a nested
    config reports the full key path.
    """
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise ValueError(
            f"unknown parameter {where}{unknown[0]!s}: allowed are " + ", ".join(sorted(table))
        )
    return {name: table[name].check(where + name, value) for name, value in values.items()}
