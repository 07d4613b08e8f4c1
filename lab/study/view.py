"""The study's live view: the course from above, the vehicle, its trail and a head-up display.

``Scene`` places the course (reference path, gates across it, the start line) in the window,
north up, east right, scaled to fit. ``draw_frame(surface, scene, frame)`` draws one frame from
plain data (pure drawing: the view test renders one onto a surface and checks pixels).
``run_view`` is the window's own process (see ``lab.study.channel`` for why a process): it
reads the shared vehicle state whenever it draws, at the display's rate (capped at
``MAX_FPS``), forwards the keys, and never talks to the control loop otherwise.

The person is blind to the condition: the HUD shows "trial n of N" and never the condition's
name, unless the operator started the study with ``--show-condition``.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

MAX_FPS = 60
#: the window's process runs this much nicer than the loop's
VIEW_NICE = 10
TRAIL_POINTS = 400
BACKGROUND = (18, 22, 28)
PATH_COLOUR = (70, 150, 235)
GATE_COLOUR = (235, 190, 60)
START_COLOUR = (70, 215, 110)
VEHICLE_COLOUR = (240, 70, 55)
TRAIL_COLOUR = (150, 150, 160)
TEXT_COLOUR = (230, 230, 235)
DIM_COLOUR = (120, 125, 135)
HUD_HEIGHT_PX = 70
GATE_HALF_WIDTH_M_FRACTION = 0.06  # of the course's larger extent


@dataclass(frozen=True)
class Scene:
    """The course in window coordinates."""

    size_px: tuple[int, int]
    points_ne_m: np.ndarray  # (n, 2), relative to the course origin
    gates_ne_m: np.ndarray  # (k, 2, 2): both ends of each gate bar (gate 0 = the start line)
    centre_ne_m: np.ndarray
    scale_px_m: float
    closed: bool

    @classmethod
    def for_path(cls, path: Any, size_px: tuple[int, int], n_gates: int) -> Scene:
        """Fit ``path`` (a ``sim.paths.Path``) into a window of ``size_px``, gates included."""
        pts = np.asarray(path.points_m, dtype=float)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        extent = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.5))
        half_w = GATE_HALF_WIDTH_M_FRACTION * extent
        w, h = size_px
        usable_h = h - HUD_HEIGHT_PX
        span_n = float(hi[0] - lo[0]) + 4 * half_w
        span_e = float(hi[1] - lo[1]) + 4 * half_w
        scale = 0.85 * min(w / max(span_e, 1e-6), usable_h / max(span_n, 1e-6))
        gates = []
        for k in range(n_gates):
            s = path.length_m * k / n_gates if path.closed else path.length_m * k / max(n_gates, 1)
            p = path.point_at(s)
            yaw = float(path.heading_at(s))
            normal = np.array([-math.sin(yaw), math.cos(yaw)])
            gates.append([p - half_w * normal, p + half_w * normal])
        step = max(1, pts.shape[0] // 800)
        return cls(
            size_px,
            pts[::step].copy(),
            np.array(gates, dtype=float),
            (lo + hi) / 2.0,
            scale,
            bool(path.closed),
        )

    def to_screen(self, north_m: float, east_m: float) -> tuple[int, int]:
        """Window pixel of a course point (north up, east right)."""
        w, h = self.size_px
        cx = w / 2.0
        cy = HUD_HEIGHT_PX + (h - HUD_HEIGHT_PX) / 2.0
        x = cx + (east_m - self.centre_ne_m[1]) * self.scale_px_m
        y = cy - (north_m - self.centre_ne_m[0]) * self.scale_px_m
        return int(round(x)), int(round(y))


@dataclass
class Frame:
    """What one frame shows."""

    has_vehicle: bool = False
    north_m: float = 0.0
    east_m: float = 0.0
    yaw_rad: float = 0.0
    trail_ne_m: Any = ()
    engaged: bool = False
    stick: tuple[float, float, float] = (0.0, 0.0, 0.0)
    trial_text: str = ""
    lap_text: str = ""
    banner: str = ""
    sub_banner: str = ""
    rating: dict[str, Any] | None = None
    condition: str = ""
    fps: float = 0.0


@dataclass
class _Fonts:
    small: Any
    large: Any
    cache: dict[tuple[str, int, tuple[int, int, int]], Any] = field(default_factory=dict)

    def text(self, text: str, large: bool, colour: tuple[int, int, int]) -> Any:
        key = (text, int(large), colour)
        surf = self.cache.get(key)
        if surf is None:
            if len(self.cache) > 512:
                self.cache.clear()
            surf = (self.large if large else self.small).render(text, True, colour)
            self.cache[key] = surf
        return surf


_fonts: _Fonts | None = None


def _get_fonts() -> _Fonts:
    global _fonts
    if _fonts is None:
        import pygame

        pygame.font.init()
        _fonts = _Fonts(pygame.font.Font(None, 24), pygame.font.Font(None, 40))
    return _fonts


def vehicle_polygon(scene: Scene, frame: Frame, size_px: float = 14.0) -> list[tuple[int, int]]:
    """The vehicle's arrowhead in pixels: nose along the heading (NED yaw, 0 = north)."""
    x, y = scene.to_screen(frame.north_m, frame.east_m)
    yaw = frame.yaw_rad
    # screen direction of the heading: east is +x, north is -y
    fx, fy = math.sin(yaw), -math.cos(yaw)
    rx, ry = -fy, fx
    nose = (x + fx * size_px, y + fy * size_px)
    left = (
        x - fx * size_px * 0.6 - rx * size_px * 0.6,
        y - fy * size_px * 0.6 - ry * size_px * 0.6,
    )
    right = (
        x - fx * size_px * 0.6 + rx * size_px * 0.6,
        y - fy * size_px * 0.6 + ry * size_px * 0.6,
    )
    return [(int(round(a)), int(round(b))) for a, b in (nose, left, right)]


