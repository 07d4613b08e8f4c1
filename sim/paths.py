"""Reference paths for the closed-loop experiments, parametrized by arc length.

A ``Path`` is a dense polyline in the horizontal NED plane (x north, y east, m),
resampled evenly in arc length from an analytic curve, with heading (the NED
yaw of the tangent, rad) and signed curvature (``dψ/ds``, 1/m, positive turns
right, i.e. the yaw rate a vehicle at speed v needs is ``v * curvature``).

Shapes (``make_path(name, **params)``):
- ``lemniscate``: the lemniscate of Bernoulli of the paper, ``(x²+y²)² = a²(x²-y²)``,
  length ≈ 5.244 a (a = 0.95 m: about 5 m); the tips have radius a/3.
- ``circle``: radius ``radius_m``.
- ``rounded_square``: side ``side_m`` with corner arcs of ``corner_radius_m``.
- ``slalom``: an open sinusoidal weave of ``n_gates`` half-waves, ``amplitude_m``
  either side over ``length_m``.
- ``random_course``: an open course drawn from ``seed``, smooth and never repeating, whose
  tightest turn has curvature ``curvature_1_m`` exactly: the curvature along the arc is
  white noise smoothed by a Gaussian of ``turn_length_m`` (so turns of about that length,
  left and right at random), scaled to that peak, and eased in from straight over the first
  ``turn_length_m`` (the vehicle starts moving along the start tangent). Where no memory
  of earlier laps can help: the population's check that an engine does no harm.

3-D courses add a height profile ``height_m`` (m above the trial's altitude, up
positive) over the same horizontal arc length ``s`` (the 2-D paths above keep height 0):
- ``climbing_lemniscate``: the lemniscate with a height sine, ``climb_amplitude_m`` x
  ``sin(2π climb_waves s / L)`` (one wave: the north lobe above, the south lobe below, the
  crossing level).
- ``gate_slalom``: the slalom whose gates (the weave's extremes) sit at different heights,
  ``gate_height_m (-1)^k (1 - k / n_gates)`` for gate k (up, down, less up, ...), joined
  by half-cosine ramps in the north coordinate (level at each gate), level at both ends.

Pure numpy, immutable after construction.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from intent.params import Spec, validate

_SAMPLE_SPACING_M = 0.0025


@dataclass(frozen=True, eq=False)
class Path:
    """An arc-length parametrized polyline with heading and curvature per sample."""

    name: str
    points_m: np.ndarray  # (n, 2) NE positions, evenly spaced in arc length
    s_m: np.ndarray  # (n,) arc length at each point
    heading_rad: np.ndarray  # (n,) tangent yaw, unwrapped
    curvature_1_m: np.ndarray  # (n,) signed curvature
    closed: bool
    height_m: np.ndarray | None = None  # (n,) height above the start level, up positive

    def __post_init__(self) -> None:
        if self.height_m is None:
            height = np.zeros(self.s_m.shape)
            height.setflags(write=False)
            object.__setattr__(self, "height_m", height)
        slope = np.gradient(self.height_m, self.s_m) if self.s_m.size > 1 else self.height_m
        slope.setflags(write=False)
        object.__setattr__(self, "climb_slope", slope)

    @property
    def is_3d(self) -> bool:
        """Whether the path has a height profile (a 2-D path keeps height 0 everywhere)."""
        return bool(np.any(self.height_m != 0.0))

    @property
    def max_abs_climb_slope(self) -> float:
        """The steepest climb or descent on the path (m of height per m flown horizontally)."""
        return float(np.max(np.abs(self.climb_slope)))

    @property
    def length_m(self) -> float:
        """Total arc length (one lap for a closed path)."""
        return float(self.s_m[-1])

    @property
    def max_abs_curvature_1_m(self) -> float:
        """The tightest turn on the path (1/m)."""
        return float(np.max(np.abs(self.curvature_1_m)))

    def _index(self, s_m: float | np.ndarray) -> np.ndarray:
        s = np.asarray(s_m, dtype=float)
        if self.closed:
            s = np.mod(s, self.length_m)
        else:
            s = np.clip(s, 0.0, self.length_m)
        return np.clip(np.rint(s / self.s_m[1]).astype(int), 0, self.s_m.size - 1)

    def point_at(self, s_m: float | np.ndarray) -> np.ndarray:
        """Position (2,) or (n, 2) at arc length ``s_m`` (wrapped on closed paths)."""
        return self.points_m[self._index(s_m)]

    def heading_at(self, s_m: float | np.ndarray) -> np.ndarray | float:
        """Tangent yaw (rad, wrapped to [-π, π)) at arc length ``s_m``."""
        h = self.heading_rad[self._index(s_m)]
        return (h + math.pi) % (2.0 * math.pi) - math.pi

    def curvature_at(self, s_m: float | np.ndarray) -> np.ndarray | float:
        """Signed curvature (1/m) at arc length ``s_m``."""
        return self.curvature_1_m[self._index(s_m)]

    def height_at(self, s_m: float | np.ndarray) -> np.ndarray | float:
        """Height above the start level (m, up positive) at arc length ``s_m``."""
        return self.height_m[self._index(s_m)]

    def climb_slope_at(self, s_m: float | np.ndarray) -> np.ndarray | float:
        """``dh/ds`` (m of height per m of horizontal arc) at arc length ``s_m``."""
        return self.climb_slope[self._index(s_m)]

    def distance_to(self, p_m: np.ndarray) -> np.ndarray | float:
        """Shortest horizontal distance (m) from point(s) ``p_m`` (2,) or (n, 2) to the polyline.

        The nearest vertex is found with a k-d tree, then the exact distance to
        its two adjacent segments is taken (exact for a polyline this dense).
        """
        return self._distance(self.points_m, "_tree", p_m, 2)

    def distance_3d_to(self, p_m: np.ndarray) -> np.ndarray | float:
        """Shortest 3-D distance (m) from point(s) ``(north, east, height)`` to the 3-D polyline.

        ``height`` is up from the start level, as ``height_m``; on a 2-D path this is the
        horizontal distance combined with the height error.
        """
        points = self.__dict__.get("_points_3d")
        if points is None:
            points = np.column_stack([self.points_m, self.height_m])
            object.__setattr__(self, "_points_3d", points)
        return self._distance(points, "_tree_3d", p_m, 3)

    def _distance(
        self, points: np.ndarray, tree_key: str, p_m: np.ndarray, n_dims: int
    ) -> np.ndarray | float:
        from scipy.spatial import cKDTree

        p = np.asarray(p_m, dtype=float)
        single = p.ndim == 1
        q = np.atleast_2d(p)[:, :n_dims]
        tree = self.__dict__.get(tree_key)
        if tree is None:
            tree = cKDTree(points)
            object.__setattr__(self, tree_key, tree)
        _, nearest = tree.query(q)
        last = points.shape[0] - 1
        best = np.full(q.shape[0], np.inf)
        for first in (np.maximum(nearest - 1, 0), np.minimum(nearest, last - 1)):
            a = points[first]
            ab = points[first + 1] - a
            ap = q - a
            t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
            d = ap - t[:, None] * ab
            best = np.minimum(best, np.einsum("ij,ij->i", d, d))
        out = np.sqrt(best)
        return float(out[0]) if single else out

    def project(
        self, p_m: np.ndarray, s_hint_m: float, back_m: float = 0.3, ahead_m: float = 0.6
    ) -> float:
        """Arc length of the path point nearest ``p_m`` in ``[s_hint - back, s_hint + ahead]``.

        Searching a window around the last known progress keeps the projection on
        the right branch where a path crosses itself (the lemniscate's centre).
        The result is unwrapped: on a closed path it keeps counting past one lap.
        """
        ds = float(self.s_m[1])
        n_seg = self.s_m.size - 1
        centre = int(round(s_hint_m / ds))
        first = centre - int(round(back_m / ds))
        last = centre + int(round(ahead_m / ds))
        p = np.asarray(p_m, dtype=float)[:2]
        if self.closed:
            lap = (first // n_seg) * n_seg  # a window inside one lap is a slice, not a gather
            if last - lap < n_seg:
                d = self.points_m[first - lap : last - lap + 1] - p
                j = int(np.argmin(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]))
                return float((first + j) * ds)
        steps = np.arange(first, last + 1)
        if self.closed:
            idx = np.mod(steps, n_seg)
        else:
            idx = np.clip(steps, 0, n_seg)
        d = self.points_m[idx] - p
        j = int(np.argmin(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]))
        best = steps[j] * ds
        if not self.closed:
            best = min(max(best, 0.0), self.length_m)
        return float(best)

    def start_pose(self) -> tuple[np.ndarray, float]:
        """Start position (2,) and the tangent yaw there."""
        return self.points_m[0].copy(), float(self.heading_at(0.0))


def _from_curve(
    name: str,
    xy: np.ndarray,
    closed: bool,
    height_fn: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Path:
    """Resample a finely sampled curve (m, 2) evenly in arc length and derive heading/curvature.

    ``height_fn(s, points)`` gives the height profile on the resampled arc length and points.
    """
    if closed and np.hypot(*(xy[-1] - xy[0])) > 1e-9:
        xy = np.vstack([xy, xy[:1]])
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s_raw = np.r_[0.0, np.cumsum(seg)]
    length = s_raw[-1]
    n = max(int(round(length / _SAMPLE_SPACING_M)), 8)
    s = np.linspace(0.0, length, n + 1)
    pts = np.column_stack([np.interp(s, s_raw, xy[:, 0]), np.interp(s, s_raw, xy[:, 1])])
    if closed:
        ext = np.vstack([pts[-3:-1], pts, pts[1:3]])  # wrap for central differences
        d = (ext[2:] - ext[:-2])[1:-1]
    else:
        d = np.gradient(pts, axis=0)
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    ds = s[1]
    if closed:
        total_turn = heading[-1] - heading[0]
        h_ext = np.r_[heading[-2] - total_turn, heading, heading[1] + total_turn]
        curvature = (h_ext[2:] - h_ext[:-2]) / (2.0 * ds)
    else:
        curvature = np.gradient(heading, ds)
    # light smoothing over ±5 samples (±1.25 cm) removes resampling kinks
    kernel = np.ones(11) / 11.0
    if closed:
        curvature = np.convolve(np.r_[curvature[-6:-1], curvature, curvature[1:6]], kernel, "valid")
    else:
        curvature = np.convolve(np.pad(curvature, 5, mode="edge"), kernel, "valid")
    height = None if height_fn is None else np.asarray(height_fn(s, pts), dtype=float)
    for arr in (pts, s, heading, curvature, *([] if height is None else [height])):
        arr.setflags(write=False)
    return Path(name, pts, s, heading, curvature, closed, height)


def _lemniscate_xy(a_m: float) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * math.pi, 20001) + math.pi / 2.0
    den = 1.0 + np.sin(t) ** 2
    # x along north, the lobes to the north and south; start at the centre
    north = a_m * np.cos(t) / den
    east = a_m * np.sin(t) * np.cos(t) / den
    return np.column_stack([-north, -east])


def lemniscate(a_m: float = 0.95) -> Path:
    """Bernoulli lemniscate with half-width ``a_m``, starting at the crossing heading north-east."""
    return _from_curve("lemniscate", _lemniscate_xy(a_m), closed=True)


def climbing_lemniscate(
    a_m: float = 0.95, climb_amplitude_m: float = 0.4, climb_waves: int = 1
) -> Path:
    """The lemniscate with the height sine ``climb_amplitude_m sin(2π climb_waves s / L)``."""

    def height(s: np.ndarray, _pts: np.ndarray) -> np.ndarray:
        return climb_amplitude_m * np.sin(2.0 * math.pi * climb_waves * s / s[-1])

    return _from_curve("climbing_lemniscate", _lemniscate_xy(a_m), closed=True, height_fn=height)


def circle(radius_m: float = 0.8) -> Path:
    """Circle of ``radius_m`` flown clockwise from above (right turns), starting north."""
    t = np.linspace(0.0, 2.0 * math.pi, 8001)
    xy = np.column_stack([radius_m * np.sin(t), radius_m * (1.0 - np.cos(t))])
    return _from_curve("circle", xy, closed=True)


def rounded_square(side_m: float = 1.6, corner_radius_m: float = 0.5) -> Path:
    """Square of ``side_m`` with quarter-circle corners of ``corner_radius_m``, right turns.

    Starts at the origin heading north along its first side; the centre is at
    ``(side/2 - corner_radius, side/2)``.
    """
    if not 0.0 < corner_radius_m < side_m / 2.0:
        raise ValueError(
            f"corner_radius_m={corner_radius_m!r} must be in (0, side_m/2 = {side_m / 2.0:g})"
        )
    straight = side_m - 2.0 * corner_radius_m
    pieces = []
    pos = np.zeros(2)
    heading = 0.0
    for _ in range(4):
        u = np.linspace(0.0, straight, 400, endpoint=False)
        direction = np.array([math.cos(heading), math.sin(heading)])
        pieces.append(pos + u[:, None] * direction)
        pos = pos + straight * direction
        centre = pos + corner_radius_m * np.array([-math.sin(heading), math.cos(heading)])
        phi = np.linspace(0.0, math.pi / 2.0, 200, endpoint=False)
        start_angle = heading - math.pi / 2.0
        arc = centre + corner_radius_m * np.column_stack(
            [np.cos(start_angle + phi), np.sin(start_angle + phi)]
        )
        pieces.append(arc)
        heading += math.pi / 2.0
        pos = centre + corner_radius_m * np.array(
            [math.cos(start_angle + math.pi / 2), math.sin(start_angle + math.pi / 2)]
        )
    return _from_curve("rounded_square", np.vstack(pieces + [pieces[0][:1]]), closed=True)


def slalom(length_m: float = 6.0, amplitude_m: float = 0.4, n_gates: int = 4) -> Path:
    """Open weave north along ``length_m``, ``amplitude_m`` east/west, ``n_gates`` half-waves."""
    x = np.linspace(0.0, length_m, 12001)
    y = amplitude_m * np.sin(math.pi * n_gates * x / length_m)
    return _from_curve("slalom", np.column_stack([x, y]), closed=False)


def gate_slalom(
    length_m: float = 6.0, amplitude_m: float = 0.4, n_gates: int = 4, gate_height_m: float = 0.4
) -> Path:
    """The slalom with gate k (at the weave's k-th extreme) at ``gate_height_m (-1)^k (1 - k/n)``.

    Between the start (level), the gates and the end (level) the height follows half-cosine
    ramps in the north coordinate, so the course is level at every gate.
    """
    x = np.linspace(0.0, length_m, 12001)
    y = amplitude_m * np.sin(math.pi * n_gates * x / length_m)
    k = np.arange(n_gates)
    knots_x = np.r_[0.0, (k + 0.5) * length_m / n_gates, length_m]
    knots_h = np.r_[0.0, gate_height_m * (-1.0) ** k * (1.0 - k / n_gates), 0.0]

    def height(_s: np.ndarray, pts: np.ndarray) -> np.ndarray:
        north = np.clip(pts[:, 0], 0.0, length_m)
        j = np.clip(np.searchsorted(knots_x, north, side="right") - 1, 0, knots_x.size - 2)
        u = (north - knots_x[j]) / (knots_x[j + 1] - knots_x[j])
        ramp = 0.5 - 0.5 * np.cos(math.pi * u)
        return knots_h[j] + (knots_h[j + 1] - knots_h[j]) * ramp

    return _from_curve("gate_slalom", np.column_stack([x, y]), closed=False, height_fn=height)


def _smoothed_noise(rng: np.random.Generator, n: int, sigma_samples: float) -> np.ndarray:
    """White noise of ``n`` samples smoothed by a Gaussian of ``sigma_samples`` (circular
    convolution over a padded length, so both ends are as smooth as the middle)."""
    pad = int(math.ceil(4.0 * sigma_samples))
    white = rng.standard_normal(n + 2 * pad)
    freq = np.fft.rfftfreq(white.size)
    gain = np.exp(-2.0 * (math.pi * freq * sigma_samples) ** 2)  # a Gaussian's transform
    return np.fft.irfft(np.fft.rfft(white) * gain, white.size)[pad : pad + n]


def random_course(
    seed: int = 0, length_m: float = 8.0, curvature_1_m: float = 2.0, turn_length_m: float = 0.6
) -> Path:
    """An open course from ``seed``: curvature a smoothed random signal of peak
    ``curvature_1_m`` over ``length_m``, turns about ``turn_length_m`` long, straight at the
    start (see the module docstring)."""
    step_m = 0.001
    n = int(round(length_m / step_m)) + 1
    s = np.linspace(0.0, length_m, n)
    rng = np.random.default_rng([int(seed), 22])
    shape = _smoothed_noise(rng, n, turn_length_m / step_m / 2.0)
    ease = np.clip(s / turn_length_m, 0.0, 1.0)
    shape *= 0.5 - 0.5 * np.cos(math.pi * ease)  # from straight into the first turn, smoothly
    kappa = curvature_1_m * shape / np.max(np.abs(shape))
    heading = np.r_[0.0, np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * step_m)]
    north = np.r_[0.0, np.cumsum(0.5 * (np.cos(heading[1:]) + np.cos(heading[:-1])) * step_m)]
    east = np.r_[0.0, np.cumsum(0.5 * (np.sin(heading[1:]) + np.sin(heading[:-1])) * step_m)]
    return _from_curve("random_course", np.column_stack([north, east]), closed=False)


_SHAPES = {
    "lemniscate": (lemniscate, {"a_m": Spec(float, 0.1, 50.0, doc="half-width")}),
    "circle": (circle, {"radius_m": Spec(float, 0.1, 50.0)}),
    "rounded_square": (
        rounded_square,
        {"side_m": Spec(float, 0.2, 100.0), "corner_radius_m": Spec(float, 0.02, 50.0)},
    ),
    "slalom": (
        slalom,
        {
            "length_m": Spec(float, 0.5, 200.0),
            "amplitude_m": Spec(float, 0.0, 20.0, lo_open=True),
            "n_gates": Spec(int, 1, 50),
        },
    ),
    "random_course": (
        random_course,
        {
            "seed": Spec(int, 0, 2**31 - 1, doc="the course's own random stream"),
            "length_m": Spec(float, 1.0, 500.0),
            "curvature_1_m": Spec(float, 0.0, 20.0, lo_open=True, doc="tightest turn, 1/m"),
            "turn_length_m": Spec(float, 0.1, 20.0, doc="about how long a turn is"),
        },
    ),
    # 3-D courses
    "climbing_lemniscate": (
        climbing_lemniscate,
        {
            "a_m": Spec(float, 0.1, 50.0, doc="half-width"),
            "climb_amplitude_m": Spec(float, 0.0, 20.0),
            "climb_waves": Spec(int, 1, 20),
        },
    ),
    "gate_slalom": (
        gate_slalom,
        {
            "length_m": Spec(float, 0.5, 200.0),
            "amplitude_m": Spec(float, 0.0, 20.0, lo_open=True),
            "n_gates": Spec(int, 1, 50),
            "gate_height_m": Spec(float, -20.0, 20.0),
        },
    ),
}
PATH_NAMES = tuple(_SHAPES)
#: each course's parameter table (name -> key -> Spec), what ``make_path`` checks against
PATH_PARAMS: dict[str, dict[str, Spec]] = {name: table for name, (_, table) in _SHAPES.items()}


def make_path(name: str, **params: float) -> Path:
    """Build a named path with validated parameters (see the module docstring)."""
    Spec("choice", choices=PATH_NAMES).check("path", name)
    factory, table = _SHAPES[name]
    return factory(**validate(table, params, f"path.{name}."))
