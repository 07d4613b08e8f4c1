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

Then the hold rule (``hold_ticks`` > 0): a still stick keeps a still selection. When
the stick has stayed within ``hold_tolerance`` over the last ``hold_ticks`` ticks and
now, and the previous selection is within ``hold_band`` of it, the selection may only
move closer to the stick: a choice no closer than the previous selection is replaced by
it. So the moving belief cannot move the selection around a held stick (it converges
towards the stick and stays), a moved stick is followed at once, and a uniform belief
still gives raw input (the nearest primitive, or at an exact tie its equally near twin).
The worker puts what the rule needs into the prepared set (``PreparedSet.hold``).

Both rules are piecewise constant in the stick, so the worker turns each
available set into a decision table (``decision_table``: sorted breakpoints
and the value chosen between them; for ``posterior`` the upper envelope of
the lines ``log b(c) - k c^2 + 2 k c u``). The control loop then selects by
one bisection per dimension in plain Python, without numpy.

Non-adapted dimensions pick the nearest library level. ``Selector.raw`` is
the fallback without a prepared set: the nearest dense primitive, flagged
``assisted=False``. Raw actions are (3,) arrays in stick units (speed, yaw,
climb); finite values outside [-1, 1] are clipped, NaN/inf raise ValueError.
"""

from __future__ import annotations

import math
from bisect import bisect_left
from dataclasses import dataclass

import numpy as np

from intent.config import EngineConfig
from intent.primitives import PrimitiveLibrary

Table = tuple[tuple[float, ...], tuple[float, ...]]


def decision_table(
    values: np.ndarray, log_belief: np.ndarray, selector: str, sigma_sel: float
) -> Table:
    """Breakpoints and choices: for stick ``u`` the rule picks ``chosen[bisect_left(breaks, u)]``.

    ``values`` must be sorted ascending. At a breakpoint the lower value wins,
    as an argmax/argmin over ``values`` would pick it.
    """
    v = [float(x) for x in values]
    if selector == "nearest":
        return tuple((v[i] + v[i + 1]) * 0.5 for i in range(len(v) - 1)), tuple(v)
    k = 0.5 / (sigma_sel * sigma_sel)
    a = (np.asarray(log_belief, dtype=float) - k * np.asarray(values) ** 2).tolist()
    b = [2.0 * k * x for x in v]
    hull: list[int] = []  # upper envelope of the lines a_j + b_j u, slopes ascending
    for j in range(len(v)):
        if hull and b[hull[-1]] == b[j]:
            if a[j] <= a[hull[-1]]:
                continue
            hull.pop()
        while len(hull) >= 2:
            i1, i2 = hull[-2], hull[-1]
            # i2 never wins if line j overtakes i1 no later than i2 does
            if (a[i1] - a[j]) * (b[i2] - b[i1]) <= (a[i1] - a[i2]) * (b[j] - b[i1]):
                hull.pop()
            else:
                break
        hull.append(j)
    pairs = zip(hull[:-1], hull[1:], strict=True)
    breaks = tuple((a[h1] - a[h2]) / (b[h2] - b[h1]) for h1, h2 in pairs)
    return breaks, tuple(v[h] for h in hull)


@dataclass(frozen=True, eq=False)
class PreparedSet:
    """The available set of one tick: per adapted dimension, stick values and log-belief.

    Small and picklable (a few hundred floats), so a worker process can hand it to the control
    loop. ``build`` also stores the decision tables of a selector rule (``rule`` = (selector,
    sigma_sel)); a ``Selector`` with another rule derives its own tables instead.
    """

    tick: int
    dims: tuple[int, ...]
    values: tuple[np.ndarray, ...]
    log_belief: tuple[np.ndarray, ...]
    rule: tuple[str, float] | None = None
    tables: tuple[Table, ...] | None = None
    #: per adapted dimension (previous selection, lowest and highest stick of the last
    #: ``hold_ticks`` ticks), or None: no hold (cold start, hold off, or history too short)
    hold: tuple[tuple[float, float, float], ...] | None = None

    @classmethod
    def build(
        cls,
        tick: int,
        dims: tuple[int, ...],
        values: tuple[np.ndarray, ...],
        log_belief: tuple[np.ndarray, ...],
        selector: str,
        sigma_sel: float,
        hold: tuple[tuple[float, float, float], ...] | None = None,
    ) -> PreparedSet:
        """A prepared set with the decision tables of ``selector`` already computed."""
        tables = tuple(
            decision_table(v, lb, selector, sigma_sel)
            for v, lb in zip(values, log_belief, strict=True)
        )
        return cls(tick, dims, values, log_belief, (selector, float(sigma_sel)), tables, hold)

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
            and self.hold == other.hold
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class Selection:
    """The selected primitive: ``stick`` (3,) stick units, ``action`` (3,) (m/s, rad/s, climb).

    ``assisted`` is False for the raw fallback; ``authority`` is True when the
    full-authority rule decided some adapted dimension; ``prepared_tick`` is
    the tick of the available set used (-1 for the raw fallback); ``held`` is
    True when the hold rule kept the previous selection on some adapted dimension.
    """

    stick: np.ndarray
    action: np.ndarray
    assisted: bool
    authority: bool
    prepared_tick: int
    held: bool = False

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Selection):
            return NotImplemented
        return (
            np.array_equal(self.stick, other.stick)
            and np.array_equal(self.action, other.action)
            and (self.assisted, self.authority, self.prepared_tick, self.held)
            == (other.assisted, other.authority, other.prepared_tick, other.held)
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
        self._hold = config.hold_ticks > 0
        self._hold_tol = config.hold_tolerance
        self._hold_band = config.hold_band
        self._rule = (config.selector, float(config.sigma_sel))
        self._cached: PreparedSet | None = None
        self._cached_tables: tuple[Table, ...] = ()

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

    def _tables(self, prepared: PreparedSet) -> tuple[Table, ...]:
        if prepared.tables is not None and prepared.rule == self._rule:
            return prepared.tables
        if prepared is not self._cached:  # built without tables, or for another rule
            self._cached_tables = tuple(
                decision_table(v, lb, *self._rule)
                for v, lb in zip(prepared.values, prepared.log_belief, strict=True)
            )
            self._cached = prepared
        return self._cached_tables

    def select(self, prepared: PreparedSet, raw_action: np.ndarray) -> Selection:
        """The primitive for ``raw_action`` from the available set ``prepared``."""
        if prepared.dims != self._adapted:
            raise ValueError(
                f"prepared set adapts dimensions {prepared.dims}, this selector {self._adapted}"
            )
        u = _checked_floats(raw_action)
        out = self._nearest_levels(u)
        ruled = held = False
        tables = self._tables(prepared)
        hold = prepared.hold if self._hold else None
        for i, d in enumerate(self._adapted):
            ud = u[d]
            forced = self.authority_value(d, ud)
            if forced is not None:
                out[d] = forced
                ruled = True
                continue
            breaks, chosen = tables[i]
            value = chosen[bisect_left(breaks, ud)]
            if hold is not None and value != hold[i][0] and self._held(hold[i], ud, value):
                value = hold[i][0]
                held = True
            out[d] = value
        scale = self._scale
        phys = [out[0] * scale[0], out[1] * scale[1], out[2] * scale[2]]
        return Selection(np.array(out), np.array(phys), True, ruled, prepared.tick, held)

    def _held(self, hold: tuple[float, float, float], u: float, value: float) -> bool:
        """Whether the hold rule keeps ``hold``'s previous selection instead of ``value``."""
        prev, lo, hi = hold
        gap = abs(prev - u)
        return (
            max(hi, u) - min(lo, u) <= self._hold_tol
            and gap <= self._hold_band
            and abs(value - u) >= gap
        )

    def raw(self, raw_action: np.ndarray) -> Selection:
        """The raw fallback: the nearest dense primitive on every dimension, ``assisted=False``."""
        out = self._nearest_levels(_checked_floats(raw_action))
        scale = self._scale
        phys = [out[0] * scale[0], out[1] * scale[1], out[2] * scale[2]]
        return Selection(np.array(out), np.array(phys), False, False, -1)
