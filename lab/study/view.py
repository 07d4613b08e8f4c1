"""The study's live view: the course from above, the vehicle, its trail and a head-up display.

``Scene`` places the course (reference path, gates across it, the start line) in the window,
north up, east right, scaled to fit; ``lab.study.camera`` widens that view smoothly when the
vehicle nears the picture's edge (``Scene.viewed``), and past the widest view an arrow at the
edge points at the vehicle with its distance from the course. ``draw_frame(surface, scene,
frame)`` draws one frame from plain data (pure drawing: the view test renders one onto a
surface and checks pixels).

The header says the phase of the trial the runner is in (``PHASES``: taking off, preparing,
ready, flying, landing, rating, rest), so "ENGAGED" shows only while the person flies.
``run_view`` is the window's own process (see ``lab.study.channel`` for why a process): it
reads the shared vehicle state whenever it draws, at the display's rate (capped at
``MAX_FPS``), forwards the keys, and never talks to the control loop otherwise.

The person is blind to the condition: the HUD shows "trial n of N" and never the condition's
name, unless the operator started the study with ``--show-condition``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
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
ARROW_COLOUR = (255, 140, 40)
#: the header's word and colour per phase (``flying`` shows the daemon's engaged state instead)
PHASES = {
    "taking off": ("TAKING OFF", TEXT_COLOUR),
    "preparing": ("PREPARING", TEXT_COLOUR),
    "ready": ("READY: hold engage", GATE_COLOUR),
    "landing": ("LANDING", GATE_COLOUR),
    "rating": ("RATING", GATE_COLOUR),
    "rest": ("REST", DIM_COLOUR),
    "done": ("DONE", DIM_COLOUR),
}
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

    def viewed(self, camera: Any) -> Scene:
        """This scene as ``camera`` (``lab.study.camera.Camera``) looks at it."""
        if camera is None:
            return self
        return dataclasses.replace(
            self, centre_ne_m=camera.centre_ne_m.copy(), scale_px_m=camera.scale_px_m
        )

    def camera(self) -> Any:
        """A camera whose home view is this scene's fit."""
        from lab.study.camera import Camera

        w, h = self.size_px
        return Camera(
            (float(self.centre_ne_m[0]), float(self.centre_ne_m[1])),
            self.scale_px_m,
            (w, h - HUD_HEIGHT_PX),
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
    #: the runner's phase (``PHASES`` or "flying"; "" before the first trial)
    phase: str = ""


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


_course_cache: dict[tuple, Any] = {}


def _course_surface(scene: Scene, like: Any) -> Any:
    """The still part of every frame (background, course, gates, start line), drawn once per
    scene: redrawing a thick polyline of hundreds of points each frame is most of a frame's
    cost in software rendering, CPU taken from the control loop on a small computer."""
    import pygame

    key = (
        id(scene.points_ne_m),
        float(scene.centre_ne_m[0]),
        float(scene.centre_ne_m[1]),
        scene.scale_px_m,
        like.get_size(),
    )
    cached = _course_cache.get(key)
    if cached is not None:
        return cached
    surf = pygame.Surface(like.get_size())
    surf.fill(BACKGROUND)
    pts = [scene.to_screen(n, e) for n, e in scene.points_ne_m]
    if len(pts) > 1:
        pygame.draw.lines(surf, PATH_COLOUR, scene.closed, pts, 3)
    for k, (a, b) in enumerate(scene.gates_ne_m):
        colour = START_COLOUR if k == 0 else GATE_COLOUR
        pygame.draw.line(surf, colour, scene.to_screen(*a), scene.to_screen(*b), 4 if k else 5)
    _course_cache.clear()
    _course_cache[key] = surf
    return surf


def draw_frame(surface: Any, scene: Scene, frame: Frame) -> None:
    """Draw one frame: course, gates, start line, trail, vehicle, HUD."""
    import pygame

    surface.blit(_course_surface(scene, surface), (0, 0))
    trail = [scene.to_screen(n, e) for n, e in frame.trail_ne_m]
    if len(trail) > 1:
        pygame.draw.lines(surface, TRAIL_COLOUR, False, trail, 1)
    if frame.has_vehicle:
        x, y = scene.to_screen(frame.north_m, frame.east_m)
        w, h = surface.get_size()
        if 0 <= x < w and HUD_HEIGHT_PX <= y < h:
            pygame.draw.polygon(surface, VEHICLE_COLOUR, vehicle_polygon(scene, frame))
        else:
            _draw_edge_arrow(surface, scene, frame, (x, y))
    _draw_hud(surface, frame)


def _draw_edge_arrow(surface: Any, scene: Scene, frame: Frame, at_px: tuple[int, int]) -> None:
    """The vehicle is off the picture: an arrow at the edge towards it, with its distance from
    the course."""
    import pygame

    from lab.study.camera import distance_to_course_m, edge_arrow

    w, h = surface.get_size()
    (x, y), angle = edge_arrow((w, h - HUD_HEIGHT_PX), HUD_HEIGHT_PX, at_px)
    fx, fy = math.cos(angle), math.sin(angle)
    rx, ry = -fy, fx
    size = 18.0
    tip = (x + fx * size, y + fy * size)
    left = (x - fx * size * 0.5 + rx * size * 0.7, y - fy * size * 0.5 + ry * size * 0.7)
    right = (x - fx * size * 0.5 - rx * size * 0.7, y - fy * size * 0.5 - ry * size * 0.7)
    pygame.draw.polygon(surface, ARROW_COLOUR, [tip, left, right])
    away_m = distance_to_course_m(scene.points_ne_m, (frame.north_m, frame.east_m))
    label = _get_fonts().text(f"{away_m:.1f} m", False, ARROW_COLOUR)
    lx = min(max(x - fx * 34 - label.get_width() / 2, 4), w - label.get_width() - 4)
    ly = min(max(y - fy * 34 - label.get_height() / 2, HUD_HEIGHT_PX + 4), h - 24)
    surface.blit(label, (int(lx), int(ly)))


def _draw_hud(surface: Any, frame: Frame) -> None:
    import pygame

    fonts = _get_fonts()
    w, h = surface.get_size()
    pygame.draw.rect(surface, (30, 35, 44), (0, 0, w, HUD_HEIGHT_PX))
    surface.blit(fonts.text(frame.trial_text, False, TEXT_COLOUR), (12, 10))
    surface.blit(fonts.text(frame.lap_text, False, TEXT_COLOUR), (12, 38))
    state, colour = header_state(frame)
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
    if frame.fps:  # right-aligned: "61 fps" is wider than a fixed 40 px from the edge
        fps = fonts.text(f"{frame.fps:.0f} fps", False, DIM_COLOUR)
        surface.blit(fps, (w - fps.get_width() - 8, h - 22))
    if frame.banner:
        text = fonts.text(frame.banner, True, TEXT_COLOUR)
        surface.blit(text, (w // 2 - text.get_width() // 2, h - 110))
    if frame.sub_banner:
        text = fonts.text(frame.sub_banner, False, DIM_COLOUR)
        surface.blit(text, (w // 2 - text.get_width() // 2, h - 72))
    if frame.rating is not None:
        _draw_rating(surface, frame.rating)


def header_state(frame: Frame) -> tuple[str, tuple[int, int, int]]:
    """The header's state word: the runner's phase, and only while flying the daemon's engaged
    state (a landing vehicle's last offboard tick never reads "ENGAGED")."""
    if frame.phase in PHASES:
        return PHASES[frame.phase]
    if frame.phase == "flying" and frame.engaged:
        return "ENGAGED", START_COLOUR
    return "not engaged", DIM_COLOUR


#: the rating panel: its size and the cursor boxes' pitch (pixels)
RATING_PANEL_PX = (600, 250)
RATING_BOX_PX = 52


def _draw_rating(surface: Any, rating: dict[str, Any]) -> None:
    import pygame

    fonts = _get_fonts()
    w, h = surface.get_size()
    pw, ph = RATING_PANEL_PX
    panel = pygame.Rect(w // 2 - pw // 2, h // 2 - ph // 2, pw, ph)
    pygame.draw.rect(surface, (40, 46, 58), panel)
    pygame.draw.rect(surface, GATE_COLOUR, panel, 2)
    which = fonts.text(rating.get("which", ""), False, DIM_COLOUR)
    surface.blit(which, (panel.centerx - which.get_width() // 2, panel.top + 10))
    q = fonts.text(rating["question"], True, TEXT_COLOUR)
    surface.blit(q, (panel.centerx - q.get_width() // 2, panel.top + 32))
    cursor = int(rating["cursor"])
    left = panel.centerx - (7 * RATING_BOX_PX - 8) // 2
    top = panel.top + 80
    for v in range(1, 8):
        r = pygame.Rect(left + (v - 1) * RATING_BOX_PX, top, RATING_BOX_PX - 8, RATING_BOX_PX - 8)
        pygame.draw.rect(
            surface, GATE_COLOUR if v == cursor else DIM_COLOUR, r, 0 if v == cursor else 2
        )
        t = fonts.text(str(v), True, BACKGROUND if v == cursor else TEXT_COLOUR)
        surface.blit(t, (r.centerx - t.get_width() // 2, r.centery - t.get_height() // 2))
    low = fonts.text(rating.get("low", ""), False, DIM_COLOUR)
    high = fonts.text(rating.get("high", ""), False, DIM_COLOUR)
    surface.blit(low, (left, top + RATING_BOX_PX))
    surface.blit(high, (left + 7 * RATING_BOX_PX - 8 - high.get_width(), top + RATING_BOX_PX))
    for k, line in enumerate(rating.get("hints", ())):
        hint = fonts.text(line, False, TEXT_COLOUR if k == 0 else DIM_COLOUR)
        surface.blit(hint, (panel.centerx - hint.get_width() // 2, panel.bottom - 56 + 24 * k))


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
        phase=hud.get("phase", ""),
    )


#: the key names the window forwards as presses (the prompts between trials read them)
PRESS_KEYS = frozenset(
    ("1", "2", "3", "4", "5", "6", "7", "return", "enter", "escape", "left", "right")
)


@dataclass
class _Window:
    """The window process's own state: the scene, its camera, the HUD text, the trail."""

    scene: Scene | None = None
    camera: Any = None
    hud: dict[str, Any] = field(default_factory=dict)
    trail: deque = field(default_factory=lambda: deque(maxlen=TRAIL_POINTS))
    last_seq: float = -1.0

    def frame(self, state: dict[str, float]) -> Frame:
        """The frame of this state (the trail grows by the newest position)."""
        if state["has_origin"] > 0.5 and state["seq"] != self.last_seq:
            self.last_seq = state["seq"]
            point = (state["north_m"], state["east_m"])
            if not self.trail or self.trail[-1] != point:
                self.trail.append(point)
        return _frame_from(state, self.hud, self.trail)

    def look(self, frame: Frame, dt_s: float) -> Scene | None:
        """Move the camera one frame towards the vehicle; the scene as it sees it."""
        if self.scene is None:
            return None
        at = (frame.north_m, frame.east_m) if frame.has_vehicle else None
        self.camera.update(at, dt_s)
        return self.scene.viewed(self.camera)


def _forward_events(pygame: Any, channel: Any, keys: list[int]) -> None:
    """Key states into the shared array, presses (and closing the window) into the queue."""
    for ev in pygame.event.get():
        if ev.type == pygame.QUIT:
            channel.presses.put("quit")
        elif ev.type in (pygame.KEYDOWN, pygame.KEYUP):
            down = ev.type == pygame.KEYDOWN
            if ev.key in keys:
                channel.keys[keys.index(ev.key)] = 1 if down else 0
            if down and (name := pygame.key.name(ev.key)) in PRESS_KEYS:
                channel.presses.put(name)


def _take_messages(pygame: Any, channel: Any, screen: Any, win: _Window, size_px: Any) -> bool:
    """The control side's rare messages; False once told to quit."""
    import queue

    from sim.paths import make_path

    while True:
        try:
            kind, payload = channel.messages.get_nowait()
        except queue.Empty:
            return True
        if kind == "quit":
            return False
        if kind == "course":
            path = make_path(payload["path"], **payload["params"])
            win.scene = Scene.for_path(path, size_px, payload["gates"])
            win.camera = win.scene.camera()
            win.trail.clear()
        elif kind == "hud":
            win.hud.update(payload)
        elif kind == "clear_trail":
            win.trail.clear()
        elif kind == "screenshot":
            frame = win.frame(channel.snapshot())
            _draw(screen, win.look(frame, 0.0), frame)
            # written aside, then renamed: the caller waits for the file, whole
            final = Path(payload["path"])
            partial = final.with_name(f".{final.stem}.partial{final.suffix or '.png'}")
            pygame.image.save(screen, str(partial))
            os.replace(partial, final)


def run_view(channel: Any, size_px: tuple[int, int], title: str) -> None:
    """The window's process: draw at the display's rate from the shared state until told to
    quit (or the parent goes away)."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    with contextlib.suppress(OSError):
        os.nice(VIEW_NICE)  # the window yields the CPU to the control loop, never the reverse
    import pygame

    pygame.display.init()
    screen = pygame.display.set_mode(size_px)
    pygame.display.set_caption(title)
    keys = [getattr(pygame, n) for n in _KEYMAP_NAMES]
    win = _Window()
    clock = pygame.time.Clock()
    parent = os.getppid()
    fps_window_start, fps_frames = time.monotonic(), 0
    last_frame_s = time.monotonic()
    while True:
        _forward_events(pygame, channel, keys)
        if not _take_messages(pygame, channel, screen, win, size_px):
            pygame.display.quit()
            return
        frame = win.frame(channel.snapshot())
        frame.fps = channel.fps.value
        now = time.monotonic()
        _draw(screen, win.look(frame, now - last_frame_s), frame)
        last_frame_s = now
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
        """Save the window as a PNG (True once written; False at once if the window's process
        has ended, e.g. closed at the end of the sitting, or after ``timeout_s``)."""
        target = Path(path)
        target.unlink(missing_ok=True)
        self.channel.send("screenshot", path=str(target))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if target.exists():  # (the presses' queue belongs to the prompts: not used here)
                return True
            if not self.process.is_alive():
                return target.exists()
            time.sleep(0.02)
        return False

    def stop(self) -> None:
        """Close the window."""
        self.channel.send("quit")
        self.process.join(timeout=3.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=1.0)
