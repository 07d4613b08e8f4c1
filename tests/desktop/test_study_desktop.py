"""The study as a person flies it, on a real X server: Xvfb, the window drawn by SDL's x11
driver, the keys pressed through the X server by xdotool, the window read back by pixels.

A study of two conditions, one trial each: hold space to engage, fly with the arrows (the
first trial overshoots the course, and the view must zoom out and keep the vehicle in the
picture), answer the ratings with keys; the rating screen is up within 10 s of each trial's end
and the rest countdown is drawn between trials. The run is killed in its last trial and resumed;
the resumed study exits 0 with every file of the folder written. A third run is stopped with
Escape. (A condition's engine carried from trial to trial is the stick test's.)
`make test-desktop` (left out of `make test`; .ci/run runs it as its own tier)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from tests.desktop.desk import (
    Study,
    banner_drawn,
    course_width_px,
    engaged,
    rating_up,
    ready_prompt,
    resting,
    study_done,
    vehicle_drawn,
)

pytestmark = [pytest.mark.desktop]

STUDY = """\
study: {name: desk, seed: 11}
course: {path: lemniscate, params: {a_m: 0.95}, laps: 1, time_limit_s: 8.0, gates: 4}
conditions: [raw, adaptive]
trials: {per_condition: 1, practice: 0, rest_s: 3.0}
ratings: {enabled: true}
vehicle: {takeoff_alt_m: 1.0}
"""
TRIALS = 2
#: the answers typed after every trial: smooth, in control
ANSWERS = ("5", "3")


@pytest.fixture
def start(xserver):
    """Start `teleopd study ARGS` on the X server; any still running at the end is killed."""
    started: list[Study] = []

    def study(*args: str) -> Study:
        started.append(Study(xserver, *args))
        return started[-1]

    yield study
    for running in started:
        if running.proc.poll() is None:
            running.kill()


def _engage(study: Study) -> float:
    """Hold space until the header says ENGAGED; the time it did."""
    for _ in range(6):
        study.hold("space", 1.4)
        end = time.monotonic() + 4.0
        while time.monotonic() < end:
            if engaged(study.shot()):
                return time.monotonic()
            time.sleep(0.1)
    pytest.fail(f"holding space never engaged:\n{study.terminal[-2000:]}")


def _fly_trial(
    study: Study, number: int, overshoot: bool, kill: bool = False, last: bool = False
) -> None:
    """One trial flown by keys; checks what the window draws on the way. After the ``last``
    trial's answers the window says the study is done and closes: the caller waits for its exit."""
    since = len(study.lines)
    study.wait_line(f"trial {number} of {TRIALS}: taking off", 120, since)
    _, ready = study.until(ready_prompt, 90, f"trial {number}'s ready prompt")
    home_width = course_width_px(ready)
    _engage(study)
    if kill:
        study.hold("Up", 1.0)
        study.kill()
        return
    if overshoot:
        # full forward stick out of the course's box: the view widens and keeps the vehicle
        study.xdotool("keydown", "Up")
        try:
            time.sleep(2.5)
            _, wide = study.until(
                lambda img: vehicle_drawn(img) and course_width_px(img) < 0.9 * home_width,
                3.0, "the vehicle in a zoomed-out view",
            )  # fmt: skip
        finally:
            study.xdotool("keyup", "Up")
        study.hold("Down", 2.0)
    else:
        study.hold("Up", 1.0)
        study.hold("Right", 0.6)
    ended, _ = study.until(lambda img: not engaged(img), 20, f"the end of trial {number}")
    rated, _ = study.until(rating_up, 12, f"trial {number}'s rating screen")
    assert rated - ended <= 10.0, f"the rating screen came {rated - ended:.1f} s after the end"
    for key in ANSWERS:
        study.press(key, "Return")
        time.sleep(0.3)
    if not last:
        study.until(lambda img: not rating_up(img), 5, "the end of the rating screen")
    else:  # the window says the study is done, then closes by itself
        study.until(study_done, 5, "the study's done screen")


