"""The study window draws what the vehicle does: one frame rendered onto a surface, checked by
pixels (the course where the path is, the vehicle where and as the state puts it, its trail)."""

from __future__ import annotations

import dataclasses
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


def _settle(camera, at, seconds: float, fps: float = 60.0) -> list[float]:
    """Run the camera ``seconds`` of frames towards ``at``; the scale after each frame."""
    scales = []
    for _ in range(int(seconds * fps)):
        camera.update(at, 1.0 / fps)
        scales.append(camera.scale_px_m)
    return scales


def test_the_view_zooms_out_smoothly_to_keep_the_vehicle_and_the_course_and_comes_back(
    surface: pygame.Surface,
) -> None:
    from lab.study.camera import MAX_ZOOM_RATE_PER_S

    path = make_path("lemniscate", a_m=0.95)
    scene = Scene.for_path(path, SIZE, n_gates=4)
    camera = scene.camera()
    inside = tuple(path.point_at(0.3))
    assert _settle(camera, inside, 1.0)[-1] == scene.scale_px_m  # on the course: no zoom
    # the overshoot of the issue: 1.9 m north of the start, off the course's box
    far = (1.9, 0.0)
    x, y = scene.to_screen(*far)
    assert not (0 <= x < SIZE[0] and HUD_HEIGHT_PX <= y < SIZE[1])  # the home view misses it
    scales = _settle(camera, far, 3.0)
    steps = np.abs(np.diff(np.log([scene.scale_px_m, *scales])))
    assert steps.max() <= MAX_ZOOM_RATE_PER_S / 60.0 + 1e-12  # never a jump
    assert scales[-1] < 0.9 * scene.scale_px_m
    viewed = scene.viewed(camera)
    draw_frame(surface, viewed, Frame(has_vehicle=True, north_m=far[0], east_m=far[1]))
    vx, vy = viewed.to_screen(*far)
    assert _at(surface, (vx, vy)) == VEHICLE_COLOUR
    # the vehicle is kept off the edge, and the whole course is still in the picture
    assert 0.1 * SIZE[0] < vx < 0.9 * SIZE[0] and HUD_HEIGHT_PX + 20 < vy < SIZE[1] - 20
    xs, ys = zip(*(viewed.to_screen(n, e) for n, e in path.points_m), strict=True)
    assert 0 <= min(xs) and max(xs) < SIZE[0] and HUD_HEIGHT_PX <= min(ys) and max(ys) < SIZE[1]
    # back on the course: back to the course's own view, smoothly
    back = _settle(camera, inside, 4.0)
    assert np.all(np.diff(back) >= 0) and back[-1] == scene.scale_px_m
    assert np.array_equal(camera.centre_ne_m, scene.centre_ne_m)


def test_far_away_an_arrow_at_the_edge_points_at_the_vehicle_with_its_distance(
    surface: pygame.Surface,
) -> None:
    from lab.study.camera import MIN_ZOOM
    from lab.study.view import ARROW_COLOUR

    path = make_path("circle", radius_m=0.8)
    scene = Scene.for_path(path, SIZE, n_gates=4)
    camera = scene.camera()
    far = (0.0, 40.0)  # 40 m east: past the widest view
    _settle(camera, far, 6.0)
    assert camera.zoom == pytest.approx(MIN_ZOOM)
    viewed = scene.viewed(camera)
    draw_frame(surface, viewed, Frame(has_vehicle=True, north_m=far[0], east_m=far[1]))
    pixels = pygame.surfarray.pixels3d(surface)
    arrow = np.argwhere(np.all(pixels == ARROW_COLOUR, axis=-1))
    vehicle = np.argwhere(np.all(pixels == VEHICLE_COLOUR, axis=-1))
    del pixels
    assert vehicle.size == 0 and arrow.size > 0
    # at the right-hand edge (east), level with the picture's middle
    assert arrow[:, 0].min() > 0.75 * SIZE[0]
    middle = HUD_HEIGHT_PX + (SIZE[1] - HUD_HEIGHT_PX) / 2
    assert abs(arrow[:, 1].mean() - middle) < 40
    # the course stays in the picture
    xs, _ = zip(*(viewed.to_screen(n, e) for n, e in path.points_m), strict=True)
    assert 0 <= min(xs) and max(xs) < SIZE[0]


def test_the_header_says_the_phase_never_engaged_while_landing() -> None:
    from lab.study.view import header_state

    assert header_state(Frame(phase="flying", engaged=True))[0] == "ENGAGED"
    assert header_state(Frame(phase="flying", engaged=False))[0] == "not engaged"
    for phase, word in (("landing", "LANDING"), ("rating", "RATING"), ("rest", "REST")):
        # the last offboard tick still says engaged: the phase wins
        assert header_state(Frame(phase=phase, engaged=True))[0] == word


def test_the_rating_screen_says_which_question_the_cursor_and_how_to_answer(
    surface: pygame.Surface,
) -> None:
    from daemon.joystick import StickSample
    from lab.study.ratings import RatingPrompt
    from lab.study.view import GATE_COLOUR, RATING_BOX_PX, RATING_PANEL_PX

    prompt = RatingPrompt()
    view = prompt.view()
    assert view["which"] == "question 1 of 2" and view["cursor"] == 4
    assert "stick" in view["hints"][0] and "Enter" in view["hints"][1]
    prompt.on_key("6")
    prompt.on_key("return")
    assert prompt.view()["which"] == "question 2 of 2" and prompt.answers == {"smooth": 6}
    frame = Frame(phase="rating", rating=prompt.view())
    draw_frame(surface, Scene.for_path(make_path("circle"), SIZE, 4), frame)
    # the cursor's box (4 again) is filled; its neighbours are not
    ph = RATING_PANEL_PX[1]
    left = SIZE[0] // 2 - (7 * RATING_BOX_PX - 8) // 2
    top = SIZE[1] // 2 - ph // 2 + 80
    corner = (left + 3 * RATING_BOX_PX + 4, top + 4)
    assert _at(surface, corner) == GATE_COLOUR
    assert _at(surface, (corner[0] + RATING_BOX_PX, corner[1])) != GATE_COLOUR
    # the keyboard's stick answers with space held; its arrows move the cursor as presses only
    keys = RatingPrompt(input_kind="keyboard")
    assert "Enter" in keys.view()["hints"][0]
    held = StickSample(0.0, True, True, False, (0.0, 1.0, 0.0), (), "keyboard")
    keys.on_stick(StickSample(0.0, True, True, True, (0.0, 0.0, 0.0), (), "keyboard"))
    keys.on_stick(held)
    assert keys.cursor == 4
    keys.on_key("right")
    keys.on_stick(dataclasses.replace(held, events=("engage",)))
    assert keys.answers == {"smooth": 5}


def test_the_frame_rate_is_drawn_whole_inside_the_window(surface: pygame.Surface) -> None:
    scene = Scene.for_path(make_path("circle", radius_m=0.5), SIZE, n_gates=3)
    draw_frame(surface, scene, Frame(fps=61.0))
    w, h = SIZE
    corner = pygame.surfarray.array3d(surface)[w - 100 :, h - 24 :]
    drawn = np.any(corner != np.array(BACKGROUND), axis=-1)
    columns = np.flatnonzero(drawn.any(axis=1))
    assert columns.size > 10  # the label is there
    assert columns.max() < 100 - 4  # and ends before the window's edge, not cut by it