_course_cache: dict[int, tuple[Scene, Any]] = {}


def _course_surface(scene: Scene, like: Any) -> Any:
    """The still part of every frame (background, course, gates, start line), drawn once per
    scene: redrawing a thick polyline of hundreds of points each frame is most of a frame's
    cost in software rendering, CPU taken from the control loop on a small computer."""
    import pygame

    cached = _course_cache.get(id(scene))
    if cached is not None and cached[0] is scene and cached[1].get_size() == like.get_size():
        return cached[1]
    surf = pygame.Surface(like.get_size())
    surf.fill(BACKGROUND)
    pts = [scene.to_screen(n, e) for n, e in scene.points_ne_m]
    if len(pts) > 1:
        pygame.draw.lines(surf, PATH_COLOUR, scene.closed, pts, 3)
    for k, (a, b) in enumerate(scene.gates_ne_m):
        colour = START_COLOUR if k == 0 else GATE_COLOUR
        pygame.draw.line(surf, colour, scene.to_screen(*a), scene.to_screen(*b), 4 if k else 5)
    _course_cache.clear()
    _course_cache[id(scene)] = (scene, surf)
    return surf


def draw_frame(surface: Any, scene: Scene, frame: Frame) -> None:
    """Draw one frame: course, gates, start line, trail, vehicle, HUD."""
    import pygame

    surface.blit(_course_surface(scene, surface), (0, 0))
    trail = [scene.to_screen(n, e) for n, e in frame.trail_ne_m]
    if len(trail) > 1:
        pygame.draw.lines(surface, TRAIL_COLOUR, False, trail, 1)
    if frame.has_vehicle:
        pygame.draw.polygon(surface, VEHICLE_COLOUR, vehicle_polygon(scene, frame))
    _draw_hud(surface, frame)