def test_a_person_flies_a_study_by_keys_on_a_real_x_server(tmp_path: Path, start) -> None:
    study_file = tmp_path / "study.yaml"
    study_file.write_text(STUDY)
    folder = tmp_path / "studies" / "P01"
    first = start(str(study_file), "--participant", "P01", "--index", "0",
                  "--out", str(tmp_path / "studies"))  # fmt: skip
    first.find_window()
    for number in range(1, TRIALS):
        _fly_trial(first, number, overshoot=number == 1)
        # the rest: its countdown drawn, counting down
        _, rest = first.until(resting, 10, f"the rest after trial {number}")
        time.sleep(1.1)
        later = first.shot()
        x0, y0, x1, y1 = (100, rest.shape[1] - 112, rest.shape[0] - 100, rest.shape[1] - 76)
        assert banner_drawn(later)
        assert (rest[x0:x1, y0:y1] != later[x0:x1, y0:y1]).any(), "the countdown did not move"
    _fly_trial(first, TRIALS, overshoot=False, kill=True)  # a crash in the last trial
    assert json.loads((folder / "manifest.json").read_text())["trials"][-1]["status"] == "running"

    resumed = start("--resume", str(folder))
    resumed.find_window()
    _fly_trial(resumed, TRIALS, overshoot=False, last=True)
    assert resumed.finish(120) == 0, resumed.terminal[-3000:]
    manifest = json.loads((folder / "manifest.json").read_text())
    assert [t["status"] for t in manifest["trials"]] == ["complete"] * TRIALS
    assert [t["attempts"] for t in manifest["trials"]] == [1] * (TRIALS - 1) + [2]
    assert manifest["pilot"] == "person" and manifest["carry_state"] is True
    for name in ("study.yaml", "order.json", "manifest.json", "ratings.csv"):
        assert (folder / name).stat().st_size > 0, name
    assert (folder / f"trial-{TRIALS:03d}.attempt-1").is_dir()
    adaptive_dirs = []
    for entry in manifest["trials"]:
        trial_dir = folder / entry["dir"]
        info = json.loads((trial_dir / "trial.json").read_text())
        assert info["landed"] is True and info["ended_by"] == "time_limit"
        assert info["ratings"] == {"smooth": 5, "in_control": 3}
        assert len(list(trial_dir.glob("flight-*.csv.gz"))) == 1
        sticks = (trial_dir / "sticks.csv").read_text().splitlines()
        assert len(sticks) == 1 + info["offboard_ticks"] and info["offboard_ticks"] > 100
        if entry["condition"] == "adaptive":
            assert (trial_dir / "engine-state.pkl.gz").stat().st_size > 0
            assert info["engine_state_from"] == (adaptive_dirs[-1] if adaptive_dirs else None)
            adaptive_dirs.append(entry["dir"])
    ratings = (folder / "ratings.csv").read_text().splitlines()
    assert len(ratings) == 1 + TRIALS * len(ANSWERS)
    # the terminal said what the landing waited for, never a condition's name (blind)
    assert "landing: waiting for" in first.terminal + resumed.terminal
    assert "adaptive" not in first.terminal and " raw" not in first.terminal

    # a third run, stopped with Escape during its first trial
    third = start(str(study_file), "--participant", "P02", "--index", "1",
                  "--out", str(tmp_path / "studies"))  # fmt: skip
    third.find_window()
    third.wait_line(f"trial 1 of {TRIALS}: taking off", 120)
    third.until(ready_prompt, 90, "the third run's ready prompt")
    _engage(third)
    third.press("Escape")
    assert third.finish(60) == 1
    assert f"stopped with {TRIALS} trial(s) to fly" in third.terminal
    stopped = json.loads((tmp_path / "studies" / "P02" / "manifest.json").read_text())
    assert stopped["trials"][0]["status"] == "incomplete"
