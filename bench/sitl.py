"""Real autopilots in software-in-the-loop (``../shared/sitl``): find, start, watch, stop.

``SitlAutopilot(kind, instance)`` runs ``start-sitl px4|ardupilot INSTANCE`` in its own
process group and its own temporary folder, and watches the autopilot on a second MAVLink
port of its own with pymavlink (PX4: the ground-station port UDP 18570 + N; ArduCopter:
SERIAL0, TCP 5760 + 10 N, whose client also starts its boot), so a test sees the autopilot's
own flight mode and armed state whatever the daemon under test believes or does. The daemon
flies through ``client_url`` (PX4: ``udpin://127.0.0.1:14540+N``; ArduCopter: its second
serial port, ``tcpout://127.0.0.1:5762+10N``). ``flight_mode`` uses the mock's names
(``vehicle.mock``: PX4 as MAVSDK names them, ``OFFBOARD``, ``HOLD``...; ArduCopter its own,
``GUIDED``, ``BRAKE``...), so the fault rig (``lab.faultrig.Rig``) flies either.

Where the folder is: ``$TELEOPD_SITL_DIR``, else ``../shared/sitl`` beside the repository.
``SitlUnavailable`` says why it cannot run here (no folder; ``start-sitl`` exit status 3: not
an x86_64 Linux), which a test tier turns into a skip; an autopilot that is there but does
not start or answer raises ``SitlError``, which is a failure.

``teleopd bench sitl --json``: ``teleopd sim`` flown against the mock and against each SITL,
one after the other in one run, and their summaries side by side: among them the two figures
apart, the course error on the simulator's truth (``path_rms_m``, what the pilot sees) and the
estimate's error (``estimate_pos_rms_m``, ``estimate_yaw_rms_deg``; ``lab.flight_trace``).

``teleopd bench sitl --arcs --json``: the arc test (``lab.arcs``: a held stick per arc, judged on
the truth) against the mock and each SITL, with the targets: every arc's radius within
``ARC_RADIUS_TOLERANCE`` of the selected arc's and its centre drifting less than
``ARC_DRIFT_M_PER_LAP`` a lap.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bench import print_result

REPO = Path(__file__).resolve().parents[1]
SITL_DIR_ENV = "TELEOPD_SITL_DIR"
#: ``start-sitl``'s exit status for "these builds cannot run on this machine"
NOT_THIS_MACHINE_STATUS = 3
KINDS = ("px4", "ardupilot")
#: how long a started autopilot may take to speak on its watch port
FIRST_HEARTBEAT_S = 30.0
#: what PX4 prints once it can take off
PX4_READY = "Ready for takeoff"
STOP_GRACE_S = 10.0  # start-sitl stops its autopilot on SIGTERM in well under this
#: the watcher's own MAVLink system id (a ground station's; the daemon's MAVSDK is an onboard
#: computer of the autopilot's system)
WATCHER_SYSTEM_ID = 245
_ARDUCOPTER_MODES = {
    0: "STABILIZE",
    2: "ALT_HOLD",
    3: "AUTO",
    4: "GUIDED",
    5: "LOITER",
    6: "RTL",
    9: "LAND",
    16: "POSHOLD",
    17: "BRAKE",
}


class SitlUnavailable(RuntimeError):
    """The real autopilots cannot run here (a reason to skip, not a failure)."""


class SitlError(RuntimeError):
    """The SITL folder is there but the autopilot did not start or answer (a failure)."""


def find_sitl_dir(environ: dict[str, str] | None = None) -> Path:
    """The folder holding ``start-sitl``; SitlUnavailable (naming where it looked) if none."""
    env = os.environ if environ is None else environ
    given = env.get(SITL_DIR_ENV)
    candidates = [Path(given)] if given else [REPO.parent / "shared" / "sitl"]
    for folder in candidates:
        if (folder / "start-sitl").is_file():
            return folder.resolve()
    where = f"${SITL_DIR_ENV}={given}" if given else f"{candidates[0]} (or set ${SITL_DIR_ENV})"
    raise SitlUnavailable(f"no real autopilots: no start-sitl in {where}")


def ports(kind: str, instance: int) -> dict[str, Any]:
    """The daemon's link URL and the watcher's endpoint of one SITL instance."""
    if kind == "px4":
        return {
            "client_url": f"udpin://127.0.0.1:{14540 + instance}",
            "watch": f"udpout:127.0.0.1:{18570 + instance}",
            "system_id": instance + 1,
        }
    if kind == "ardupilot":
        return {
            "client_url": f"tcpout://127.0.0.1:{5762 + 10 * instance}",
            "watch": f"tcp:127.0.0.1:{5760 + 10 * instance}",
            "system_id": 1,
        }
    raise ValueError(f"autopilot {kind!r} is not allowed; expected one of {', '.join(KINDS)}")


class SitlAutopilot:
    """One running SITL autopilot, watched over MAVLink; ``stop()`` leaves nothing behind."""

    def __init__(
        self, kind: str, instance: int, folder: Path | None = None, watch: bool = True
    ) -> None:
        endpoints = ports(kind, instance)
        self.kind = kind
        self.instance = int(instance)
        self.folder = folder or find_sitl_dir()
        #: False: no watcher on the ground-station port (a test's own ground station holds it)
        self.watch = bool(watch)
        self.client_url: str = endpoints["client_url"]
        self.system_id: int = endpoints["system_id"]
        self._watch_url: str = endpoints["watch"]
        self.tmp = Path(tempfile.mkdtemp(prefix=f"teleopd-sitl-{kind}-{instance}-"))
        self.output_path = self.tmp / "start-sitl.log"
        self.proc: subprocess.Popen | None = None
        self.watcher: MavlinkWatcher | None = None

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> SitlAutopilot:
        """Start ``start-sitl`` (its own session and TMPDIR) and the watcher; returns at once.

        SitlUnavailable on exit status 3 (with its message); SitlError if it exits otherwise.
        """
        env = dict(os.environ, TMPDIR=str(self.tmp))
        with open(self.output_path, "wb") as out:
            self.proc = subprocess.Popen(
                [str(self.folder / "start-sitl"), self.kind, str(self.instance)],
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                env=env,
                start_new_session=True,  # its own process group: stop() ends all of it
            )
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.proc.wait(0.3)  # the machine check comes before anything starts
        self._check_running()
        if self.watch:
            self.watcher = MavlinkWatcher(self.kind, self._watch_url).start()
        return self

    def _check_running(self) -> None:
        if self.proc is None or self.proc.poll() is None:
            return
        said = self.output().strip()
        if self.proc.returncode == NOT_THIS_MACHINE_STATUS:
            raise SitlUnavailable(said or "start-sitl: not this machine (exit status 3)")
        raise SitlError(
            f"start-sitl {self.kind} {self.instance} exited with status {self.proc.returncode}: "
            f"{said[-600:] or '(no output)'}"
        )

    def output(self) -> str:
        """What start-sitl and the autopilot printed so far."""
        try:
            return self.output_path.read_text(errors="replace")
        except OSError:
            return ""

    def wait_heartbeat(self, timeout_s: float = FIRST_HEARTBEAT_S) -> None:
        """Block until the watcher has heard the autopilot; SitlError (with its output) if not."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self._check_running()
            if self.watcher is not None and self.watcher.heartbeats:
                return
            time.sleep(0.1)
        raise SitlError(
            f"{self.kind} SITL {self.instance} sent no heartbeat on {self._watch_url} within "
            f"{timeout_s:g} s; its output ends: {self.output()[-600:]!r}"
        )

    def wait_ready(self, timeout_s: float = FIRST_HEARTBEAT_S) -> None:
        """Block until the autopilot is heard from (with the watcher) and, PX4, its output says
        it is ready for take-off (about 5 s after start; its first heartbeat comes sooner);
        SitlError if not. ArduCopter without the watcher is not waited for: it boots once its
        serial 0 has a client."""
        if self.watch:
            self.wait_heartbeat(timeout_s)
        if self.kind != "px4":
            return
        end = time.monotonic() + timeout_s
        while PX4_READY not in self.output():
            self._check_running()
            if time.monotonic() > end:
                raise SitlError(
                    f"px4 SITL {self.instance} did not say {PX4_READY!r} within {timeout_s:g} s; "
                    f"its output ends: {self.output()[-600:]!r}"
                )
            time.sleep(0.2)

    @property
    def running(self) -> bool:
        """Whether start-sitl is still running."""
        return self.proc is not None and self.proc.poll() is None

    def stop(self) -> int | None:
        """SIGTERM the process group (start-sitl then stops the autopilot and removes its copy),
        SIGKILL what is left after STOP_GRACE_S, remove the temp folder. Returns the exit code."""
        if self.watcher is not None:
            self.watcher.stop()
        code = None
        if self.proc is not None:
            code = stop_process_group(self.proc, STOP_GRACE_S)
        shutil.rmtree(self.tmp, ignore_errors=True)
        return code

    def __enter__(self) -> SitlAutopilot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ read-outs
    @property
    def flight_mode(self) -> str:
        """The autopilot's own latest mode (the mock's names), "UNKNOWN" before a heartbeat."""
        return self.watcher.mode if self.watcher is not None else "UNKNOWN"

    @property
    def armed(self) -> bool:
        """The autopilot's own armed flag."""
        return self.watcher is not None and self.watcher.armed


