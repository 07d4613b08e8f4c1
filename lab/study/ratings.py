"""The ratings after a trial: 1-7 "smooth" and "in control", entered with the stick or the keys.

``RatingPrompt`` is the pure logic: the cursor starts at 4; a yaw deflection past
``STEP_AT`` (then back inside ``REARM_AT``) moves it one step, the engage button (held, as to
engage) confirms; keys 1-7 set it, left/right move it, Enter confirms. ``SimulatedRater``
is ``--pilot sim``'s participant: it answers a seeded 1-7 (a simulated person's rating is
made up, and labelled so in the manifest) by moving the same virtual stick.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

QUESTIONS = {
    "smooth": "How smooth did it fly?  1 rough - 7 smooth",
    "in_control": "How in control did you feel?  1 not - 7 fully",
}
STEP_AT = 0.6
REARM_AT = 0.3
RETRY_TICKS = 75  # 1.5 s at the prompt's 50 Hz
HINT = "stick left/right, hold engage to confirm  |  keys 1-7 or arrows, Enter"


@dataclass
class RatingPrompt:
    """One trial's questions, answered in turn."""

    questions: tuple[str, ...] = tuple(QUESTIONS)
    index: int = 0
    cursor: int = 4
    answers: dict[str, int] = field(default_factory=dict)
    _armed: bool = False

    @property
    def done(self) -> bool:
        """Whether every question has its answer."""
        return self.index >= len(self.questions)

    @property
    def question(self) -> str:
        """The current question's key."""
        return self.questions[self.index]

    def view(self) -> dict[str, Any] | None:
        """What the window shows (None once done)."""
        if self.done:
            return None
        return {"question": QUESTIONS[self.question], "cursor": self.cursor, "hint": HINT}

    def _confirm(self) -> None:
        self.answers[self.question] = self.cursor
        self.index += 1
        self.cursor = 4
        self._armed = False

    def on_key(self, name: str) -> None:
        """A key press seen by the window."""
        if self.done:
            return
        if name in {"1", "2", "3", "4", "5", "6", "7"}:
            self.cursor = int(name)
        elif name == "left":
            self.cursor = max(1, self.cursor - 1)
        elif name == "right":
            self.cursor = min(7, self.cursor + 1)
        elif name in ("return", "enter"):
            self._confirm()

    def on_stick(self, sample: Any) -> None:
        """One stick sample (``daemon.joystick.StickSample``)."""
        if self.done:
            return
        yaw = sample.stick[1]
        if abs(yaw) < REARM_AT:
            self._armed = True
        elif self._armed and abs(yaw) > STEP_AT:
            self.cursor = min(7, max(1, self.cursor + (1 if yaw > 0 else -1)))
            self._armed = False
        if "engage" in sample.events:
            self._confirm()


class SimulatedRater:
    """Answers seeded ratings through the virtual stick (``VirtualPilotStick.override``)."""

    def __init__(self, stick: Any, seed: int) -> None:
        self.stick = stick
        self.rng = np.random.default_rng([seed, 7])
        self.targets: dict[int, int] = {}
        self._pressed_for: int | None = None
        self._pressed_tick = 0
        self._tick = 0

    def act(self, prompt: RatingPrompt) -> None:
        """Move the stick one tick towards the answer of the current question."""
        if prompt.done:
            self.stick.override = None
            return
        target = self.targets.setdefault(prompt.index, int(self.rng.integers(1, 8)))
        self._tick += 1
        if prompt.cursor == target:
            self.stick.override = (0.0, 0.0, 0.0)
            # press, and press again if the prompt did not take it (as a person would)
            if self._pressed_for != prompt.index or self._tick - self._pressed_tick > RETRY_TICKS:
                self._pressed_for = prompt.index
                self._pressed_tick = self._tick
                self.stick.press("engage")
            return
        direction = 1.0 if prompt.cursor < target else -1.0
        # a pulse: 4 ticks out, 4 ticks back to centre
        self.stick.override = (0.0, direction if self._tick % 8 < 4 else 0.0, 0.0)
