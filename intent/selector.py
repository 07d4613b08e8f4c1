"""The selector: maps a raw stick action to a primitive of the available set (section 2).

Model-free and cheap, so the daemon runs it on the control loop while the
model updates run in a worker process. Per adapted dimension, an explicit
full-authority rule comes first: a stick within half a grid step of full
deflection selects the extreme, a centred stick (within half a grid step or
``centre_band``) selects zero, whatever the belief. Otherwise:

- ``posterior`` (default): the available value ``c`` maximising
  ``log belief(c) - (u - c)^2 / (2 sigma_sel^2)``; with a uniform belief this
  is exactly the nearest available value;
- ``nearest`` (the paper's literal reading): the nearest available value.

Non-adapted dimensions pick the nearest library level. ``Selector.raw`` is
the fallback without a prepared set: the nearest dense primitive, flagged
``assisted=False``. Raw actions are (3,) arrays in stick units (speed, yaw,
climb); finite values outside [-1, 1] are clipped, NaN/inf raise ValueError.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from intent.config import EngineConfig
from intent.primitives import PrimitiveLibrary


@dataclass(frozen=True, eq=False)
class PreparedSet:
    """The available set of one tick: per adapted dimension, stick values and log-belief.

    Small and picklable (a few hundred floats), so a worker process can hand it to the control loop.
    """

    tick: int
    dims: tuple[int, ...]
    values: tuple[np.ndarray, ...]
    log_belief: tuple[np.ndarray, ...]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PreparedSet):
            return NotImplemented
        return (
            self.tick == other.tick
            and self.dims == other.dims
            and all(np.array_equal(a, b) for a, b in zip(self.values, other.values, strict=True))
            and all(
                np.array_equal(a, b) for a, b in zip(self.log_belief, other.log_belief, strict=True)
            )
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Selection:
    """The selected primitive: ``stick`` (3,) stick units, ``action`` (3,) (m/s, rad/s, climb).

    ``assisted`` is False for the raw fallback; ``authority`` is True when the
    full-authority rule decided some adapted dimension; ``prepared_tick`` is
    the tick of the available set used (-1 for the raw fallback).
    """

    stick: np.ndarray
    action: np.ndarray
    assisted: bool
    authority: bool
    prepared_tick: int

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Selection):
            return NotImplemented
        return (
            np.array_equal(self.stick, other.stick)
            and np.array_equal(self.action, other.action)
            and (self.assisted, self.authority, self.prepared_tick)
            == (other.assisted, other.authority, other.prepared_tick)
        )

    __hash__ = None  # type: ignore[assignment]


_F64 = np.dtype(np.float64)


def _checked_floats(raw_action: np.ndarray) -> list[float]:
    """The three raw stick values as Python floats clipped to [-1, 1]; ValueError if not finite."""
    if type(raw_action) is np.ndarray and raw_action.dtype is _F64 and raw_action.shape == (3,):
        vals = raw_action.tolist()
    else:
        arr = np.asarray(raw_action, dtype=float)
        if arr.shape != (3,):
            raise ValueError(
                f"raw_action has shape {arr.shape}: expected (3,) = (speed, yaw, climb)"
            )
        vals = arr.tolist()
    a, b, c = vals
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise ValueError(f"raw_action={vals!r} is not allowed: expected finite values in [-1, 1]")
    return [min(1.0, max(-1.0, a)), min(1.0, max(-1.0, b)), min(1.0, max(-1.0, c))]


def checked_raw(raw_action: np.ndarray) -> np.ndarray:
    """The raw action as a fresh (3,) array clipped to [-1, 1]; ValueError if not finite."""
    return np.array(_checked_floats(raw_action))


class Selector:
    """Model-free selection over a ``PreparedSet``, full-authority rule first.

    Scalar Python on the hot path: one argmax per adapted dimension over the
    available set, whose score terms are cached per prepared set.
    """

    def __init__(self, config: EngineConfig) -> None:
        self.config = config
        self.library = PrimitiveLibrary.from_config(config)
        self._adapted = config.adapted_dims
        self._nearest = config.selector == "nearest"
        self._inv_two_var = 0.5 / (config.sigma_sel * config.sigma_sel)
        self._full = tuple(1.0 - self.library.half_step(d) for d in range(3))
        self._half = tuple(self.library.half_step(d) for d in range(3))
        self._grid = tuple(g.tolist() for g in self.library.grids)
        self._mid = tuple((len(g) - 1) // 2 for g in self._grid)
        self._scale = self.library.scale.tolist()
        self._band = config.centre_band
        self._cached: PreparedSet | None = None
        self._terms: tuple[tuple[np.ndarray, np.ndarray], ...] = ()

    def authority_value(self, dim: int, u: float) -> float | None:
        """What the full-authority rule imposes on dimension ``dim`` at stick ``u``, or None."""
        a = abs(u)
        if a >= self._full[dim]:
            return math.copysign(1.0, u)
        if a < self._half[dim] or a <= self._band:
            return 0.0
        return None

    def _nearest_levels(self, u: list[float]) -> list[float]:
        out = []
        for d in range(3):
            mid = self._mid[d]
            out.append(self._grid[d][int(round(u[d] * mid)) + mid] if mid else 0.0)
        return out

    def _score_terms(self, prepared: PreparedSet) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        # log b(c) - k (u - c)^2 = [log b(c) - k c^2] + u [2 k c] - k u^2; the last term is common
        if prepared is not self._cached:
            k = self._inv_two_var
            self._terms = tuple(
                (lb - k * v * v, 2.0 * k * v)
                for v, lb in zip(prepared.values, prepared.log_belief, strict=True)
            )
            self._cached = prepared
        return self._terms

    def select(self, prepared: PreparedSet, raw_action: np.ndarray) -> Selection:
        """The primitive for ``raw_action`` from the available set ``prepared``."""
        if prepared.dims != self._adapted:
            raise ValueError(
                f"prepared set adapts dimensions {prepared.dims}, this selector {self._adapted}"
            )
        u = _checked_floats(raw_action)
        out = self._nearest_levels(u)
        ruled = False
        terms = None if self._nearest else self._score_terms(prepared)
        for i, d in enumerate(self._adapted):
            ud = u[d]
            forced = self.authority_value(d, ud)
            if forced is not None:
                out[d] = forced
                ruled = True
                continue
            values = prepared.values[i]
            if terms is None:
                j = int(np.abs(values - ud).argmin())
            else:
                base, slope = terms[i]
                j = int((base + ud * slope).argmax())
            out[d] = float(values[j])
        scale = self._scale
        phys = [out[0] * scale[0], out[1] * scale[1], out[2] * scale[2]]
        return Selection(np.array(out), np.array(phys), True, ruled, prepared.tick)

    def raw(self, raw_action: np.ndarray) -> Selection:
        """The raw fallback: the nearest dense primitive on every dimension, ``assisted=False``."""
        out = self._nearest_levels(_checked_floats(raw_action))
        scale = self._scale
        phys = [out[0] * scale[0], out[1] * scale[1], out[2] * scale[2]]
        return Selection(np.array(out), np.array(phys), False, False, -1)