def stop_process_group(proc: subprocess.Popen, grace_s: float) -> int | None:
    """SIGTERM ``proc``'s process group, wait ``grace_s``, SIGKILL whatever remains of it."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        pass
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # a stray autopilot the script did not reap
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(5.0)
    return proc.returncode


def process_group_alive(pgid: int) -> bool:
    """Whether any process of the group is left."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class MavlinkWatcher:
    """Reads one autopilot's HEARTBEATs on a MAVLink port of its own (its own thread, pymavlink).

    Records every mode change as (monotonic time, mode) in ``changes``, the armed flag, and the
    heartbeats' sender system id. Sends a ground-station heartbeat each second (PX4 answers a
    ground-station port's sender; ArduCopter needs none, and ignores it).
    """

    def __init__(self, kind: str, url: str) -> None:
        self.kind = kind
        self.url = url
        self.mode = "UNKNOWN"
        self.armed = False
        self.system_id: int | None = None
        self.heartbeats = 0
        self.changes: list[tuple[float, str]] = []
        self.error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"sitl-watch-{kind}", daemon=True)

    def start(self) -> MavlinkWatcher:
        self._thread.start()
        return self

    def _connect(self) -> Any:
        from pymavlink import mavutil

        while not self._stop.is_set():
            try:
                return mavutil.mavlink_connection(
                    self.url,
                    source_system=WATCHER_SYSTEM_ID,
                    source_component=190,
                    autoreconnect=True,
                )
            except OSError:  # ArduCopter's TCP server is not listening yet
                self._stop.wait(0.2)
        return None

    def _run(self) -> None:
        from pymavlink import mavutil

        try:
            conn = self._connect()
            if conn is None:
                return
            next_beat = 0.0
            while not self._stop.is_set():
                now = time.monotonic()
                if now >= next_beat:
                    with contextlib.suppress(OSError):
                        conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, 8, 0, 0, 0)
                    next_beat = now + 1.0
                msg = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
                if msg is None or msg.get_srcComponent() != 1:
                    continue
                if msg.type == mavutil.mavlink.MAV_TYPE_GCS:
                    continue
                self._on_heartbeat(msg)
            conn.close()
        except Exception as exc:  # reported by the tests that read it, never silent
            self.error = f"{type(exc).__name__}: {exc}"

    def _on_heartbeat(self, msg: Any) -> None:
        from vehicle.flight_modes import heartbeat_armed, heartbeat_mode

        self.heartbeats += 1
        self.system_id = msg.get_srcSystem()
        self.armed = heartbeat_armed(msg.base_mode)
        if self.kind == "ardupilot":
            mode = _ARDUCOPTER_MODES.get(int(msg.custom_mode), f"MODE{int(msg.custom_mode)}")
        else:
            mode = heartbeat_mode(msg.autopilot, msg.base_mode, msg.custom_mode) or self.mode
        if mode != self.mode:
            self.changes.append((time.monotonic(), mode))
            self.mode = mode

    def modes_since(self, t_s: float) -> list[str]:
        """The modes the autopilot was in from ``t_s`` on (the one it was in at ``t_s`` first)."""
        before = [m for t, m in self.changes if t <= t_s]
        return ([before[-1]] if before else []) + [m for t, m in self.changes if t > t_s]

    def first_change_after(self, t_s: float, away_from: str) -> float | None:
        """When the mode first was other than ``away_from`` after ``t_s``."""
        return next((t for t, m in self.changes if t > t_s and m != away_from), None)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


