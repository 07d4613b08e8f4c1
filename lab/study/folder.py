"""A participant's study folder: nothing lost, nothing overwritten.

Layout::

    DIR/study.yaml           the study file exactly as used
    DIR/order.json           the participant's trial plan (lab.study.order)
    DIR/manifest.json        participant, pilot, input, and every trial's status
    DIR/ratings.csv          one row per rated trial (rewritten from the manifest)
    DIR/trial-NNN/           flight-*.csv.gz (the daemon's own flight log), sticks.csv (the
                             person's raw stick, before any filter), trial.json (its figures)
    DIR/trial-NNN.attempt-K/ an interrupted attempt, kept as it was

A trial's status is ``pending``, ``running`` (set before it flies), ``complete`` (set after its
files are written) or ``incomplete``. A crash leaves ``running``, which a resume reads as
incomplete; an interrupt marks it ``incomplete`` itself. Resuming moves an incomplete attempt's
folder aside and flies the trial again; a complete trial is never flown or written again.
Every manifest write is atomic (a temporary file, fsync, rename).
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from pathlib import Path
from typing import Any

MANIFEST = "manifest.json"
STUDY_FILE = "study.yaml"
ORDER_FILE = "order.json"
RATINGS_FILE = "ratings.csv"
TRIAL_FILE = "trial.json"
STICKS_FILE = "sticks.csv"
FORMAT = 1

PENDING, RUNNING, COMPLETE, INCOMPLETE = "pending", "running", "complete", "incomplete"


class StudyFolderError(RuntimeError):
    """The folder cannot be used as asked (exists without --resume, not a study folder, ...)."""


def _utc() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so a crash leaves the old file or the new one, never half."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class StudyFolder:
    """One participant's folder and its manifest."""

    def __init__(self, root: Path, manifest: dict[str, Any]) -> None:
        self.root = root
        self.manifest = manifest

    # ------------------------------------------------------------ create / open
    @classmethod
    def create(
        cls,
        root: str | Path,
        study_text: str,
        plan: list[Any],
        header: dict[str, Any],
    ) -> StudyFolder:
        """A new folder (refused if ``root`` exists and is not empty)."""
        root = Path(root)
        if root.exists() and any(root.iterdir()):
            raise StudyFolderError(
                f"study folder {root} already exists; continue it with "
                f"`teleopd study --resume {root}` or choose another participant"
            )
        root.mkdir(parents=True, exist_ok=True)
        write_atomic(root / STUDY_FILE, study_text)
        write_atomic(root / ORDER_FILE, json.dumps([t.as_dict() for t in plan], indent=1) + "\n")
        trials = [
            {**t.as_dict(), "status": PENDING, "dir": f"trial-{t.number:03d}", "attempts": 0}
            for t in plan
        ]
        manifest = {"format": FORMAT, **header, "created_utc": _utc(), "trials": trials}
        folder = cls(root, manifest)
        folder.save()
        return folder

    @classmethod
    def open(cls, root: str | Path) -> StudyFolder:
        """An existing folder, for --resume: a trial left ``running`` by a crash is incomplete."""
        root = Path(root)
        try:
            manifest = json.loads((root / MANIFEST).read_text())
        except FileNotFoundError:
            raise StudyFolderError(f"{root} is not a study folder: it has no {MANIFEST}") from None
        except (OSError, ValueError) as exc:
            raise StudyFolderError(f"{root / MANIFEST}: cannot be read ({exc})") from None
        if manifest.get("format") != FORMAT or not isinstance(manifest.get("trials"), list):
            raise StudyFolderError(f"{root / MANIFEST}: not a study manifest of format {FORMAT}")
        folder = cls(root, manifest)
        crashed = [t for t in folder.trials if t["status"] == RUNNING]
        for trial in crashed:
            trial["status"] = INCOMPLETE
            trial["reason"] = "the study stopped during the trial (crash or kill)"
        if crashed:
            folder.save()
        return folder

    @property
    def study_text(self) -> str:
        """The study file as used."""
        return (self.root / STUDY_FILE).read_text()

    @property
    def trials(self) -> list[dict[str, Any]]:
        """Every trial entry of the manifest, in flying order."""
        return self.manifest["trials"]

    def remaining(self) -> list[dict[str, Any]]:
        """The trials still to fly (pending or incomplete), in order."""
        return [t for t in self.trials if t["status"] != COMPLETE]

    def save(self) -> None:
        """Write the manifest (atomically) and the ratings table."""
        self.manifest["updated_utc"] = _utc()
        write_atomic(self.root / MANIFEST, json.dumps(self.manifest, indent=1) + "\n")
        write_atomic(self.root / RATINGS_FILE, self._ratings_csv())

    def _ratings_csv(self) -> str:
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["trial", "kind", "condition", "repetition", "question", "rating"])
        for t in self.trials:
            for question, value in (t.get("ratings") or {}).items():
                writer.writerow(
                    [t["number"], t["kind"], t["condition"], t["repetition"], question, value]
                )
        return out.getvalue()

    # ------------------------------------------------------------ one trial
    def trial_dir(self, trial: dict[str, Any]) -> Path:
        """The folder of this trial's current attempt."""
        return self.root / trial["dir"]

    def begin(self, trial: dict[str, Any]) -> Path:
        """Mark the trial running and give it an empty folder (an earlier attempt moved aside)."""
        if trial["status"] == COMPLETE:
            raise StudyFolderError(f"trial {trial['number']} is complete: it is never flown again")
        path = self.trial_dir(trial)
        if (path / TRIAL_FILE).exists():
            done = json.loads((path / TRIAL_FILE).read_text())
            if done.get("status") == COMPLETE:
                raise StudyFolderError(
                    f"{path} holds a complete trial the manifest does not know: not overwritten"
                )
        if path.exists():
            k = 1
            while path.with_name(f"{path.name}.attempt-{k}").exists():
                k += 1
            path.rename(path.with_name(f"{path.name}.attempt-{k}"))
        path.mkdir(parents=True)
        trial["status"] = RUNNING
        trial["attempts"] = int(trial.get("attempts", 0)) + 1
        trial["started_utc"] = _utc()
        trial.pop("reason", None)
        self.save()
        return path

    def complete(self, trial: dict[str, Any], result: dict[str, Any]) -> None:
        """Write the trial's figures, then mark it complete (in that order: a crash between the
        two leaves it incomplete, never a complete trial without its files)."""
        path = self.trial_dir(trial)
        write_atomic(path / TRIAL_FILE, json.dumps({**result, "status": COMPLETE}, indent=1) + "\n")
        trial["status"] = COMPLETE
        trial["completed_utc"] = _utc()
        trial["ratings"] = result.get("ratings") or {}
        self.save()

    def interrupt(self, trial: dict[str, Any], reason: str) -> None:
        """Mark the trial incomplete (its files so far stay in its folder)."""
        trial["status"] = INCOMPLETE
        trial["reason"] = reason
        self.save()


def write_sticks(path: Path, rows: list[tuple[float, ...]]) -> None:
    """The person's raw stick per offboard tick: t_s, tick, speed, yaw, climb (before any
    filter of the condition; the flight log's stick columns hold what the daemon was given)."""
    out = io.StringIO()
    out.write("t_s,tick,raw_speed,raw_yaw,raw_climb\n")
    for t_s, tick, s, y, c in rows:
        out.write(f"{t_s!r},{int(tick)},{s:.6g},{y:.6g},{c:.6g}\n")
    write_atomic(path, out.getvalue())


def read_sticks(path: Path) -> dict[str, list[float]]:
    """``write_sticks``' file as columns."""
    cols: dict[str, list[float]] = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        for row in reader:
            for k, v in row.items():
                cols.setdefault(k, []).append(float(v))
    return cols
