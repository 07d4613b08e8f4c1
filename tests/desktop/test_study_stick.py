"""The study with a person at a stick: an SDL virtual joystick read by the daemon's own joystick
reader in person mode (no simulated pilot, no simulated rater). The test is the person: it holds
the engage button to start, moves the stick, answers the ratings by the stick (yaw pulses move
the cursor, the held engage button answers), and reads the window back by pixels (the window's
own screenshot). The window opens on the desk's X server (SDL's x11 driver in the window's
process; this process keeps the dummy driver for the virtual stick). Two trials of one engine
condition: the second continues the first's engine (``trials.carry_state``)."""

from __future__ import annotations

import asyncio
import json
import subprocess
import time
from pathlib import Path

import pygame
import pytest

from daemon.config import SIM_CONFIG_PATH
from lab.study.folder import StudyFolder
from lab.study.order import trial_plan
from lab.study.runner import Options, StudySession
from lab.study.sticks import inverse_shaping
from lab.study.studyfile import load_study
from lab.virtualstick import VirtualJoystick
from tests.desktop.desk import XServer, engaged, rating_up, ready_prompt, study_done

pytestmark = [pytest.mark.desktop]
STICK = "teleopd desk stick"


class Person:
    """The test's hands on the virtual stick, and its eyes on the window."""

    def __init__(self, session: StudySession, tmp_path: Path) -> None:
        self.session = session
        self.cfg = session.base.joystick
        self.stick = VirtualJoystick(naxes=4, nbuttons=4, name=STICK)
        self.shots = tmp_path
        self.n = 0

    def move(self, speed: float = 0.0, yaw: float = 0.0, climb: float = 0.0) -> None:
        for spec, value in zip(self.cfg.axes, (speed, yaw, climb), strict=True):
            self.stick.set_axis(spec.axis, inverse_shaping(value, spec.invert, spec.deadzone,
                                                           spec.expo))  # fmt: skip

    async def hold_engage(self, seconds: float = 1.2) -> None:
        self.stick.set_button(self.cfg.engage_button, True)
        await asyncio.sleep(seconds)
        self.stick.set_button(self.cfg.engage_button, False)

    async def look(self) -> object:
        while self.session.view is None:
            await asyncio.sleep(0.1)
        self.n += 1
        path = self.shots / f"shot-{self.n}.png"
        assert await asyncio.to_thread(self.session.view.screenshot, str(path), 10.0)
        return pygame.surfarray.array3d(pygame.image.load(str(path)))

    async def until(self, seen, timeout_s: float, what: str) -> float:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if seen(await self.look()):
                return time.monotonic()
            await asyncio.sleep(0.1)
        pytest.fail(f"{what} was not drawn in {timeout_s} s")

    async def pulse_yaw(self, direction: float, times: int) -> None:
        for _ in range(times):
            self.move(yaw=0.9 * direction)
            await asyncio.sleep(0.25)
            self.move()
            await asyncio.sleep(0.25)

    async def fly(self, trials: int) -> None:
        """Fly and rate ``trials`` trials. After the last one's answers the window says the study
        is done and closes: the test then waits for the sitting."""
        for number in range(1, trials + 1):
            await self.until(ready_prompt, 120, "the ready prompt")
            if number == 1:  # the window drawing it is a real one, on the X server
                tree = await asyncio.to_thread(
                    subprocess.run, ["xwininfo", "-root", "-tree"], capture_output=True,
                    text=True, timeout=10,
                )  # fmt: skip
                assert '"teleopd study: stick"' in tree.stdout, tree.stdout + tree.stderr
            for _ in range(5):
                await self.hold_engage()
                try:
                    await self.until(engaged, 4.0, "ENGAGED")
                    break
                except pytest.fail.Exception:
                    continue
            self.move(speed=0.6, yaw=0.3)
            await asyncio.sleep(2.0)
            self.move()
            ended = await self.until(lambda img: not engaged(img), 20, "the trial's end")
            rated = await self.until(rating_up, 12, "the rating screen")
            assert rated - ended <= 10.0
            await self.pulse_yaw(+1.0, 2)  # 4 -> 6
            await self.hold_engage()
            await asyncio.sleep(0.4)
            await self.pulse_yaw(-1.0, 2)  # 4 -> 2
            await self.hold_engage()
            if number < trials:
                await self.until(lambda img: not rating_up(img), 5, "the rating screen's end")
            else:  # the window says the study is done, then closes by itself
                await self.until(study_done, 5, "the study's done screen")


async def test_a_person_at_a_stick_holds_engage_and_rates_by_the_stick(
    tmp_path: Path, xserver: XServer, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = tmp_path / "daemon.yaml"
    config.write_text(
        Path(SIM_CONFIG_PATH)
        .read_text()
        .replace("  device: 0\n  mapping: auto\n", f"  device: {STICK}\n  mapping: raw\n")
    )
    study_file = tmp_path / "study.yaml"
    study_file.write_text(f"""\
study: {{name: stick, seed: 4}}
course: {{path: circle, params: {{radius_m: 0.5}}, laps: 1, time_limit_s: 6.0, gates: 3}}
conditions: [adaptive]
trials: {{per_condition: 2, practice: 0, rest_s: 1.0}}
vehicle: {{takeoff_alt_m: 1.0}}
daemon: {{config: {config}}}
""")
    study, text = load_study(study_file)
    header = {"study": "stick", "participant": "S01", "participant_index": 0, "pilot": "person",
              "conditions": ["adaptive"], "blind": True, "carry_state": True}  # fmt: skip
    folder = StudyFolder.create(tmp_path / "S01", text, trial_plan(study, 0), header)
    session = StudySession(study, folder, Options(pilot="person", quiet=True))
    person = Person(session, tmp_path)  # (its virtual stick starts SDL here on the dummy driver)
    # the window's process is spawned with this environment: its window on the X server
    monkeypatch.setenv("DISPLAY", xserver.display)
    monkeypatch.delenv("SDL_VIDEODRIVER", raising=False)
    try:
        sitting = asyncio.create_task(session.run())
        hands = asyncio.create_task(person.fly(2))
        done, _ = await asyncio.wait({sitting, hands}, timeout=240,
                                     return_when=asyncio.FIRST_EXCEPTION)  # fmt: skip
        for task in done:
            task.result()  # a failed check surfaces here
        assert await asyncio.wait_for(sitting, 60) == "done"
    finally:
        session.interrupt.set()
        person.stick.detach()
    manifest = json.loads((tmp_path / "S01" / "manifest.json").read_text())
    assert [t["status"] for t in manifest["trials"]] == ["complete"] * 2
    first, second = (
        json.loads((tmp_path / "S01" / t["dir"] / "trial.json").read_text())
        for t in manifest["trials"]
    )
    for info in (first, second):
        assert info["ratings"] == {"smooth": 6, "in_control": 2}  # answered by the stick
        assert info["pilot"] == "person" and info["landed"] is True
    assert first["engine_state_from"] is None and second["engine_state_from"] == "trial-001"
