"""A desk for the study's window: a real X server (Xvfb), key events through the X server
(xdotool, as a keyboard's), and screenshots of the window read back as pixels. Without the
tools the tests skip, saying which are missing.

A screenshot is ImageMagick's ``import`` of the X server's root window cut to the study
window's rectangle (from ``xwininfo``): the root always exists, while ``import -window ID`` of a
window that has just closed (the study ends after its last rating) says "no window with
specified ID exists" and then waits for a mouse click to choose another, for ever. Xvfb has no
window manager and no compositor, so the root's pixels in that rectangle are the window's."""

from __future__ import annotations

import io
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from lab.study.view import (
    DIM_COLOUR,
    GATE_COLOUR,
    HUD_HEIGHT_PX,
    PATH_COLOUR,
    RATING_PANEL_PX,
    START_COLOUR,
    TEXT_COLOUR,
    VEHICLE_COLOUR,
)

REPO = Path(__file__).resolve().parents[2]
TOOLS = ("Xvfb", "xdotool", "import", "xwininfo")
WINDOW_PX = (900, 700)


def missing_tools() -> list[str]:
    """The desk's tools this machine lacks."""
    return [t for t in TOOLS if shutil.which(t) is None]


def _read_line(fd: int, timeout_s: float) -> str:
    """One line from ``fd`` (without its newline; what came, at EOF or after ``timeout_s``).

    Xvfb writes its display number and the newline in two writes, and a write to a pipe whose
    reader has closed it is fatal to it ("Cannot write display number"): the reader closes the
    pipe only after the whole line."""
    data = b""
    end = time.monotonic() + timeout_s
    while not data.endswith(b"\n") and (left := end - time.monotonic()) > 0:
        ready, _, _ = select.select([fd], [], [], left)
        chunk = os.read(fd, 32) if ready else b""
        if not chunk:
            break
        data += chunk
    return data.decode(errors="replace").strip()


class XServer:
    """An Xvfb on a free display number (``-displayfd``)."""

    def __init__(self) -> None:
        read_fd, write_fd = os.pipe()
        self.proc = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "1100x800x24", "-nolisten",
             "tcp"],
            pass_fds=(write_fd,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        os.close(write_fd)
        try:
            number = _read_line(read_fd, 30.0)
        finally:
            os.close(read_fd)
        if not number.isdigit():
            self.close()
            pytest.fail(f"Xvfb did not start within 30 s (it said {number!r})")
        self.display = f":{number}"

    def env(self) -> dict[str, str]:
        """An environment whose windows open on this server (SDL's x11 driver)."""
        env = {**os.environ, "DISPLAY": self.display, "SDL_AUDIODRIVER": "dummy"}
        env.pop("SDL_VIDEODRIVER", None)
        return env

    def close(self) -> None:
        """Stop the server."""
        self.proc.terminate()
        try:
            self.proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5.0)


class Study:
    """`teleopd study` in its own session on the X server, its terminal read line by line."""

    def __init__(self, x: XServer, *args: str) -> None:
        self.x = x
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "daemon.cli", "study", *args],
            cwd=REPO, env=x.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        self.lines: list[tuple[float, str]] = []
        self.out = ""
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.window = ""
        #: the window's rectangle on the screen, as ImageMagick's -crop takes it (WxH+X+Y)
        self.rect = ""

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append((time.monotonic(), line.rstrip()))

    @property
    def terminal(self) -> str:
        """Everything the study said on stderr so far."""
        return "\n".join(line for _, line in self.lines)

    def wait_line(self, text: str, timeout_s: float, since: int = 0) -> float:
        """The time the study said ``text`` (after line ``since``); fails after ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for t, line in self.lines[since:]:
                if text in line:
                    return t
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        pytest.fail(f"the study never said {text!r} in {timeout_s} s:\n{self.terminal[-3000:]}")

    def find_window(self, timeout_s: float = 60.0) -> str:
        """The study window's X id (from the window tree: SDL names it after mapping it)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            tree = subprocess.run(
                ["xwininfo", "-root", "-tree"], env=self.x.env(), capture_output=True, text=True
            ).stdout
            found = re.search(r"(0x[0-9a-f]+) \"teleopd study", tree)
            if found:
                self.window = str(int(found.group(1), 16))
                self.rect = self._rect()
                self.xdotool("windowfocus", self.window)
                return self.window
            if self.x.proc.poll() is not None:
                pytest.fail(f"Xvfb exited ({self.x.proc.returncode}) before the study's window")
            time.sleep(0.2)
        pytest.fail(f"no study window in {timeout_s} s:\n{self.terminal[-2000:]}")

    def _rect(self) -> str:
        """The window's rectangle on the screen (it never moves: Xvfb has no window manager)."""
        info = subprocess.run(
            ["xwininfo", "-id", self.window], env=self.x.env(), capture_output=True, text=True,
            check=True, timeout=10,
        ).stdout  # fmt: skip
        field = {
            k.strip(): v.strip() for k, _, v in (ln.partition(":") for ln in info.splitlines())
        }
        x, y = field["Absolute upper-left X"], field["Absolute upper-left Y"]
        return f"{field['Width']}x{field['Height']}+{x}+{y}"

    # ------------------------------------------------------------ keys
    def xdotool(self, *args: str) -> None:
        """One xdotool command on the study's display."""
        subprocess.run(["xdotool", *args], env=self.x.env(), check=True, timeout=10)

    def hold(self, key: str, seconds: float) -> None:
        """Hold ``key`` down for ``seconds`` (X key names: space, Up, Right, Escape, ...)."""
        self.xdotool("keydown", key)
        try:
            time.sleep(seconds)
        finally:
            self.xdotool("keyup", key)

    def press(self, *keys: str) -> None:
        """Press and release each key in turn."""
        for key in keys:
            self.xdotool("key", "--delay", "60", key)

    # ------------------------------------------------------------ pixels
    def shot(self) -> np.ndarray:
        """The window as pixels, indexed [x, y] -> (r, g, b) (the screen's pixels in the
        window's rectangle: see the module docstring); fails once the study has ended."""
        import pygame

        if self.proc.poll() is not None:
            pytest.fail(
                f"the study ended ({self.proc.returncode}) and its window with it:\n"
                f"{self.terminal[-2000:]}"
            )
        png = subprocess.run(
            ["import", "-silent", "-window", "root", "-crop", self.rect, "+repage", "png:-"],
            env=self.x.env(), capture_output=True, check=True, timeout=10,
        ).stdout  # fmt: skip
        return pygame.surfarray.array3d(pygame.image.load(io.BytesIO(png), "shot.png"))

    def until(
        self, seen: Callable[[np.ndarray], bool], timeout_s: float, what: str
    ) -> tuple[float, np.ndarray]:
        """Screenshots until ``seen(pixels)``; the time and the pixels (fails after
        ``timeout_s``, saying ``what`` was not drawn)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                pytest.fail(f"the study ended ({self.proc.returncode}) before {what} was drawn:"
                            f"\n{self.terminal[-2000:]}")  # fmt: skip
            img = self.shot()
            t = time.monotonic()
            if seen(img):
                return t, img
            time.sleep(0.1)
        pytest.fail(f"{what} was not drawn in {timeout_s} s:\n{self.terminal[-2000:]}")

    def kill(self) -> None:
        """SIGKILL the study's whole session (the study, its window, its mock)."""
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)
        self._close()

    def finish(self, timeout_s: float) -> int:
        """The exit code (killing the session if it has not ended in ``timeout_s``)."""
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"the study did not end in {timeout_s} s:\n{self.terminal[-3000:]}")
        self.out = self.proc.stdout.read()
        self._close()
        return self.proc.returncode

    def _close(self) -> None:
        self._reader.join(10.0)
        self.proc.stdout.close()
        self.proc.stderr.close()