# ---------------------------------------------------------------------------- teleopd bench sitl
#: `teleopd bench sitl` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "teleopd sim against the mock and against PX4 and ArduCopter SITL: the summaries"


def configure(parser: argparse.ArgumentParser) -> None:
    """Options of `teleopd bench sitl`."""
    parser.add_argument(
        "--duration", type=float, default=30.0, help="seconds of offboard flight each (30)"
    )
    parser.add_argument(
        "--instance",
        type=int,
        default=0,
        help="SITL instance number (ports; default 0): pick one nobody else on the machine uses",
    )
    parser.add_argument(
        "--only",
        action="append",
        choices=KINDS,
        default=[],
        help="only this autopilot, mock and SITL (repeatable)",
    )
    parser.add_argument(
        "--arcs",
        action="store_true",
        help="the arc test instead of the sim: a held stick per arc, radius, drift and side-slip "
        "on the truth (lab.arcs)",
    )
    parser.add_argument("--json", action="store_true", help="one JSON object on stdout")


def _child(argv: list[str], timeout_s: float) -> dict[str, Any]:
    """One ``python -m ...`` child of the repository: its last stdout line's JSON and wall time,
    or the error."""
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", *argv],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )
    wall_s = round(time.monotonic() - t0, 1)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip()[-600:], "exit_code": proc.returncode, "wall_s": wall_s}
    return {**json.loads(proc.stdout.strip().splitlines()[-1]), "wall_s": wall_s}


