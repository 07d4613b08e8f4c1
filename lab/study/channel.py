"""What the control process and the window's process share, without either waiting on the other.

The window draws in its own process (``lab.study.view``): drawing in a thread of the control
process would hold the GIL for whole frames (a blit, a text render), and the 50 Hz loop would
wait behind it. Per tick the loop's listener writes about twenty floats into a shared array
(``publish``: a few microseconds, no lock, no system call) under a sequence counter; the window
copies the array whenever it draws and retries a copy taken mid-write (``snapshot``). Rare
things (the course, the trial's HUD text, phases, ratings) go through a queue the loop never
reads; key states come back through a small shared array (``keys``, read by the keyboard stick)
and key presses through a queue (``presses``), which only the study's between-trial prompts read.
"""

from __future__ import annotations

import multiprocessing as mp
import queue
from typing import Any

from lab.study.sticks import N_KEYS

#: ``ViewChannel.state`` layout
FIELDS = (
    "seq",
    "has_origin",
    "north_m",
    "east_m",
    "yaw_rad",
    "engaged",
    "stick_speed",
    "stick_yaw",
    "stick_climb",
    "lap_time_s",
    "laps_done",
    "progress_m",
    "tick",
    "time_left_s",
)
INDEX = {name: i for i, name in enumerate(FIELDS)}


class ViewChannel:
    """Shared state (control -> window), key states and presses (window -> control)."""

    def __init__(self, ctx: Any = None) -> None:
        ctx = ctx or mp.get_context("spawn")
        self.state = ctx.Array("d", len(FIELDS), lock=False)
        self.keys = ctx.Array("b", N_KEYS, lock=False)
        self.fps = ctx.Value("d", 0.0, lock=False)
        self.frames = ctx.Value("q", 0, lock=False)
        self.messages = ctx.Queue()
        self.presses = ctx.Queue()

    # ------------------------------------------------------------ control side
    def publish(self, values: dict[str, float]) -> None:
        """Write per-tick values (names of ``FIELDS``) under the sequence counter."""
        state = self.state
        seq = state[0]
        state[0] = seq + 1.0  # odd: a write is in progress
        for name, value in values.items():
            state[INDEX[name]] = value
        state[0] = seq + 2.0

    def send(self, kind: str, **payload: Any) -> None:
        """A rare message to the window (course, hud, phase, rating, screenshot, quit)."""
        self.messages.put((kind, payload))

    def take_presses(self) -> list[str]:
        """Key presses the window saw since the last call (digits, enter, escape, quit)."""
        out = []
        while True:
            try:
                out.append(self.presses.get_nowait())
            except queue.Empty:
                return out

    # ------------------------------------------------------------ window side
    def snapshot(self) -> dict[str, float]:
        """A consistent copy of the state (retried if it was taken during a write)."""
        state = self.state
        for _ in range(100):
            before = state[0]
            values = state[:]
            if before == values[0] and int(before) % 2 == 0:
                return dict(zip(FIELDS, values, strict=True))
        return dict(zip(FIELDS, values, strict=True))
