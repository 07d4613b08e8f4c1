"""The study window draws what the vehicle does: one frame rendered onto a surface, checked by
pixels (the course where the path is, the vehicle where and as the state puts it, its trail)."""

from __future__ import annotations

import math

import numpy as np
import pygame
import pytest

from lab.study.channel import ViewChannel
from lab.study.view import (
    BACKGROUND,
    HUD_HEIGHT_PX,
    PATH_COLOUR,
    START_COLOUR,
    TRAIL_COLOUR,
    VEHICLE_COLOUR,
    Frame,
    Scene,
    draw_frame,
)
from sim.paths import make_path

SIZE = (480, 420)


@pytest.fixture(scope="module")
def surface() -> pygame.Surface:
    pygame.display.init()
    return pygame.Surface(SIZE)


def _at(surface: pygame.Surface, xy: tuple[int, int]) -> tuple[int, int, int]:
    return tuple(surface.get_at(xy))[:3]


def test_the_course_is_drawn_where_the_path_is(surface: pygame.Surface) -> None:
    path = make_path("lemniscate", a_m=0.95)
    scene = Scene.for_path(path, SIZE, n_gates=3)  # (a gate at L/2 would sit on the start)
    draw_frame(surface, scene, Frame())
    hits = 0
    samples = np.linspace(0.0, path.length_m, 40, endpoint=False)[1:]
    for s in samples:
        n, e = path.point_at(s)
        if min(abs(s - k * path.length_m / 3) for k in range(4)) < 0.15:
            continue  # a gate bar is drawn over the path there
        hits += _at(surface, scene.to_screen(n, e)) == PATH_COLOUR
    assert hits >= 0.9 * (len(samples) - 8)
    # off the path (the middle of a lobe) is background
    lobe = path.point_at(path.length_m / 8) * 0.5
    assert _at(surface, scene.to_screen(*lobe)) == BACKGROUND
    # the start line crosses the path's first point, in its own colour
    assert _at(surface, scene.to_screen(*path.point_at(0.0))) == START_COLOUR
    # the whole course is inside the window, below the head-up display
    xs, ys = zip(*(scene.to_screen(n, e) for n, e in path.points_m), strict=True)
    assert 0 < min(xs) and max(xs) < SIZE[0] and HUD_HEIGHT_PX < min(ys) and max(ys) < SIZE[1]


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, 200.0])
def test_the_vehicle_is_where_and_as_the_state_puts_it(
    surface: pygame.Surface, yaw_deg: float
) -> None:
    path = make_path("circle", radius_m=0.8)
    scene = Scene.for_path(path, SIZE, n_gates=4)
    north, east, yaw = 0.3, -0.2, math.radians(yaw_deg)
    frame = Frame(has_vehicle=True, north_m=north, east_m=east, yaw_rad=yaw)
    draw_frame(surface, scene, frame)
    x, y = scene.to_screen(north, east)
    assert _at(surface, (x, y)) == VEHICLE_COLOUR
    # the nose points along the heading (NED yaw: 0 north = up on screen, 90 east = right)
    ahead = (round(x + 8 * math.sin(yaw)), round(y - 8 * math.cos(yaw)))
    behind = (round(x - 12 * math.sin(yaw)), round(y + 12 * math.cos(yaw)))
    assert _at(surface, ahead) == VEHICLE_COLOUR
    assert _at(surface, behind) != VEHICLE_COLOUR
    # a metre north is scale pixels up on the screen
    x2, y2 = scene.to_screen(north + 1.0, east)
    assert x2 == x and y - y2 == pytest.approx(scene.scale_px_m, abs=1)
    # the vehicle moved: drawn at the new place, not at the old one
    moved = Frame(has_vehicle=True, north_m=north - 0.5, east_m=east + 0.4, yaw_rad=yaw)
    draw_frame(surface, scene, moved)
    assert _at(surface, scene.to_screen(north - 0.5, east + 0.4)) == VEHICLE_COLOUR
    assert _at(surface, (x, y)) != VEHICLE_COLOUR


def test_the_trail_follows_the_published_positions(surface: pygame.Surface) -> None:
    path = make_path("circle", radius_m=0.8)
    scene = Scene.for_path(path, SIZE, n_gates=1)
    n0, e0 = scene.centre_ne_m  # a straight run east through the circle's middle
    trail = [(n0, e0 - 0.4 + 0.04 * k) for k in range(21)]
    draw_frame(surface, scene, Frame(trail_ne_m=trail))
    assert _at(surface, scene.to_screen(n0, e0)) == TRAIL_COLOUR
    assert _at(surface, scene.to_screen(n0 + 0.3, e0)) == BACKGROUND


def test_the_shared_state_reads_back_whole() -> None:
    channel = ViewChannel()
    channel.publish({"north_m": 1.5, "east_m": -2.0, "yaw_rad": 0.5, "has_origin": 1.0})
    snap = channel.snapshot()
    assert snap["seq"] == 2.0 and int(snap["seq"]) % 2 == 0
    assert (snap["north_m"], snap["east_m"], snap["yaw_rad"]) == (1.5, -2.0, 0.5)
