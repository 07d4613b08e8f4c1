"""RouteMemory: where this pilot went from here, at this heading, on earlier passes.

A model of intent over space: the paper's bases judge a primitive by what the pilot did
next; the memory judges it by where the pilot went next from this place. It is engine
state (``IntentEngine`` owns one when ``memory_enabled``); the vehicle's state comes in as
an argument (``intent.context.VehicleContext``), never a read.

- **Samples.** Every ``memory_spacing_m`` of flown distance the memory stores one sample in
  a ring of ``memory_max_samples``: position [m, NED], heading [rad], time [s, the engine's
  tick clock], the distance flown along the recording [m], its segment (a new one after a
  jump: a trial that restarts at the course's start) and the raw sticks (speed, yaw,
  climb). The newest sample overwrites the oldest once the ring is full, so memory and cost
  are bounded whatever the flight's length.
- **Index.** A uniform grid hash over the ring (cells of ``memory_radius_m``): a lookup
  reads the 3 x 3 cells around the vehicle and at most ``_MAX_CANDIDATES`` of their newest
  samples, so the cost per tick stays flat over an hour.
- **Matches.** The samples within ``memory_radius_m`` (3-D), within
  ``memory_heading_tol_rad`` of the vehicle's heading and older than ``memory_exclude_s``
  (the current pass is never its own memory), whose pass goes on for ``memory_lookahead_m``.
- **Suggestion** (stick units, per dimension). Yaw from the route's shape: the curvature
  each matching pass flew over the ``memory_lookahead_m`` ahead (its heading change over
  that distance), plus, with ``memory_track_m`` > 0, a second-order return to the remembered
  route (heading and lateral offset from each pass, with that distance as the return's
  length), times the vehicle's speed; averaged over the matches, so corners come out smooth
  and no single pass decides. Speed and climb: the raw sticks the passes flew over the same
  window ahead.
- **Confidence** in [0, 1]: how many passes (time clusters of the matches, each faded by
  ``memory_half_life_s``, against ``memory_min_passes``), how consistent they are (the
  spread of their yaw suggestions against ``memory_spread``) and how close (the kernel of
  their distances). None or 0 where nothing matches: a first lap, a place never flown.
- **Agreement.** Per dimension, the forgetting mean (time constant ``memory_agree_tau_s``)
  of how far the stick is from the sticks the passes flew *here*; the memory's weight falls
  linearly to 0 at ``memory_agree``. A pilot who turns off the remembered route loses the
  memory within a fraction of a second; one who flies it the other way or leaves it has no
  matches at all.

Pure numpy, deterministic (no generator draws), no clock; ``state_dict`` is plain data and
the grid is rebuilt from the ring on load.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from intent.config import EngineConfig
from intent.context import VehicleContext

#: most candidate samples one lookup reads from the 3 x 3 cells (the newest of each cell)
_MAX_CANDIDATES = 512
#: below this ground speed the vehicle is hovering: no samples, no suggestion [m/s]
_MIN_SPEED_M_S = 0.1
#: a step between two ticks longer than this many spacings starts a new segment (a jump)
_JUMP_SPACINGS = 10.0
#: a pass's sample is abreast of the vehicle within this many spacings behind it
_ABREAST_SPACINGS = 1.5
#: matches more than this share of ``memory_exclude_s`` apart in time are different passes
_PASS_GAP_SHARE = 0.5


def wrap_rad(angle: np.ndarray | float) -> np.ndarray | float:
    """An angle (or array of them) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Suggestion:
    """One tick's suggestion: per dimension (speed, yaw, climb) the stick the remembered passes
    point to and the memory's weight on it (confidence times agreement, in [0, 1])."""

    stick: tuple[float, float, float]
    weight: tuple[float, float, float]
    confidence: float
    matches: int
    passes: int


