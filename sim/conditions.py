"""Named experimental conditions: what stands between the pilot's stick and the selected primitive.

A condition is a config name. Three kinds:

- ``raw``: no adaptation; the stick's nearest dense primitive (``Selector.raw``).
- ``filter``: a baseline filter of ``intent.filters`` on the adapted dimensions
  (yaw rate by default), then the nearest dense primitive, so every condition
  shares the engine's stick grid and units.
- ``engine``: the daemon's own ``IntentEngine`` with ``EngineConfig`` overrides
  (``select`` then ``observe_and_prepare`` every tick, as the daemon runs them;
  here the prepared set is never late).

Built in (``BUILTIN_CONDITIONS``): ``raw``, ``lpf`` (paper, weight 0.9),
``one_euro`` (min cut-off 1 Hz, beta 0.5), ``alpha_beta`` (alpha 0.2, beta 0.01),
``px4_shaping`` (expo 0.6, 0.08 s filter), ``adaptive`` (engine defaults),
``adaptive_literal`` (the paper's literal reading: ``selector=nearest``, ``label_delay=1``,
``bases=squared``, no hold rule), ``prior_only`` (``beta=0``), and, named only on request,
``adaptive_yaw`` (``adapt=yaw``: beside ``adaptive`` under ``engine.adapt: all``). Filters act
on every adapted dimension (``engine.adapt: all``: speed, yaw rate and climb). Users add
their own in YAML::

    conditions:
      lpf_half: {filter: lpf, weight: 0.5}
      adaptive_wide_prior: {engine: {prior_std: 0.04}}

``Condition.start(engine_config, seed)`` returns a fresh per-trial
``ConditionStepper`` whose ``step(raw_stick) -> (Selection, TickRecord | None)``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from intent.config import EngineConfig
from intent.context import VehicleContext
from intent.filters import FILTER_DEFAULTS, FILTER_PARAMS, make_filter
from intent.params import validate
from intent.selector import Selection, Selector

KINDS = ("raw", "filter", "engine")


@dataclass(frozen=True)
class Condition:
    """One named condition: its kind and parameters (filter params or engine overrides)."""

    name: str
    kind: str
    filter_kind: str = ""
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"conditions.{self.name}: kind={self.kind!r} is not one of {KINDS}")
        if self.kind == "filter":
            if self.filter_kind not in FILTER_PARAMS:
                allowed = ", ".join(FILTER_PARAMS)
                raise ValueError(
                    f"conditions.{self.name}.filter={self.filter_kind!r} is not allowed: "
                    f"expected one of {allowed}"
                )
            merged = {**FILTER_DEFAULTS[self.filter_kind], **dict(self.params)}
            checked = validate(FILTER_PARAMS[self.filter_kind], merged, f"conditions.{self.name}.")
            object.__setattr__(self, "params", checked)
        elif self.kind == "engine":
            # validated against the engine's own table now, so a typo fails before any run
            EngineConfig.from_mapping(dict(self.params))
            object.__setattr__(self, "params", dict(self.params))

    def engine_config(self, base: EngineConfig) -> EngineConfig:
        """The engine config this condition runs with (the base with its overrides)."""
        if self.kind != "engine":
            return base
        return dataclasses.replace(base, **self.params)

    def describe(self) -> str:
        """Short human-readable label, e.g. ``lpf(weight=0.9)``."""
        if self.kind == "raw":
            return "raw"
        inner = ", ".join(f"{k}={v}" for k, v in self.params.items())
        head = self.filter_kind if self.kind == "filter" else "engine"
        return f"{head}({inner})"

    def start(self, base: EngineConfig, seed: int) -> ConditionStepper:
        """A fresh per-trial stepper (new filter state or a new engine seeded with ``seed``)."""
        return ConditionStepper(self, base, seed)


class ConditionStepper:
    """Per-trial state of a condition: raw stick in, selection (and the engine's record) out."""

    def __init__(self, condition: Condition, base: EngineConfig, seed: int) -> None:
        self.condition = condition
        self.config = condition.engine_config(base)
        self.selector = Selector(self.config)
        self.engine = None
        self.filter = None
        self._dims = list(self.config.adapted_dims)
        if condition.kind == "engine":
            from intent.engine import IntentEngine  # the daemon's engine, exactly

            self.engine = IntentEngine(self.config, seed)
        elif condition.kind == "filter":
            self.filter = make_filter(
                condition.filter_kind, 1.0 / self.config.rate_hz, **condition.params
            )

    def step(
        self, raw_stick: np.ndarray, context: VehicleContext | None = None
    ) -> tuple[Selection, Any]:
        """One tick: the selected primitive for ``raw_stick`` and the engine's record (or None).

        ``context`` (the vehicle's state at the tick) goes to the engine; filters ignore it."""
        if self.engine is not None:
            selection = self.engine.select(raw_stick)
            record = self.engine.observe_and_prepare(raw_stick, selection, context)
            return selection, record
        if self.filter is not None:
            shaped = np.array(raw_stick, dtype=float)
            shaped[self._dims] = self.filter(shaped[self._dims])
            return self.selector.raw(shaped), None
        return self.selector.raw(raw_stick), None


BUILTIN_CONDITIONS: dict[str, Condition] = {
    "raw": Condition("raw", "raw"),
    "lpf": Condition("lpf", "filter", "lpf", {"weight": 0.9}),
    "one_euro": Condition("one_euro", "filter", "one_euro", {"min_cutoff_hz": 1.0, "beta": 0.5}),
    "alpha_beta": Condition("alpha_beta", "filter", "alpha_beta", {"alpha": 0.2, "beta": 0.01}),
    "px4_shaping": Condition("px4_shaping", "filter", "px4_shaping", {"expo": 0.6, "tau_s": 0.08}),
    "adaptive": Condition("adaptive", "engine"),
    "adaptive_literal": Condition(
        "adaptive_literal",
        "engine",
        params={
            "belief_model": "reward",
            "selector": "nearest",
            "label_delay": 1,
            "bases": "squared",
            "hold_ticks": 0,
        },
    ),
    # the reward-likelihood belief of the paper's Eq. 2 with the previous defaults
    "adaptive_reward": Condition("adaptive_reward", "engine", params={"belief_model": "reward"}),
    "prior_only": Condition("prior_only", "engine", params={"beta": 0.0}),
    # the same engine adapting yaw only, flown beside ``adaptive`` under ``engine.adapt: all``
    # three axes: what the extra axes' adaptation changes, on the same raw baseline
    "adaptive_yaw": Condition("adaptive_yaw", "engine", params={"adapt": "yaw"}),
}
#: the conditions flown when none are named (``adaptive_yaw`` only when asked for)
DEFAULT_ORDER = tuple(n for n in BUILTIN_CONDITIONS if n != "adaptive_yaw")


def sweep_conditions(grid: Mapping[str, tuple[float, ...]]) -> dict[str, list[Condition]]:
    """The filter settings of a sweep grid (keys ``lpf_weight``, ``one_euro_min_cutoff_hz`` x
    ``one_euro_beta``, ``alpha_beta_alpha`` x ``alpha_beta_beta``) as conditions per family."""
    lpf = [Condition(f"lpf_w{w:g}", "filter", "lpf", {"weight": w}) for w in grid["lpf_weight"]]
    euro = [
        Condition(f"one_euro_f{f:g}_b{b:g}", "filter", "one_euro", {"min_cutoff_hz": f, "beta": b})
        for f in grid["one_euro_min_cutoff_hz"]
        for b in grid["one_euro_beta"]
    ]
    alpha_beta = [
        Condition(f"alpha_beta_a{a:g}_b{b:g}", "filter", "alpha_beta", {"alpha": a, "beta": b})
        for a in grid["alpha_beta_alpha"]
        for b in grid["alpha_beta_beta"]
    ]
    return {"lpf": lpf, "one_euro": euro, "alpha_beta": alpha_beta}


def condition_from_mapping(name: str, spec: Mapping[str, Any]) -> Condition:
    """Parse one YAML condition: ``{filter: KIND, ...}``, ``{engine: {...}}`` or ``{raw: true}``."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"conditions.{name} must be a mapping, got {spec!r}")
    spec = dict(spec)
    if "filter" in spec:
        kind = spec.pop("filter")
        return Condition(name, "filter", str(kind), spec)
    if "engine" in spec:
        overrides = spec.pop("engine") or {}
        if spec:
            raise ValueError(f"unknown key conditions.{name}.{sorted(spec)[0]}: allowed is engine")
        if not isinstance(overrides, Mapping):
            raise ValueError(f"conditions.{name}.engine must be a mapping of engine keys")
        return Condition(name, "engine", params=dict(overrides))
    if spec == {"raw": True}:
        return Condition(name, "raw")
    raise ValueError(
        f"conditions.{name}: expected one of the keys filter (lpf, one_euro, alpha_beta, "
        "px4_shaping), "
        "engine (a mapping of engine keys) or raw: true"
    )


def resolve_conditions(
    names: list[str] | tuple[str, ...], extra: Mapping[str, Any] | None = None
) -> list[Condition]:
    """The named conditions, built-ins first overridden/extended by ``extra`` (a YAML mapping)."""
    table = dict(BUILTIN_CONDITIONS)
    for name, spec in (extra or {}).items():
        table[str(name)] = condition_from_mapping(str(name), spec)
    missing = [n for n in names if n not in table]
    if missing:
        raise ValueError(f"condition={missing[0]!r} is not defined: known are {', '.join(table)}")
    return [table[n] for n in names]
