"""Forward-arc primitives of the unicycle model and their dense libraries (design section 1).

A primitive is the arc a unicycle drives for ``horizon_s`` under a constant
action (v [m/s], w [rad/s], climb in [-1, 1]); the formulas use sinc forms so
that w = 0 is exact, with no division. ``PrimitiveLibrary`` holds, built once,
the stick-unit grid of every dimension: the dense set of N values over
[-1, 1] for an adapted dimension, the M (speed) or L (climb) library levels
for a non-adapted one. Odd sizes put zero and both extremes on every grid.
Everything is arrays; nothing is an object per primitive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intent.config import EngineConfig


def arc_poses(
    actions: np.ndarray, horizon_s: float, n_poses: int, climb_rate_max_m_s: float = 1.0
) -> np.ndarray:
    """Poses of the forward arcs of ``actions`` (n, 3) physical: (n, P, 4) = x, y, z, psi.

    Poses are at s = T_h * (1..P) / P in the body frame of the arc's start
    (x forward, y to the left for positive yaw rate). Exact at zero yaw rate.
    """
    a = np.atleast_2d(np.asarray(actions, dtype=float))
    s = horizon_s * np.arange(1, n_poses + 1, dtype=float) / n_poses  # (P,)
    v = a[:, 0:1]
    w = a[:, 1:2]
    ws = w * s  # (n, P)
    # sin(ws)/w = s sinc(ws/pi); (1 - cos ws)/w = 2 sin^2(ws/2)/w = (w s^2 / 2) sinc^2(ws / 2pi)
    x = v * s * np.sinc(ws / np.pi)
    y = v * (w * s * s / 2.0) * np.sinc(ws / (2.0 * np.pi)) ** 2
    z = a[:, 2:3] * climb_rate_max_m_s * s
    out = np.empty((a.shape[0], n_poses, 4))
    out[..., 0] = x
    out[..., 1] = y
    out[..., 2] = np.broadcast_to(z, x.shape)
    out[..., 3] = ws
    return out


def symmetric_grid(n: int) -> np.ndarray:
    """``n`` (odd) evenly spaced stick values over [-1, 1], with exact -1, 0 and +1."""
    if n == 1:
        return np.zeros(1)
    half = (n - 1) // 2
    grid = np.arange(-half, half + 1, dtype=float) / half
    return grid


@dataclass(frozen=True, eq=False)
class PrimitiveLibrary:
    """Dense sets and library levels of the three dimensions, stick units, built once."""

    grids: tuple[np.ndarray, np.ndarray, np.ndarray]
    adapted: tuple[bool, bool, bool]
    scale: np.ndarray  # (3,) physical value at full stick

    @classmethod
    def from_config(cls, cfg: EngineConfig) -> PrimitiveLibrary:
        """Dense N-point grids on adapted dimensions, M/L levels elsewhere (yaw always dense)."""
        adapted = tuple(d in cfg.adapted_dims for d in range(3))
        sizes = (
            cfg.n_primitives if adapted[0] else cfg.speed_levels,
            cfg.n_primitives,
            cfg.n_primitives if adapted[2] else cfg.climb_levels,
        )
        grids = tuple(symmetric_grid(n) for n in sizes)
        for g in grids:
            g.setflags(write=False)
        scale = np.asarray(cfg.scale, dtype=float)
        scale.setflags(write=False)
        return cls(grids=grids, adapted=adapted, scale=scale)  # type: ignore[arg-type]

    def half_step(self, dim: int) -> float:
        """Half the spacing of dimension ``dim``'s grid: the stick resolution of that dimension."""
        n = self.grids[dim].size
        return 1.0 if n == 1 else 1.0 / (n - 1)

    def nearest_index(self, dim: int, value: float) -> int:
        """Index of the grid point of ``dim`` nearest to the stick value (clipped to [-1, 1])."""
        n = self.grids[dim].size
        if n == 1:
            return 0
        half = (n - 1) // 2
        v = min(1.0, max(-1.0, float(value)))
        return int(round(v * half)) + half

    def nearest(self, stick: np.ndarray) -> np.ndarray:
        """The grid point nearest to ``stick`` (3,) on every dimension: the raw primitive."""
        return np.array([self.grids[d][self.nearest_index(d, stick[d])] for d in range(3)])

    def to_physical(self, stick: np.ndarray) -> np.ndarray:
        """Stick units -> (v m/s, w rad/s, climb normalised): linear and symmetric."""
        return np.asarray(stick, dtype=float) * self.scale

    def collection(self, cfg: EngineConfig) -> tuple[np.ndarray, np.ndarray]:
        """The MPL collection {Gamma_j}: a yaw-rate library per (speed, climb) level pair.

        Returns ``actions`` (M*L, N, 3) physical and ``poses`` (M*L, N, P, 4),
        for plotting and for geometric bases. The levels are the config's M
        speed and L climb levels even when those dimensions are adapted (their
        dense sets are independent, so their full product is never built).
        """
        speeds = symmetric_grid(cfg.speed_levels)
        climbs = symmetric_grid(cfg.climb_levels)
        yaws = self.grids[1]
        sv, cv = np.meshgrid(speeds, climbs, indexing="ij")
        n_lib = sv.size
        stick = np.empty((n_lib, yaws.size, 3))
        stick[..., 0] = sv.reshape(-1, 1)
        stick[..., 1] = yaws
        stick[..., 2] = cv.reshape(-1, 1)
        actions = stick * self.scale
        poses = arc_poses(
            actions.reshape(-1, 3), cfg.horizon_s, cfg.n_poses, cfg.climb_rate_max_m_s
        )
        return actions, poses.reshape(n_lib, yaws.size, cfg.n_poses, 4)
