"""The study file, the order, the study folder and the rating prompt (no flying here)."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
import yaml

from daemon.config import ConfigError
from daemon.joystick import StickSample
from daemon.shaping import AxisShaping
from lab.study.folder import COMPLETE, INCOMPLETE, StudyFolder, StudyFolderError
from lab.study.order import balanced_latin_square, trial_plan
from lab.study.ratings import RatingPrompt
from lab.study.sticks import inverse_shaping
from lab.study.studyfile import TABLE, load_study, study_from_mapping

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "configs" / "study-example.yaml"


def test_the_example_is_valid_and_names_every_key() -> None:
    study, text = load_study(EXAMPLE)
    data = yaml.safe_load(text)
    for section, keys in TABLE.items():
        assert section in data, section
        for key in keys:
            assert key in data[section], f"{section}.{key} missing from the example"
    assert study.conditions == ("raw", "adaptive", "lpf")
    assert study.path().name == "lemniscate"


@pytest.mark.parametrize(
    ("data", "named"),
    [
        ({"course": {"laps": 0}}, "course.laps"),
        ({"course": {"path": "spiral"}}, "course.path"),
        ({"course": {"params": {"a_m": -1}}}, "course.params"),
        ({"course": {"lapz": 2}}, "course.lapz"),
        ({"conditions": ["raw", "turbo"]}, "conditions"),
        ({"conditions": ["raw", "raw"]}, "conditions"),
        ({"trials": {"per_condition": "ten"}}, "trials.per_condition"),
        ({"order": {"counterbalance": "coin"}}, "order.counterbalance"),
        ({"ratings": {"enabled": "yes"}}, "ratings.enabled"),
        ({"custom_conditions": {"x": {"filter": "median"}}}, "custom_conditions"),
        ({"daemon": {"config": "/nonexistent/teleopd.yaml"}}, "daemon.config"),
        ({"participants": 3}, "participants"),
    ],
)
def test_a_bad_study_names_the_key(data: dict, named: str) -> None:
    with pytest.raises(ConfigError) as err:
        study_from_mapping(data)
    text = str(err.value)
    assert f"study key {named}" in text
    assert any(word in text for word in ("allowed", "expected", "cannot be read"))


def test_bad_study_file_exits_2_and_starts_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("course:\n  time_limit_s: -3\n")
    out = tmp_path / "studies"
    proc = subprocess.run(
        [sys.executable, "-m", "daemon.cli", "study", str(bad), "--participant", "P01",
         "--index", "0", "--out", str(out), "--pilot", "sim"],
        capture_output=True, text=True, timeout=60, cwd=REPO,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "study key course.time_limit_s" in proc.stderr
    assert "-3" in proc.stderr and "[1, 3600]" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()  # nothing started: no folder, no mock, no window


def test_latin_square_is_balanced() -> None:
    for n in (2, 3, 4, 5):
        rows = balanced_latin_square(n)
        for row in rows:
            assert sorted(row) == list(range(n))
        for pos in range(n):  # every symbol once per position (over each n-row square)
            assert sorted(r[pos] for r in rows[:n]) == list(range(n))
        follows = Counter((r[i], r[i + 1]) for r in rows for i in range(n - 1))
        assert len(set(follows.values())) == 1  # each ordered pair equally often
        assert len(follows) == n * (n - 1)


def test_order_is_from_the_seed_and_counterbalanced() -> None:
    study = study_from_mapping(
        {"conditions": ["raw", "adaptive"], "trials": {"per_condition": 2, "practice": 1}}
    )
    plan = trial_plan(study, 0)
    assert plan == trial_plan(study, 0)  # deterministic
    assert [t.kind for t in plan] == ["practice", "trial", "trial", "trial", "trial"]
    counted = [t for t in plan if t.kind == "trial"]
    assert Counter(t.condition for t in counted) == {"raw": 2, "adaptive": 2}
    other = [t.condition for t in trial_plan(study, 1) if t.kind == "trial"]
    assert other != [t.condition for t in counted]  # the next participant starts the other way
    firsts = Counter(
        next(t.condition for t in trial_plan(study, p) if t.kind == "trial") for p in range(4)
    )
    assert firsts == {"raw": 2, "adaptive": 2}
    # trial i of each condition shares its seed (paired comparisons)
    seeds = {(t.condition, t.repetition): t.seed for t in counted}
    assert seeds["raw", 0] == seeds["adaptive", 0] != seeds["raw", 1]
    three = ["raw", "adaptive", "lpf"]
    first_rows = {
        tuple(t.condition for t in trial_plan(
            study_from_mapping({"conditions": three, "study": {"seed": seed}}), 0)[2:5])
        for seed in range(8)
    }  # fmt: skip
    assert len(first_rows) > 1  # the seed maps the conditions onto the square's symbols


def test_folder_never_overwrites_a_complete_trial(tmp_path: Path) -> None:
    study = study_from_mapping({"conditions": ["raw"], "trials": {"per_condition": 2,
                                                                  "practice": 0}})  # fmt: skip
    plan = trial_plan(study, 0)
    folder = StudyFolder.create(
        tmp_path / "P01", "conditions: [raw]\n", plan, {"participant": "P01"}
    )
    with pytest.raises(StudyFolderError, match="--resume"):
        StudyFolder.create(tmp_path / "P01", "", plan, {})
    first, second = folder.trials
    d = folder.begin(first)
    (d / "flight-x.csv.gz").write_bytes(b"x")
    folder.complete(first, {"ratings": {"smooth": 5}})
    d2 = folder.begin(second)  # then a crash: the manifest says running
    (d2 / "flight-y.csv.gz").write_bytes(b"y")
    reopened = StudyFolder.open(tmp_path / "P01")
    assert [t["status"] for t in reopened.trials] == [COMPLETE, INCOMPLETE]
    assert [t["number"] for t in reopened.remaining()] == [2]
    with pytest.raises(StudyFolderError, match="never flown again"):
        reopened.begin(reopened.trials[0])
    again = reopened.begin(reopened.trials[1])
    assert (tmp_path / "P01" / "trial-002.attempt-1" / "flight-y.csv.gz").exists()
    assert not any(again.iterdir())
    assert (tmp_path / "P01" / "trial-001" / "flight-x.csv.gz").read_bytes() == b"x"
    manifest = json.loads((tmp_path / "P01" / "manifest.json").read_text())
    assert manifest["trials"][1]["attempts"] == 2
    assert "1,trial,raw,0,smooth,5" in (tmp_path / "P01" / "ratings.csv").read_text()


def _sample(yaw: float, events: tuple[str, ...] = ()) -> StickSample:
    return StickSample(0.0, True, True, abs(yaw) < 0.05, (0.0, yaw, 0.0), events)


def test_rating_prompt_by_stick_and_keys() -> None:
    prompt = RatingPrompt()
    for yaw in (0.0, 0.9, 0.9, 0.0, 0.9, 0.0):  # two deflections: 4 -> 6
        prompt.on_stick(_sample(yaw))
    assert prompt.cursor == 6
    prompt.on_stick(_sample(0.0, ("engage",)))
    assert prompt.answers == {"smooth": 6}
    prompt.on_key("2")
    prompt.on_key("left")
    prompt.on_key("return")
    assert prompt.done and prompt.answers == {"smooth": 6, "in_control": 1}


@pytest.mark.parametrize("value", [-1.0, -0.6, -0.2, 0.0, 0.03, 0.4, 0.99, 1.0])
def test_inverse_shaping_reads_back(value: float) -> None:
    for invert, dz, expo in ((False, 0.05, 0.0), (True, 0.05, 0.3), (False, 0.2, 0.9)):
        raw = inverse_shaping(value, invert, dz, expo)
        shaped, _ = AxisShaping(invert=invert, deadzone=dz, expo=expo).apply(raw)
        assert shaped == pytest.approx(value, abs=1e-6)


def test_the_keyboard_stick_slews_and_holds_space_to_engage() -> None:
    from lab.study.sticks import KEY_ENGAGE, KEY_LEFT, KEY_UP, KeyboardStick

    keys = [0] * 7
    stick = KeyboardStick(keys, engage_hold_s=0.5)
    assert stick.poll(0.0).usable  # centred at rest: usable at once
    keys[KEY_UP] = keys[KEY_LEFT] = 1
    speeds = [stick.poll(0.02 * k).stick for k in range(1, 40)]
    assert speeds[0][0] == pytest.approx(0.04) and speeds[0][1] == pytest.approx(-0.04)
    assert speeds[12][0] == pytest.approx(0.52)  # 2 per second: no jump to full stick
    assert speeds[-1][0] == 1.0 and speeds[-1][1] == -1.0
    keys[KEY_UP] = keys[KEY_LEFT] = 0
    back = [stick.poll(0.78 + 0.02 * k).stick for k in range(1, 15)]
    assert back[4][0] == pytest.approx(0.6) and back[-1] == (0.0, 0.0, 0.0)  # 4 per second
    keys[KEY_ENGAGE] = 1
    events = [stick.poll(1.2 + 0.02 * k).events for k in range(40)]
    fired = [k for k, e in enumerate(events) if "engage" in e]
    assert fired == [25]  # once, after the 0.5 s hold
