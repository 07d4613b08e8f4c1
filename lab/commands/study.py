"""`teleopd study`: fly the paper's experiment with a person at the stick, blind, and report it.

    teleopd study STUDY.yaml --participant P01 --index 0 [--out studies] [--pilot sim]
    teleopd study --resume studies/P01
    teleopd study report studies/P01 [studies/P02 ...] [-o study-report.html] [--json FILE]

The study file (configs/study-example.yaml) is validated before anything starts (exit 2 naming
the key). The participant's folder gets the study file as used, the order, every trial's flight
log, the ratings and a manifest (``lab.study.folder``); the trials are flown by the real
daemon against the mock autopilot, seen in a window (``lab.study.view``). ``--pilot sim``
has the simulated pilot fly the whole study through an SDL virtual joystick (headless with
``SDL_VIDEODRIVER=dummy``).

Exit codes: 0 done, 1 runtime failure or interrupted (the trial is marked incomplete: resume
it), 2 bad study file or usage (nothing started).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import sys
from pathlib import Path
from typing import Any

from daemon.cli import EXIT_FAILURE, EXIT_OK, EXIT_USAGE
from lab.commands import run_flight

#: `teleopd study` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "fly the paper's experiment with a person at the stick (blind trials, a window, a report)"


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of the study."""
    parser.add_argument(
        "target",
        nargs="*",
        metavar="STUDY.yaml | report DIR...",
        help="the study file to start a participant with, or `report DIR...`",
    )
    parser.add_argument("--participant", help="participant id (the folder's name)")
    parser.add_argument(
        "--index",
        type=int,
        default=None,
        help="participant index (0, 1, ...): picks the counterbalanced order",
    )
    parser.add_argument("--out", default="studies", help="where participant folders go")
    parser.add_argument("--resume", metavar="DIR", help="continue a participant's study folder")
    parser.add_argument(
        "--pilot",
        choices=("person", "sim"),
        default="person",
        help="who flies: a person at the stick or keyboard, or the simulated pilot through an "
        "SDL virtual joystick",
    )
    parser.add_argument(
        "--show-condition",
        action="store_true",
        help="operator: show the condition's name in the window and the terminal (the study is "
        "blind without it)",
    )
    parser.add_argument("--no-view", action="store_true", help="no window (a joystick is needed)")
    parser.add_argument("--screenshot", metavar="PNG", help="save the window once, mid-trial 1")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("-o", "--output", default=None, help="report: the HTML page")
    parser.add_argument("--json", default=None, help="report: also write the figures as JSON")
    parser.add_argument(
        "--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING", "ERROR")
    )
    parser.epilog = "Exit codes: 0 done, 1 runtime failure or interrupted, 2 bad study or usage."


def _usage(text: str) -> int:
    print(f"teleopd study: {text}", file=sys.stderr)
    return EXIT_USAGE


def run(args: argparse.Namespace) -> int:
    """Start, resume or report a study."""
    if args.target[:1] == ["report"]:
        from lab.study.report_command import run_report

        return run_report(args.target[1:], args.output, args.json)
    return _run_study(args)


def _prepare(args: argparse.Namespace) -> tuple[Any, Any] | int:
    """The study and its folder, or an exit code (2) with the reason said."""
    from daemon.config import ConfigError
    from lab.study.folder import StudyFolder, StudyFolderError
    from lab.study.order import trial_plan
    from lab.study.studyfile import load_study, read_study_text, study_from_mapping

    if args.resume:
        if args.target:
            return _usage("--resume DIR takes no study file (the folder holds the one used)")
        try:
            folder = StudyFolder.open(args.resume)
            _, data = read_study_text(Path(args.resume) / "study.yaml")
            study = study_from_mapping(data, source=str(Path(args.resume) / "study.yaml"))
        except (StudyFolderError, ConfigError) as exc:
            return _usage(str(exc))
        if not folder.remaining():
            print(f"teleopd study: {args.resume}: every trial is complete", file=sys.stderr)
            return EXIT_OK
        return study, folder
    if len(args.target) != 1:
        return _usage("expected one study file (or `report DIR...`, or --resume DIR)")
    try:
        study, text = load_study(args.target[0])
    except ConfigError as exc:
        return _usage(f"invalid study file: {exc}")
    if not args.participant or "/" in args.participant or args.participant.startswith("."):
        return _usage(
            f"--participant: value {args.participant!r} is not allowed; expected an id such as "
            "P01 (no '/', not starting with '.')"
        )
    if args.index is None or args.index < 0:
        return _usage(
            f"--index: value {args.index!r} is not allowed; expected the participant's index, "
            "an integer >= 0 (it picks the counterbalanced order)"
        )
    root = Path(args.out) / args.participant
    plan = trial_plan(study, args.index)
    header = {
        "study": study.name,
        "participant": args.participant,
        "participant_index": args.index,
        "pilot": args.pilot,
        "conditions": list(study.conditions),
        "blind": not args.show_condition,
        "carry_state": study.carry_state,
    }
    try:
        folder = StudyFolder.create(root, text, plan, header)
    except StudyFolderError as exc:
        return _usage(str(exc))
    return study, folder


def _run_study(args: argparse.Namespace) -> int:
    from daemon.config import ConfigError
    from lab.study.runner import Options, StudySession

    prepared = _prepare(args)
    if isinstance(prepared, int):
        return prepared
    study, folder = prepared
    logging.basicConfig(
        level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s"
    )
    logging.getLogger("teleopd").setLevel(args.log_level)
    pilot = folder.manifest.get("pilot", args.pilot) if args.resume else args.pilot
    options = Options(
        pilot=pilot, show_condition=args.show_condition, view=not args.no_view, quiet=args.quiet
    )
    try:
        session = StudySession(study, folder, options)
    except ConfigError as exc:
        return _usage(f"invalid daemon config: {exc}")
    outcome = run_flight("study", _sitting(session, args.screenshot))
    if outcome is None:
        return EXIT_FAILURE
    left = len(folder.remaining())
    if outcome == "interrupted" or left:
        print(
            f"teleopd study: stopped with {left} trial(s) to fly; continue with "
            f"`teleopd study --resume {folder.root}`",
            file=sys.stderr,
        )
        return EXIT_FAILURE
    print(
        f"teleopd study: {folder.root}: all {len(folder.trials)} trials complete", file=sys.stderr
    )
    print(json.dumps({"folder": str(folder.root), "trials": len(folder.trials)}))
    return EXIT_OK


async def _sitting(session: Any, screenshot: str | None) -> str:
    from daemon.app import install_signal_handlers, route_mavsdk_logs

    route_mavsdk_logs()
    remove = install_signal_handlers(session.interrupt)
    shot = None
    if screenshot:
        shot = asyncio.create_task(_screenshot_once(session, screenshot))
    try:
        return await session.run()
    finally:
        remove()
        if shot is not None:
            shot.cancel()


async def _screenshot_once(session: Any, path: str) -> None:
    """Save the window once the first trial has flown a few seconds (for the README)."""
    while session.view is None:
        await asyncio.sleep(0.1)
    state = session.channel
    while state.snapshot()["lap_time_s"] < 3.0:
        await asyncio.sleep(0.1)
    await asyncio.to_thread(session.view.screenshot, path)
