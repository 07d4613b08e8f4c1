"""The study window's camera: the course and the vehicle both stay in the picture.

At rest the view is the course's own fit (``Scene.for_path``: the home view). When the vehicle
comes within ``EDGE_MARGIN_FRACTION`` of the picture's edge, the view widens just enough to keep
the whole course and the vehicle that far inside it, and narrows back when the vehicle returns.
The view never jumps: the scale moves towards its target in log space and the centre linearly,
both with the time constant ``ZOOM_TIME_CONSTANT_S`` and at most ``MAX_ZOOM_RATE_PER_S`` (in
e-folds of scale a second). It never widens past ``MIN_ZOOM`` of the home scale (the course would
be a dot); beyond that the vehicle is off the picture and the window draws an arrow at the edge
pointing at it, with its distance from the course (``edge_arrow``).

Pure arithmetic on plain numbers (no pygame), so the view test checks it frame by frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the vehicle is kept this fraction of the picture's width (height) inside each edge
EDGE_MARGIN_FRACTION = 0.12
#: the smallest scale, as a fraction of the home view's
MIN_ZOOM = 0.2
ZOOM_TIME_CONSTANT_S = 0.35
#: the fastest zoom, in e-folds of the scale per second (1.5: x4.5 a second)
MAX_ZOOM_RATE_PER_S = 1.5
#: an arrow's inset from the picture's edge, pixels
ARROW_INSET_PX = 28


def _axis_interval(lo: float, hi: float, v: float, margin: float) -> tuple[float, float]:
    """The smallest interval holding [lo, hi] with ``v`` at least ``margin`` of its length inside
    either end (``lo``/``hi`` unchanged while ``v`` is already that far inside)."""
    span = hi - lo
    if v > hi - margin * span:
        hi = (v - margin * lo) / (1.0 - margin)
    elif v < lo + margin * span:
        lo = (v - margin * hi) / (1.0 - margin)
    return lo, hi


@dataclass
class Camera:
    """Where the window looks: a centre (course metres, north/east) and a scale (px per m)."""

    home_centre_ne_m: tuple[float, float]
    home_scale_px_m: float
    #: the picture below the head-up display, pixels (width, height)
    picture_px: tuple[int, int]
    centre_ne_m: np.ndarray = field(init=False)
    scale_px_m: float = field(init=False)

    def __post_init__(self) -> None:
        self.centre_ne_m = np.array(self.home_centre_ne_m, dtype=float)
        self.scale_px_m = float(self.home_scale_px_m)

    @property
    def zoom(self) -> float:
        """The current scale over the home scale (1 at home, < 1 zoomed out)."""
        return self.scale_px_m / self.home_scale_px_m

    def _home_half_m(self) -> tuple[float, float]:
        w, h = self.picture_px
        return h / 2.0 / self.home_scale_px_m, w / 2.0 / self.home_scale_px_m

    def target(self, vehicle_ne_m: tuple[float, float] | None) -> tuple[np.ndarray, float]:
        """The view wanted for a vehicle at ``vehicle_ne_m`` (None: the home view)."""
        home = np.asarray(self.home_centre_ne_m, dtype=float)
        if vehicle_ne_m is None or not all(math.isfinite(x) for x in vehicle_ne_m):
            return home, self.home_scale_px_m
        half = self._home_half_m()
        (n_lo, n_hi), (e_lo, e_hi) = (
            _axis_interval(home[i] - half[i], home[i] + half[i], vehicle_ne_m[i],
                           EDGE_MARGIN_FRACTION)
            for i in (0, 1)
        )  # fmt: skip
        w, h = self.picture_px
        scale = min(w / (e_hi - e_lo), h / (n_hi - n_lo), self.home_scale_px_m)
        scale = max(scale, MIN_ZOOM * self.home_scale_px_m)
        centre = np.array([(n_lo + n_hi) / 2.0, (e_lo + e_hi) / 2.0])
        # at the widest the course stays whole in the picture: the centre moves towards the
        # vehicle only as far as that allows
        for i, size in ((0, h), (1, w)):
            room = size / 2.0 / scale - half[i]
            centre[i] = min(home[i] + room, max(home[i] - room, centre[i]))
        return centre, scale

    def update(self, vehicle_ne_m: tuple[float, float] | None, dt_s: float) -> None:
        """One frame: move the view towards its target (smoothly, see the module docstring)."""
        centre, scale = self.target(vehicle_ne_m)
        dt_s = min(max(dt_s, 0.0), 0.25)  # a stalled frame does not make a jump
        k = 1.0 - math.exp(-dt_s / ZOOM_TIME_CONSTANT_S)
        step = k * (math.log(scale) - math.log(self.scale_px_m))
        cap = MAX_ZOOM_RATE_PER_S * dt_s
        self.scale_px_m *= math.exp(max(-cap, min(cap, step)))
        self.centre_ne_m = self.centre_ne_m + k * (centre - self.centre_ne_m)
        # within a tenth of a pixel of the target: there (the still course is drawn once again,
        # then reused, instead of redrawn for ever smaller steps)
        off_px = float(np.max(np.abs(self.centre_ne_m - centre))) * self.scale_px_m
        span_px = max(self.picture_px)
        if off_px < 0.1 and abs(self.scale_px_m / scale - 1.0) * span_px < 0.1:
            self.centre_ne_m, self.scale_px_m = centre, scale

    def visible(self, x_px: float, y_px: float, top_px: int = 0) -> bool:
        """Whether a window pixel lies in the picture (below ``top_px``, the HUD)."""
        w, h = self.picture_px
        return 0 <= x_px < w and top_px <= y_px < top_px + h


def edge_arrow(
    picture_px: tuple[int, int], top_px: int, target_px: tuple[float, float]
) -> tuple[tuple[float, float], float]:
    """Where the off-picture arrow sits (pixels, on the picture's edge less ``ARROW_INSET_PX``,
    on the line from the picture's centre to ``target_px``) and its direction (radians, screen
    x right, y down)."""
    w, h = picture_px
    cx, cy = w / 2.0, top_px + h / 2.0
    dx, dy = target_px[0] - cx, target_px[1] - cy
    angle = math.atan2(dy, dx)
    half_w, half_h = w / 2.0 - ARROW_INSET_PX, h / 2.0 - ARROW_INSET_PX
    t = min(
        half_w / abs(dx) if dx else math.inf,
        half_h / abs(dy) if dy else math.inf,
    )
    return (cx + dx * t, cy + dy * t), angle


def distance_to_course_m(points_ne_m: np.ndarray, vehicle_ne_m: tuple[float, float]) -> float:
    """The vehicle's distance from the nearest drawn point of the course."""
    d = np.asarray(points_ne_m, dtype=float) - np.asarray(vehicle_ne_m, dtype=float)
    return float(np.sqrt(np.min(np.einsum("ij,ij->i", d, d))))