def _draw_hud(surface: Any, frame: Frame) -> None:
    import pygame

    fonts = _get_fonts()
    w, h = surface.get_size()
    pygame.draw.rect(surface, (30, 35, 44), (0, 0, w, HUD_HEIGHT_PX))
    surface.blit(fonts.text(frame.trial_text, False, TEXT_COLOUR), (12, 10))
    surface.blit(fonts.text(frame.lap_text, False, TEXT_COLOUR), (12, 38))
    state = "ENGAGED" if frame.engaged else "not engaged"
    colour = START_COLOUR if frame.engaged else DIM_COLOUR
    label = fonts.text(state, False, colour)
    surface.blit(label, (w // 2 - label.get_width() // 2, 10))
    if frame.condition:
        cond = fonts.text(f"condition: {frame.condition}", False, GATE_COLOUR)
        surface.blit(cond, (w // 2 - cond.get_width() // 2, 38))
    # the stick: a box with a dot (yaw right, speed up), and a climb bar beside it
    box = pygame.Rect(w - 120, 8, 54, 54)
    pygame.draw.rect(surface, DIM_COLOUR, box, 1)
    sx = box.centerx + int(frame.stick[1] * 25)
    sy = box.centery - int(frame.stick[0] * 25)
    pygame.draw.circle(surface, TEXT_COLOUR, (sx, sy), 4)
    bar = pygame.Rect(w - 56, 8, 10, 54)
    pygame.draw.rect(surface, DIM_COLOUR, bar, 1)
    cy = bar.centery - int(frame.stick[2] * 25)
    pygame.draw.line(surface, TEXT_COLOUR, (bar.left, cy), (bar.right, cy), 3)
    if frame.fps:
        surface.blit(fonts.text(f"{frame.fps:.0f} fps", False, DIM_COLOUR), (w - 40, h - 22))
    if frame.banner:
        text = fonts.text(frame.banner, True, TEXT_COLOUR)
        surface.blit(text, (w // 2 - text.get_width() // 2, h - 110))
    if frame.sub_banner:
        text = fonts.text(frame.sub_banner, False, DIM_COLOUR)
        surface.blit(text, (w // 2 - text.get_width() // 2, h - 72))
    if frame.rating is not None:
        _draw_rating(surface, frame.rating)


def _draw_rating(surface: Any, rating: dict[str, Any]) -> None:
    import pygame

    fonts = _get_fonts()
    w, h = surface.get_size()
    panel = pygame.Rect(w // 2 - 220, h // 2 - 80, 440, 160)
    pygame.draw.rect(surface, (40, 46, 58), panel)
    q = fonts.text(rating["question"], True, TEXT_COLOUR)
    surface.blit(q, (panel.centerx - q.get_width() // 2, panel.top + 14))
    cursor = int(rating["cursor"])
    for v in range(1, 8):
        r = pygame.Rect(panel.left + 30 + (v - 1) * 56, panel.top + 64, 44, 44)
        pygame.draw.rect(
            surface, GATE_COLOUR if v == cursor else DIM_COLOUR, r, 0 if v == cursor else 2
        )
        t = fonts.text(str(v), True, BACKGROUND if v == cursor else TEXT_COLOUR)
        surface.blit(t, (r.centerx - t.get_width() // 2, r.centery - t.get_height() // 2))
    hint = fonts.text(rating.get("hint", ""), False, DIM_COLOUR)
    surface.blit(hint, (panel.centerx - hint.get_width() // 2, panel.bottom - 30))


# ---------------------------------------------------------------- the window's process
_KEYMAP_NAMES = ("K_UP", "K_DOWN", "K_LEFT", "K_RIGHT", "K_w", "K_s", "K_SPACE")


def _frame_from(state: dict[str, float], hud: dict[str, Any], trail: deque) -> Frame:
    has = state["has_origin"] > 0.5
    laps_text = hud.get("laps_text", "")
    lap_time = state["lap_time_s"]
    lap = f"lap time {lap_time:5.1f} s" if has and state["engaged"] > 0.5 else ""
    return Frame(
        has_vehicle=has,
        north_m=state["north_m"],
        east_m=state["east_m"],
        yaw_rad=state["yaw_rad"],
        trail_ne_m=list(trail),
        engaged=state["engaged"] > 0.5,
        stick=(state["stick_speed"], state["stick_yaw"], state["stick_climb"]),
        trial_text=hud.get("trial_text", ""),
        lap_text=" ".join(t for t in (lap, laps_text) if t),
        banner=hud.get("banner", ""),
        sub_banner=hud.get("sub_banner", ""),
        rating=hud.get("rating"),
        condition=hud.get("condition", ""),
    )


def run_view(channel: Any, size_px: tuple[int, int], title: str) -> None:
    """The window's process: draw at the display's rate from the shared state until told to
    quit (or the parent goes away)."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    with contextlib.suppress(OSError):
        os.nice(VIEW_NICE)  # the window yields the CPU to the control loop, never the reverse
    import queue

    import pygame

    from sim.paths import make_path

    pygame.display.init()
    screen = pygame.display.set_mode(size_px)
    pygame.display.set_caption(title)
    keys = [getattr(pygame, n) for n in _KEYMAP_NAMES]
    scene: Scene | None = None
    hud: dict[str, Any] = {}
    trail: deque = deque(maxlen=TRAIL_POINTS)
    clock = pygame.time.Clock()
    parent = os.getppid()
    fps_window_start, fps_frames = time.monotonic(), 0
    last_seq = -1.0
    while True:
        for ev in pygame.event.get():
            if ev.type == pygame.QUIT:
                channel.presses.put("quit")
            elif ev.type in (pygame.KEYDOWN, pygame.KEYUP):
                down = ev.type == pygame.KEYDOWN
                if ev.key in keys:
                    channel.keys[keys.index(ev.key)] = 1 if down else 0
                if down:
                    name = pygame.key.name(ev.key)
                    if name in (
                        "1",
                        "2",
                        "3",
                        "4",
                        "5",
                        "6",
                        "7",
                        "return",
                        "escape",
                        "left",
                        "right",
                        "enter",
                    ):
                        channel.presses.put(name)
        while True:
            try:
                kind, payload = channel.messages.get_nowait()
            except queue.Empty:
                break
            if kind == "quit":
                pygame.display.quit()
                return
            if kind == "course":
                path = make_path(payload["path"], **payload["params"])
                scene = Scene.for_path(path, size_px, payload["gates"])
                trail.clear()
            elif kind == "hud":
                hud.update(payload)
            elif kind == "clear_trail":
                trail.clear()
            elif kind == "screenshot":
                _draw(screen, scene, _frame_from(channel.snapshot(), hud, trail))
                pygame.image.save(screen, payload["path"])
                channel.presses.put("screenshot_saved")
        state = channel.snapshot()
        if state["has_origin"] > 0.5 and state["seq"] != last_seq:
            last_seq = state["seq"]
            point = (state["north_m"], state["east_m"])
            if not trail or trail[-1] != point:
                trail.append(point)
        frame = _frame_from(state, hud, trail)
        frame.fps = channel.fps.value
        _draw(screen, scene, frame)
        pygame.display.flip()
        clock.tick(MAX_FPS)
        channel.frames.value += 1
        fps_frames += 1
        now = time.monotonic()
        if now - fps_window_start >= 1.0:
            channel.fps.value = fps_frames / (now - fps_window_start)
            fps_window_start, fps_frames = now, 0
            if os.getppid() != parent:
                return


def _draw(screen: Any, scene: Scene | None, frame: Frame) -> None:
    if scene is None:
        screen.fill(BACKGROUND)
        _draw_hud(screen, frame)
    else:
        draw_frame(screen, scene, frame)


class ViewProcess:
    """The window in its own (spawned) process."""

    def __init__(
        self, channel: Any, size_px: tuple[int, int] = (900, 700), title: str = ""
    ) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        self.channel = channel
        self.process = ctx.Process(
            target=run_view,
            args=(channel, size_px, title or "teleopd study"),
            name="teleopd-study-view",
            daemon=True,
        )
        self.process.start()

    def screenshot(self, path: str, timeout_s: float = 10.0) -> bool:
        """Save the window as a PNG (True once written)."""
        self.channel.send("screenshot", path=str(path))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if "screenshot_saved" in self.channel.take_presses():
                return True
            time.sleep(0.02)
        return False

    def stop(self) -> None:
        """Close the window."""
        self.channel.send("quit")
        self.process.join(timeout=3.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=1.0)
