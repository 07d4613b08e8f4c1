"""The pure per-tick control step: stick + mode + prepared set + vehicle state -> setpoint and
events.

``control_step`` does selection (assisted over the prepared set, or the raw fallback),
the arc -> setpoint conversion and the final clamp (``vehicle.setpoints.fly_action``,
which the experiment runner flies too); it is plain data in, plain data
out, so tests run it for many steps without any I/O. ``PreparedTracker`` decides,
per tick, which prepared set may be used and whether the tick is a deadline miss:
the answer to the job of tick t-1 must have been on time, else tick t flies raw and
the miss is counted (a first tick after engaging, with no job outstanding, uses the
latest set without counting a miss).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from daemon.statemachine import Mode
from intent.context import VehicleContext
from vehicle.setpoints import (
    LoopMemory,
    RateSetpoint,
    SetpointConfig,
    fly_action,
    hover_setpoint,
    safe_setpoint,
)
from vehicle.state import VehicleState

KIND_PILOT = "pilot"
KIND_HOVER = "hover"
KIND_NONE = "none"


@dataclass(frozen=True)
class TickOutput:
    """What one tick decided: the setpoint to send (or None), the selection and why."""

    kind: str
    setpoint: RateSetpoint | None
    selection: Any
    raw: np.ndarray
    assisted: bool
    fallback: bool
    events: tuple[str, ...] = ()
    #: the setpoint loops' memory for the next tick (integrals reset outside pilot flight,
    #: the hover-thrust estimate kept)
    memory: LoopMemory | None = None


def sanitize_stick(stick: Any) -> tuple[np.ndarray, bool]:
    """The stick as a finite (3,) array in [-1, 1]; non-finite entries become 0 (flagged).

    Scalar Python on the three values (the stick reader hands a tuple of floats): each small
    numpy call costs tens of µs on the loop's cold cache, and one ``np.array`` makes the result.
    """
    values = stick if type(stick) is tuple else np.asarray(stick, dtype=float).reshape(3).tolist()
    if len(values) != 3:
        raise ValueError(f"stick has {len(values)} values: expected 3 (speed, yaw, climb)")
    out = []
    non_finite = False
    for value in values:
        v = float(value)
        if not math.isfinite(v):
            v, non_finite = 0.0, True
        out.append(min(1.0, max(-1.0, v)))
    return np.array(out), non_finite


def control_step(
    mode: Mode,
    stick: Any,
    prepared: Any,
    vehicle: VehicleState,
    selector: Any,
    setpoint_cfg: SetpointConfig,
    memory: LoopMemory | None = None,
    dt_s: float = 0.0,
) -> TickOutput:
    """One tick. ``prepared`` None means raw fallback when assisted; the setpoint is always safe.

    ``memory``/``dt_s``: the previous tick's ``TickOutput.memory`` and the tick period, for the
    setpoint loops' integrals and the online hover-thrust estimate.
    """
    raw, non_finite = sanitize_stick(stick)
    events: tuple[str, ...] = ("nonfinite_stick",) if non_finite else ()
    kept = _estimate_only(memory)
    if mode.hovering:
        sp, ev = safe_setpoint(hover_setpoint(setpoint_cfg, kept), setpoint_cfg)
        return TickOutput(KIND_HOVER, sp, None, raw, False, False, events + ev, kept)
    want_assist = mode.assisted
    fallback = want_assist and prepared is None
    selection = (
        selector.select(prepared, raw)
        if want_assist and prepared is not None
        else selector.raw(raw)
    )
    if not mode.flying_pilot:
        return TickOutput(KIND_NONE, None, selection, raw, False, False, events, kept)
    action = np.asarray(selection.action, dtype=float).tolist()
    result = fly_action(action, vehicle, setpoint_cfg, memory, dt_s)
    return TickOutput(
        KIND_PILOT,
        result.setpoint,
        selection,
        raw,
        bool(selection.assisted),
        fallback,
        events + result.events,
        result.memory,
    )


def _estimate_only(memory: LoopMemory | None) -> LoopMemory:
    """A fresh loop memory that keeps only the hover-thrust estimate of ``memory``."""
    if memory is None:
        return LoopMemory()
    return LoopMemory(hover_thrust=memory.hover_thrust, hover_samples=memory.hover_samples)


class PreparedTracker:
    """Which prepared set this tick may use, and whether the tick is a deadline miss."""

    def __init__(self, deadline_s: float) -> None:
        self.deadline_s = deadline_s
        self.latest: Any = None
        self._on_time: dict[int, Any] = {}
        self.misses = 0

    def offer(self, answer: Any) -> None:
        """Record a worker answer (late answers refresh ``latest`` but never rescue a tick)."""
        prepared = answer.record.prepared
        self.latest = prepared
        if answer.on_time(self.deadline_s):
            self._on_time = {answer.tick: prepared}

    def for_tick(self, tick: int, submitted_previous: bool, worker_busy: bool) -> tuple[Any, bool]:
        """(prepared set or None for raw, deadline miss) for ``tick``."""
        prepared = self._on_time.pop(tick - 1, None)
        self._on_time.clear()
        if prepared is not None:
            return prepared, False
        if submitted_previous or worker_busy:
            self.misses += 1
            return None, True
        return self.latest, False

    def reset(self) -> None:
        """Forget everything (after a worker restart: its engine starts cold)."""
        self.latest = None
        self._on_time.clear()


def prepared_for_tick(
    mode: Mode, tracker: PreparedTracker, tick: int, submitted_previous: bool, worker_busy: bool
) -> tuple[Any, bool]:
    """(prepared set or None, deadline miss) for ``tick``: only an assisted tick asks the
    tracker; a raw tick neither uses a set nor misses one."""
    if not mode.assisted:
        return None, False
    return tracker.for_tick(tick, submitted_previous, worker_busy)


def submit_flown_tick(
    worker: Any, tick: int, mode: Mode, out: TickOutput, state: VehicleState, sent_s: float
) -> bool:
    """Hand the tick the pilot just flew to the worker, with the vehicle's state at it (what
    the engine may learn from); True if the worker took it. A hover or an idle tick is not
    handed over."""
    if not (mode.flying_pilot and out.selection is not None):
        return False
    context = VehicleContext.from_state(state)
    return bool(worker.submit(tick, out.raw, out.selection, sent_s, context))


def finite_or_zero(x: float) -> float:
    """A log-friendly float: non-finite values become 0."""
    return x if math.isfinite(x) else 0.0