class RouteMemory:
    """A bounded spatial memory of earlier passes: feed ``observe`` one context per tick."""

    def __init__(self, cfg: EngineConfig) -> None:
        self.cfg = cfg
        self.capacity = cfg.memory_max_samples
        self.n_ahead = max(1, int(round(cfg.memory_lookahead_m / cfg.memory_spacing_m)))
        self.cell_m = cfg.memory_radius_m
        self.dt_s = 1.0 / cfg.rate_hz
        self.reset()

    def reset(self) -> None:
        """Forget every pass."""
        cap = self.capacity
        self.pos = np.zeros((cap, 3))
        self.heading = np.zeros(cap)
        self.time_s = np.zeros(cap)
        self.arc_m = np.zeros(cap)
        self.segment = np.full(cap, -1, dtype=np.int64)
        self.seq = np.full(cap, -1, dtype=np.int64)
        self.sticks = np.zeros((cap, 3))
        self.n_stored = 0  # samples ever stored (the next one's sequence number)
        self._cells: dict[tuple[int, int], list[int]] = {}
        self._seg = 0
        self._arc = 0.0  # distance flown along the current segment
        self._last_pos: np.ndarray | None = None  # position of the last tick seen
        self._since_m = math.inf  # distance flown since the last stored sample
        self._disagree = np.zeros(3)  # forgetting mean of |stick - remembered stick here|

    @property
    def size(self) -> int:
        """Samples held now (at most ``capacity``)."""
        return min(self.n_stored, self.capacity)

    def _cell(self, north_m: float, east_m: float) -> tuple[int, int]:
        return (math.floor(north_m / self.cell_m), math.floor(east_m / self.cell_m))

    def _store(self, pos: np.ndarray, heading: float, time_s: float, sticks: np.ndarray) -> None:
        slot = self.n_stored % self.capacity
        if self.seq[slot] >= 0:  # the oldest sample leaves its cell
            old = self._cell(self.pos[slot, 0], self.pos[slot, 1])
            members = self._cells[old]
            members.remove(slot)
            if not members:
                del self._cells[old]
        self.pos[slot] = pos
        self.heading[slot] = heading
        self.time_s[slot] = time_s
        self.arc_m[slot] = self._arc
        self.segment[slot] = self._seg
        self.seq[slot] = self.n_stored
        self.sticks[slot] = sticks
        self._cells.setdefault(self._cell(pos[0], pos[1]), []).append(slot)
        self.n_stored += 1

    def observe(
        self, sticks: np.ndarray, context: VehicleContext | None, time_s: float
    ) -> Suggestion | None:
        """Take tick t's raw sticks (3,) and the vehicle's context at t (``time_s`` on the
        engine's clock); return the suggestion for t+1 from the earlier passes, or None where
        there is none (no context, hovering, nothing remembered here). Then remember the tick."""
        if context is None:
            return None
        pos = np.array(context.pos_ned_m, dtype=float)
        speed = context.speed_m_s
        heading = float(context.yaw_rad)
        if self._last_pos is not None:
            step = float(np.linalg.norm(pos - self._last_pos))
            if step > _JUMP_SPACINGS * max(self.cfg.memory_spacing_m, speed * self.dt_s):
                self._seg += 1  # a jump (a new trial from the start): a new recording
                self._arc = 0.0
                self._since_m = math.inf
            else:
                self._arc += step
                self._since_m += step
        self._last_pos = pos
        suggestion = None
        if speed >= _MIN_SPEED_M_S:
            suggestion = self._suggest(pos, heading, speed, np.asarray(sticks, float), time_s)
            if self._since_m >= self.cfg.memory_spacing_m:
                self._store(pos, heading, time_s, np.asarray(sticks, dtype=float))
                self._since_m = 0.0
        if suggestion is None:
            self._disagree[:] = 0.0  # a fresh agreement when the memory comes back
        return suggestion

    def _candidates(self, pos: np.ndarray) -> np.ndarray:
        """Ring slots in the 3 x 3 cells around ``pos`` (the newest of each, capped)."""
        ci, cj = self._cell(pos[0], pos[1])
        per_cell = _MAX_CANDIDATES // 9
        found: list[int] = []
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                members = self._cells.get((ci + di, cj + dj))
                if members:
                    found.extend(members[-per_cell:])
        return np.array(found, dtype=np.int64)

    def _suggest(
        self, pos: np.ndarray, heading: float, speed: float, sticks: np.ndarray, time_s: float
    ) -> Suggestion | None:
        cfg = self.cfg
        slots = self._candidates(pos)
        if slots.size == 0:
            return None
        d = self.pos[slots] - pos
        dist2 = np.einsum("ij,ij->i", d, d)
        dpsi = np.abs(wrap_rad(self.heading[slots] - heading))
        age = time_s - self.time_s[slots]
        ok = (dist2 <= cfg.memory_radius_m**2) & (dpsi <= cfg.memory_heading_tol_rad)
        ok &= age >= cfg.memory_exclude_s
        # of each pass only the sample abreast of the vehicle (just behind it along the pass's
        # own tangent), so a pass counts once and its window ahead starts where the vehicle is
        psi = self.heading[slots]
        along = -(np.cos(psi) * d[:, 0] + np.sin(psi) * d[:, 1])
        ok &= (along >= 0.0) & (along < _ABREAST_SPACINGS * cfg.memory_spacing_m)
        slots = slots[ok]
        if slots.size == 0:
            return None
        ahead = (slots + self.n_ahead) % self.capacity
        cont = (self.seq[ahead] == self.seq[slots] + self.n_ahead) & (
            self.segment[ahead] == self.segment[slots]
        )
        slots, ahead = slots[cont], ahead[cont]
        if slots.size == 0:
            return None
        return self._combine(slots, ahead, pos, heading, speed, sticks, time_s)

    def _combine(
        self,
        slots: np.ndarray,
        ahead: np.ndarray,
        pos: np.ndarray,
        heading: float,
        speed: float,
        sticks: np.ndarray,
        time_s: float,
    ) -> Suggestion:
        """The matches' suggestion, confidence and weight (see the module docstring)."""
        cfg = self.cfg
        r2 = cfg.memory_radius_m**2
        d = pos - self.pos[slots]
        close = np.maximum(0.0, 1.0 - np.einsum("ij,ij->i", d, d) / r2)
        fade = np.exp2(-(time_s - self.time_s[slots]) / cfg.memory_half_life_s)
        w = close * fade + 1e-12
        # the route's shape: the curvature each pass flew over the window ahead
        arc = np.maximum(self.arc_m[ahead] - self.arc_m[slots], 1e-6)
        curv = wrap_rad(self.heading[ahead] - self.heading[slots]) / arc
        if cfg.memory_track_m > 0.0 and cfg.memory_yaw == "shape":
            # return to the pass: heading error and lateral offset (right of it positive)
            # (each pass's tangent carried along its own curvature to the vehicle's abreast point)
            psi = self.heading[slots]
            c, s = np.cos(psi), np.sin(psi)
            along = c * d[:, 0] + s * d[:, 1]
            lateral = c * d[:, 1] - s * d[:, 0] - 0.5 * curv * along * along
            h_err = wrap_rad(psi + curv * along - heading)
            length = cfg.memory_track_m
            curv = curv + 1.6 * h_err / length - lateral / (length * length)
        window = (slots[:, None] + np.arange(self.n_ahead + 1)) % self.capacity
        ahead_sticks = self.sticks[window].mean(axis=1)  # (m, 3)
        if cfg.memory_yaw == "stick":
            yaw = ahead_sticks[:, 1]
        else:
            yaw = np.clip(curv * speed / cfg.yaw_rate_max_rad_s, -1.0, 1.0)
        wsum = float(w.sum())
        yaw_mean = float(w @ yaw) / wsum
        spread = math.sqrt(max(0.0, float(w @ (yaw - yaw_mean) ** 2) / wsum))
        stick = (w @ ahead_sticks) / wsum
        stick[1] = yaw_mean
        here = (w @ self.sticks[slots]) / wsum  # what the passes flew at this place
        # passes: clusters of the matches in time, each counted with its newest sample's fade
        order = np.argsort(self.time_s[slots])
        times = self.time_s[slots][order]
        starts = np.flatnonzero(np.diff(times) > _PASS_GAP_SHARE * cfg.memory_exclude_s) + 1
        bounds = np.concatenate(([0], starts, [times.size]))
        pass_fade = fade[order][bounds[1:] - 1]
        passes = int(bounds.size - 1)
        c_pass = min(1.0, float(pass_fade.sum()) / cfg.memory_min_passes)
        c_cons = 1.0 / (1.0 + (spread / cfg.memory_spread) ** 2)
        c_close = float(close.max())
        confidence = min(1.0, max(0.0, c_pass * c_cons * c_close))
        tau_s = cfg.memory_agree_tau_s
        rate = 1.0 if tau_s == 0.0 else min(1.0, self.dt_s / tau_s)
        self._disagree += rate * (np.abs(sticks - here) - self._disagree)
        agree = np.maximum(0.0, 1.0 - self._disagree / cfg.memory_agree)
        agree = np.minimum(agree, agree[1])  # turning off the route drops every dimension
        weight = confidence * agree
        return Suggestion(
            stick=tuple(float(v) for v in np.clip(stick, -1.0, 1.0)),  # type: ignore[arg-type]
            weight=tuple(float(v) for v in weight),  # type: ignore[arg-type]
            confidence=confidence,
            matches=int(slots.size),
            passes=passes,
        )

    def state_dict(self) -> dict[str, Any]:
        """Plain data from which ``load_state_dict`` continues identically."""
        n = self.size
        return {
            "capacity": self.capacity,
            "n_stored": self.n_stored,
            "pos": self.pos[:n].tolist(),
            "heading": self.heading[:n].tolist(),
            "time_s": self.time_s[:n].tolist(),
            "arc_m": self.arc_m[:n].tolist(),
            "segment": self.segment[:n].tolist(),
            "seq": self.seq[:n].tolist(),
            "sticks": self.sticks[:n].tolist(),
            "seg": self._seg,
            "arc": self._arc,
            "last_pos": None if self._last_pos is None else self._last_pos.tolist(),
            "since_m": self._since_m,
            "disagree": self._disagree.tolist(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore ``state_dict`` output (the grid is rebuilt); ValueError for another cap."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"route memory state holds capacity {state['capacity']!r}: expected "
                f"{self.capacity} (engine.memory_max_samples)"
            )
        self.reset()
        n = len(state["seq"])
        self.pos[:n] = np.array(state["pos"], dtype=float).reshape(n, 3)
        self.heading[:n] = state["heading"]
        self.time_s[:n] = state["time_s"]
        self.arc_m[:n] = state["arc_m"]
        self.segment[:n] = state["segment"]
        self.seq[:n] = state["seq"]
        self.sticks[:n] = np.array(state["sticks"], dtype=float).reshape(n, 3)
        self.n_stored = int(state["n_stored"])
        # the cells list their slots oldest first, as the ring filled them
        for slot in sorted(range(n), key=lambda s: int(self.seq[s])):
            self._cells.setdefault(self._cell(self.pos[slot, 0], self.pos[slot, 1]), []).append(
                slot
            )
        self._seg = int(state["seg"])
        self._arc = float(state["arc"])
        last = state["last_pos"]
        self._last_pos = None if last is None else np.array(last, dtype=float)
        self._since_m = float(state["since_m"])
        self._disagree = np.array(state["disagree"], dtype=float)
