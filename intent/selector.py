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


def checked_raw(raw_action: np.ndarray) -> np.ndarray:
    """The raw action as a fresh (3,) array clipped to [-1, 1]; ValueError if not finite."""
    u = np.array(raw_action, dtype=float)
    if u.shape != (3,):
        raise ValueError(
            f"raw_action has shape {u.shape}: expected (3,) = (speed, yaw, climb) in stick units"
        )
    if not np.isfinite(u).all():
        raise ValueError(
            f"raw_action={u.tolist()!r} is not allowed: expected finite values in [-1, 1]"
        )
    np.clip(u, -1.0, 1.0, out=u)
    return u


class Selector:
    """Model-free selection over a ``PreparedSet``, full-authority rule first."""

    def __init__(self, config: EngineConfig) -> None:
        self.config = config
        self.library = PrimitiveLibrary.from_config(config)
        self._adapted = config.adapted_dims
        self._nearest = config.selector == "nearest"
        self._inv_two_var = 0.5 / (config.sigma_sel * config.sigma_sel)
        self._full = tuple(1.0 - self.library.half_step(d) for d in range(3))
        self._half = tuple(self.library.half_step(d) for d in range(3))

    def authority_value(self, dim: int, u: float) -> float | None:
        """What the full-authority rule imposes on dimension ``dim`` at stick ``u``, or None."""
        a = abs(u)
        if a >= self._full[dim]:
            return math.copysign(1.0, u)
        if a < self._half[dim] or a <= self.config.centre_band:
            return 0.0
        return None

    def select(self, prepared: PreparedSet, raw_action: np.ndarray) -> Selection:
        """The primitive for ``raw_action`` from the available set ``prepared``."""
        if prepared.dims != self._adapted:
            raise ValueError(
                f"prepared set adapts dimensions {prepared.dims}, this selector {self._adapted}"
            )
        u = checked_raw(raw_action)
        out = self.library.nearest(u)
        ruled = False
        for i, d in enumerate(self._adapted):
            ud = float(u[d])
            forced = self.authority_value(d, ud)
            if forced is not None:
                out[d] = forced
                ruled = True
                continue
            values = prepared.values[i]
            if self._nearest:
                j = int(np.argmin(np.abs(values - ud)))
            else:
                diff = values - ud
                j = int(np.argmax(prepared.log_belief[i] - diff * diff * self._inv_two_var))
            out[d] = values[j]
        return Selection(out, self.library.to_physical(out), True, ruled, prepared.tick)

    def raw(self, raw_action: np.ndarray) -> Selection:
        """The raw fallback: the nearest dense primitive on every dimension, ``assisted=False``."""
        u = checked_raw(raw_action)
        out = self.library.nearest(u)
        return Selection(out, self.library.to_physical(out), False, False, -1)