# ---------------------------------------------------------------- what the window shows
def count(img: np.ndarray, colour: tuple[int, int, int], box: Any = None) -> int:
    """Pixels of exactly ``colour`` (inside ``box`` = (x0, y0, x1, y1))."""
    if box is not None:
        x0, y0, x1, y1 = box
        img = img[x0:x1, y0:y1]
    return int(np.count_nonzero(np.all(img == np.array(colour, dtype=img.dtype), axis=-1)))


def _header(img: np.ndarray) -> tuple[int, int, int, int]:
    w = img.shape[0]
    return (w // 2 - 170, 4, w // 2 + 170, 34)


def header_is(img: np.ndarray, colour: tuple[int, int, int]) -> bool:
    """The header's state word is drawn in ``colour``."""
    return count(img, colour, _header(img)) > 25


def rating_up(img: np.ndarray) -> bool:
    """The rating panel's frame is drawn (its top edge)."""
    w, h = img.shape[:2]
    pw, ph = RATING_PANEL_PX
    top = h // 2 - ph // 2
    return count(img, GATE_COLOUR, (w // 2 - pw // 2 + 4, top, w // 2 + pw // 2 - 4, top + 2)) > pw


def banner_drawn(img: np.ndarray) -> bool:
    """The banner line near the bottom holds text."""
    w, h = img.shape[:2]
    return count(img, TEXT_COLOUR, (100, h - 112, w - 100, h - 76)) > 40


def ready_prompt(img: np.ndarray) -> bool:
    """ "READY: hold engage" in the header and the banner's prompt below."""
    return header_is(img, GATE_COLOUR) and banner_drawn(img) and not rating_up(img)


def engaged(img: np.ndarray) -> bool:
    """ "ENGAGED" in the header."""
    return header_is(img, START_COLOUR)


def resting(img: np.ndarray) -> bool:
    """ "REST" in the header and the countdown in the banner."""
    return header_is(img, DIM_COLOUR) and banner_drawn(img) and not rating_up(img)


def study_done(img: np.ndarray) -> bool:
    """The done screen, after the last rating and before the window closes: the rest's pixels
    (a dim header, a banner, no rating), since the header's word and the banner's text are not
    read; after a sitting's last trial nothing but the done screen draws them."""
    return resting(img)


def vehicle_drawn(img: np.ndarray) -> bool:
    """The vehicle's arrowhead is in the picture."""
    return count(img, VEHICLE_COLOUR, (0, HUD_HEIGHT_PX, img.shape[0], img.shape[1])) > 30


def course_width_px(img: np.ndarray) -> int:
    """The drawn course's width (its colour's extent across the picture)."""
    where = np.argwhere(np.all(img[:, HUD_HEIGHT_PX:] == np.array(PATH_COLOUR), axis=-1))
    return 0 if where.size == 0 else int(where[:, 0].max() - where[:, 0].min())
