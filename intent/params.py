"""The engine's parameter tables use the house's one spec type (``spec.Spec``): this module
names it for the modules that import it from here.

Learners and configs validate once, at construction, against such a table; a bad value raises
``spec.SpecError`` (a ``ValueError``) naming the parameter's key path and what is allowed, and
nothing is changed. Hot paths never re-validate.
"""

from __future__ import annotations

from spec import Spec, SpecError, validate

__all__ = ["Spec", "SpecError", "validate"]