def _sim(argv: list[str], timeout_s: float) -> dict[str, Any]:
    """One `teleopd sim` child: its summary (the last stdout line) and wall time, or the error."""
    return _child(["daemon.cli", "sim", "--json", "--quiet", *argv], timeout_s)


#: the arc test's targets: radius within 5 % of the selected arc's, drift under 0.1 m a lap
ARC_RADIUS_TOLERANCE = 0.05
ARC_DRIFT_M_PER_LAP = 0.1


def _arcs(argv: list[str], timeout_s: float) -> dict[str, Any]:
    """One ``python -m lab.arcs`` child: its JSON, wall time and verdict, or the error."""
    result = _child(["lab.arcs", "--json", *argv], timeout_s)
    if "error" in result:
        return result
    return {**result, "targets_met": arc_targets_met(result["arcs"])}


def arc_targets_met(arcs: list[dict[str, Any]]) -> bool:
    """Every arc within ``ARC_RADIUS_TOLERANCE`` of its radius and under the drift target."""

    def ok(a: dict[str, Any]) -> bool:
        err, drift = a.get("radius_error_fraction"), a.get("centre_drift_m_per_lap")
        if err is None or drift is None:
            return False
        return abs(err) <= ARC_RADIUS_TOLERANCE and drift < ARC_DRIFT_M_PER_LAP

    return bool(arcs) and all(ok(a) for a in arcs)


@contextlib.contextmanager
def booted(
    kinds: list[str],
    instance: int,
    folder: Path | None = None,
    heartbeat_timeout_s: float = FIRST_HEARTBEAT_S,
) -> Iterator[list[SitlAutopilot]]:
    """The SITL of each kind started at once (so ArduCopter's EKF settles while another flies)
    and heard from; every one started is stopped on the way out, whatever happened."""
    started: list[SitlAutopilot] = []
    try:
        for kind in kinds:
            started.append(SitlAutopilot(kind, instance, folder).start())
        for ap in started:
            ap.wait_heartbeat(heartbeat_timeout_s)
        yield started
    finally:
        for ap in started:
            ap.stop()


def compare_arcs(kinds: list[str], instance: int) -> dict[str, Any]:
    """The arc test against the mock and the SITL of each kind, side by side (SITLs boot first,
    all at once, as ``compare``)."""
    flights: dict[str, Any] = {}
    with booted(kinds, instance) as started:
        for ap in started:
            flights[f"mock-{ap.kind}"] = _arcs(["--autopilot", ap.kind], 400.0)
            flights[f"sitl-{ap.kind}"] = _arcs(
                ["--autopilot", ap.kind, "--external", ap.client_url], 500.0
            )
    return flights


def compare(kinds: list[str], duration_s: float, instance: int) -> dict[str, Any]:
    """Fly the embedded sim against the mock and the SITL of each kind, one after the other.

    Every SITL boots first, all at once (ArduCopter's EKF takes ~40 s to take GPS: it settles
    while the others fly); then per kind the mock's flight and the SITL's.
    """
    timeout_s = duration_s + 240.0
    flights: dict[str, Any] = {}
    with booted(kinds, instance) as started:
        for ap in started:
            common = ["--autopilot", ap.kind, "--duration", str(duration_s)]
            flights[f"mock-{ap.kind}"] = _sim(common, timeout_s)
            flights[f"sitl-{ap.kind}"] = _sim([*common, "--external", ap.client_url], timeout_s)
    return flights


def run(args: argparse.Namespace) -> int:
    """Print the summaries side by side (JSON with --json); 1 if no SITL can run here."""
    try:
        find_sitl_dir()
        load_before = [round(x, 2) for x in os.getloadavg()]
        kinds = args.only or list(KINDS)
        if getattr(args, "arcs", False):
            flights = compare_arcs(kinds, args.instance)
        else:
            flights = compare(kinds, args.duration, args.instance)
    except (SitlUnavailable, SitlError) as exc:
        print(f"teleopd bench sitl: {exc}", file=sys.stderr)
        return 1
    result = {
        "benchmark": "sitl-arcs" if getattr(args, "arcs", False) else "sitl",
        "duration_s": None if getattr(args, "arcs", False) else args.duration,
        "flights": flights,
        "load_average_before": load_before,
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }
    print_result(result, args.json)
    return 0
