"""The daemon against real PX4 and ArduCopter (SITL from ../shared/sitl), each test on both.

The same flights the mock tests fly (``tests/integration``, ``tests/faults``), through the same
rig (``lab.faultrig.Rig`` with ``external=``, the same scripted stick and fault plan
seams) and the same `teleopd sim --external` child: the embedded sim, a 1.5 s loop stall in
offboard, stick loss, SIGTERM in offboard, a bad link URL. Each asserts what the daemon did
(its per-tick rows: the flight log's columns, or the flight log itself for the child) and what
the autopilot did (its own flight mode and armed flag, watched on a MAVLink port of the test's
own: ``bench.sitl.MavlinkWatcher``). Mode names are the mock's: PX4 as MAVSDK names them
(``OFFBOARD``, ``HOLD``...), ArduCopter its own (``GUIDED``, ``BRAKE``...).
"""

from __future__ import annotations

import asyncio
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from bench import faults
from bench.sitl import SitlAutopilot
from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.flightlog import read_flight_log
from lab import faultrig
from lab.faultplan import FaultPlan
from lab.flight import thrust_meaning_for
from lab.flight_trace import SUMMARY_KEYS

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]

REPO = Path(__file__).resolve().parents[2]
#: seconds of offboard flight in the embedded-sim test (the tier's budget: 6 min in all)
SIM_DURATION_S = 15.0
#: the autopilot's own mode while it flies the daemon's setpoints, and once it holds
OFFBOARD_MODE = {"px4": "OFFBOARD", "ardupilot": "GUIDED"}
HOLD_MODES = {"px4": {"HOLD"}, "ardupilot": {"BRAKE", "LOITER"}}


# ---------------------------------------------------------------------------- helpers
def sim_config(tmp_path: Path, **control: Any) -> Path:
    """The embedded sim config with its flight log in ``tmp_path/logs`` (2 m take-off)."""
    data = yaml.safe_load(SIM_CONFIG_PATH.read_text())
    data["log"] = {**data.get("log", {}), "dir": str(tmp_path / "logs"), "flush_every_ticks": 25}
    data["sim"] = {**data.get("sim", {}), "takeoff_alt_m": 2.0}
    data["control"] = {**data.get("control", {}), **control}
    data["link"] = {**data.get("link", {}), "connect_timeout_s": 3.0}
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def teleopd_sim(cfg: Path, url: str, kind: str, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "daemon.cli",
        "sim",
        "--config",
        str(cfg),
        "--external",
        url,
        "--autopilot",
        kind,
        *extra,
    ]


def child_env() -> dict[str, str]:
    return dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(REPO))


def log_rows(log_dir: Path) -> list[dict[str, str]]:
    """Every row of every flight-log part in ``log_dir``, in order."""
    rows: list[dict[str, str]] = []
    for path in sorted(log_dir.glob("flight-*.csv.gz")):
        rows.extend(read_flight_log(path)[1])
    return rows


def states_in_order(rows: list[dict[str, Any]]) -> list[str]:
    """The state column with repeats collapsed."""
    out: list[str] = []
    for r in rows:
        if not out or out[-1] != r["state"]:
            out.append(r["state"])
    return out


def events_of(rows: list[dict[str, Any]]) -> list[str]:
    return [e for r in rows for e in str(r.get("events", "")).split("|") if e]


@dataclasses.dataclass
class LoggedSetpoint:
    """A flight-log row's setpoint, as ``lab.faultrig.in_envelope`` reads one."""

    roll_rate_rad_s: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float
    thrust: float


def bad_logged_setpoints(rows: list[dict[str, Any]], setpoints_cfg: Any) -> int:
    """Sent setpoints in the rows that are non-finite or outside the envelope."""
    bad = 0
    for r in rows:
        if r.get("sp_kind") in (None, "", "none"):
            continue
        sp = LoggedSetpoint(
            *(
                float(r[k])
                for k in ("sp_roll_rate_rad_s", "sp_pitch_rate_rad_s", "sp_yaw_rate_rad_s")
            ),
            float(r["sp_thrust"]),
        )
        bad += not faultrig.in_envelope(sp, setpoints_cfg)
    return bad


async def wait_for(pred: Any, timeout_s: float, what: str, ap: SitlAutopilot | None = None) -> None:
    """Poll ``pred`` every 50 ms; AssertionError naming ``what`` (and the autopilot's last modes)
    after ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > end:
            seen = f"; the autopilot's modes: {ap.watcher.changes[-6:]}" if ap else ""
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}{seen}")
        await asyncio.sleep(0.05)


async def wait_holding(ap: SitlAutopilot, kind: str, timeout_s: float = 5.0) -> None:
    """Until the autopilot's own mode is its hold."""
    await wait_for(lambda: ap.flight_mode in HOLD_MODES[kind], timeout_s, "the autopilot holds", ap)


def system_id_checks(rig: faultrig.Rig, ap: SitlAutopilot) -> None:
    """The link believed the autopilot's own system id (PX4 instance N is system N + 1)."""
    assert rig.link.source.system_id == ap.system_id == ap.watcher.system_id
    assert rig.link.source.accepted > 0


# ---------------------------------------------------------------------------- the embedded sim
def test_embedded_sim_engages_flies_the_lemniscate_disengages_and_lands(
    autopilot: SitlAutopilot, kind: str, tmp_path: Path
) -> None:
    """`teleopd sim --external` against the real autopilot: the mock's summary, every offboard
    tick sent in the envelope, engaged only on a settled vehicle, and the autopilot's own modes
    in order: take-off, offboard, hold, land, disarmed on the ground."""
    t0 = time.monotonic()
    cfg = sim_config(tmp_path)
    proc = subprocess.run(
        teleopd_sim(cfg, autopilot.client_url, kind, "--duration", str(SIM_DURATION_S), "--json"),
        cwd=REPO,
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=200,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert list(summary) == list(SUMMARY_KEYS)  # the same summary as against the mock
    assert "teleopd sim summary" in proc.stderr
    # (how well it flew the course is the physics' business, docs/evaluation.md; here: it did)
    assert summary["deadline_misses"] <= 0.1 * summary["ticks"]
    assert summary["speed_ratio"] > 0.5  # it flew forward...
    assert summary["yaw_rate_gain"] is not None  # ...and turned (the lemniscate's loops)
    assert math.isfinite(summary["path_rms_m"]) and summary["jse_stick"] > 0

    rows = log_rows(tmp_path / "logs")
    states = states_in_order(rows)
    assert "READY" in states and "OFFBOARD_ASSIST" in states
    assert states.index("READY") < states.index("OFFBOARD_ASSIST")
    offboard = [r for r in rows if r["state"].startswith("OFFBOARD")]
    assert float(offboard[-1]["t_s"]) - float(offboard[0]["t_s"]) >= 0.95 * SIM_DURATION_S
    assert summary["ticks"] == len(rows)  # the log holds every tick the summary counts...
    assert summary["setpoints_sent"] == sum(r["sp_kind"] != "none" for r in rows)  # ...and send
    # from the autopilot's yes to the disengage, every tick sent the pilot's setpoint (while the
    # start is in flight MAVSDK re-sends the initial hover itself, and the ticks send nothing)
    started = next(i for i, r in enumerate(offboard) if "offboard_started" in r["events"])
    assert all(r["sp_kind"] == "pilot" for r in offboard[started + 1 : -1])
    assert bad_logged_setpoints(rows, thrust_meaning_for(kind, load_config(cfg).setpoints)) == 0
    events = events_of(rows)
    assert "offboard_started" in events and "OFFBOARD_ASSIST->READY" in events  # disengaged
    # engaged only on a settled vehicle: slow and steady at the first offboard tick
    first = offboard[0]
    speed = math.hypot(float(first["veh_vn_m_s"]), float(first["veh_ve_m_s"]))
    assert speed <= 0.3, f"engaged at {speed:.2f} m/s"

    # the autopilot's own view: it flew offboard, then held, then landed and disarmed
    assert wait_disarmed_sync(autopilot, 40.0), "the autopilot did not land and disarm"
    modes = autopilot.watcher.modes_since(t0)
    assert OFFBOARD_MODE[kind] in modes
    # (heartbeats come at 1 Hz: the hold between the disengage and the landing may fall between;
    # PX4 goes back to Hold once disarmed)
    after = modes[len(modes) - 1 - modes[::-1].index(OFFBOARD_MODE[kind]) + 1 :]
    assert after and after[0] in HOLD_MODES[kind] | {"LAND"} and "LAND" in after, modes


def wait_disarmed_sync(ap: SitlAutopilot, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while ap.armed and time.monotonic() < end:
        time.sleep(0.1)
    return not ap.armed


# ---------------------------------------------------------------------------- faults in offboard
async def land_through(rig: faultrig.Rig) -> None:
    """End a rig flight as a pilot would: disengage if engaged, then land."""
    if rig.state.startswith("OFFBOARD"):
        rig.stick_control.set(0.0, 0.0, 0.0)
        await asyncio.sleep(0.1)
        rig.stick_control.press("engage")
        await rig.until(lambda: not rig.service.sm.mode.offboard, 5.0, "disengaged")
    await rig.link.land()


async def test_loop_stall_in_offboard_the_autopilot_holds_and_re_engage_works(
    autopilot: SitlAutopilot, kind: str
) -> None:
    """A 1.5 s blocking call in the control loop (the fault plan's ``loop_stall_*``) while the real
    autopilot flies offboard: the stall watchdog stops offboard, the autopilot holds (its own
    mode, the vehicle still in the air at the height it had), the daemon is back to READY after
    the stall, and a fresh engage flies offboard again."""
    async with faultrig.Rig({"control": {"stall_ms": 400.0}}, external=autopilot) as rig:
        system_id_checks(rig, autopilot)
        rig.stick_control.set(0.3, 0.0, 0.0)
        await asyncio.sleep(1.0)
        # the seam fires at a tick number; set it now that the flight is known to be in offboard
        stall_tick = rig.service.stats.ticks + 25
        rig.service.faults = FaultPlan(loop_stall_at_tick=stall_tick, loop_stall_ms=1500.0)
        await rig.until(lambda: rig.service.stats.ticks > stall_tick + 5, 10.0, "past the stall")
        t_stall = next(r for r in rig.rows if r["tick"] == stall_tick)["mono_s"]
        alt_before = rig.link.telemetry.relative_altitude_m
        assert rig.service.stats.watchdog_trips >= 1
        # the watchdog thread's stop went through (its answer may come after the loop resumed)
        await rig.until(lambda: rig.service.stall_stopped_s is not None, 5.0, "the stall's stop")
        await wait_holding(autopilot, kind)
        await rig.until(lambda: rig.state == "READY", 10.0, "READY after the stall")
        after = rig.rows_between(t_stall)
        assert "watchdog_tripped" in events_of(after)
        assert not any(r["state"].startswith("OFFBOARD") for r in after[2:])  # released
        # it holds: armed, in the air, near the height it had
        await asyncio.sleep(2.0)
        assert autopilot.armed and autopilot.flight_mode in HOLD_MODES[kind]
        assert rig.link.telemetry.in_air
        assert abs(rig.link.telemetry.relative_altitude_m - alt_before) < 0.7
        # a fresh press flies offboard again
        rig.stick_control.set(0.0, 0.0, 0.0)
        await rig.engage(timeout_s=20.0)
        await wait_for(lambda: autopilot.flight_mode == OFFBOARD_MODE[kind], 5.0, "offboard again")
        assert rig.state == "OFFBOARD_ASSIST"
        await land_through(rig)


async def test_stick_loss_in_offboard_hovers_then_the_autopilot_holds(
    autopilot: SitlAutopilot, kind: str
) -> None:
    """The stick goes away in offboard: the next tick commands hover, offboard is stopped after
    control.input_loss_s so the autopilot's own hold takes over; replugged off-centre nothing
    resumes; centred and engaged, offboard flies again."""
    async with faultrig.Rig({"control": {"input_loss_s": 1.0}}, external=autopilot) as rig:
        ctl = rig.stick_control
        ctl.set(0.4, 0.3, 0.0)
        await asyncio.sleep(1.0)
        t_unplug = time.monotonic()
        ctl.unplug()
        await rig.until(lambda: not rig.service.sm.mode.offboard, 5.0, "offboard stopped")
        await wait_holding(autopilot, kind)
        rows = rig.rows_between(t_unplug)
        kinds = [r["sp_kind"] for r in rows if r["sp_kind"] != "none"]
        assert kinds and kinds[0] == "hover"  # the first tick after the unplug commands hover
        hovering = [r for r in rows if r["state"] == "FAILSAFE" and r["sp_kind"] == "hover"]
        hover_s = hovering[-1]["t_s"] - hovering[0]["t_s"]  # (a loaded box may skip ticks)
        assert 0.7 <= hover_s <= 1.6, hover_s  # control.input_loss_s of hover, then stopped
        # the autopilot's heartbeat may show its hold before MAVSDK hands back the stop's answer
        await rig.until(
            lambda: "offboard_stopped" in events_of(rig.rows_between(t_unplug)),
            3.0,
            "the service's offboard stop to return",
        )
        assert autopilot.armed and rig.link.telemetry.in_air
        # back in, off-centre, and a press: nothing resumes
        ctl.set(0.5, -0.4, 0.0)
        ctl.plug()
        await asyncio.sleep(0.3)
        ctl.press("engage")
        await asyncio.sleep(1.5)
        assert not rig.state.startswith("OFFBOARD")
        assert autopilot.flight_mode in HOLD_MODES[kind]
        ctl.set(0.0, 0.0, 0.0)
        await rig.engage(timeout_s=20.0)
        await wait_for(lambda: autopilot.flight_mode == OFFBOARD_MODE[kind], 5.0, "offboard again")
        await land_through(rig)


async def test_sigterm_in_offboard_stops_offboard_exits_0_and_the_log_is_complete(
    autopilot: SitlAutopilot, kind: str, tmp_path: Path
) -> None:
    """SIGTERM to a `teleopd sim --external` child flying the real autopilot in offboard: it
    leaves offboard and lands (the autopilot's own modes), exits 0, and its flight log holds
    every tick from 0 to the one its summary counts."""
    log_dir = tmp_path / "logs"
    log_dir.mkdir()
    proc = await faults._sim_child(autopilot, log_dir, duration_s=60.0, autopilot=kind)
    try:
        end = time.monotonic() + 150.0
        offboard_since = None
        while offboard_since is None or time.monotonic() - offboard_since < 2.0:
            assert proc.poll() is None, (log_dir.parent / "stderr.txt").read_text()[-1500:]
            assert time.monotonic() < end, "the child never flew offboard"
            rows = log_rows(log_dir)
            flying = rows and rows[-1]["state"] == "OFFBOARD_ASSIST"
            if flying and autopilot.flight_mode == OFFBOARD_MODE[kind]:
                offboard_since = offboard_since or time.monotonic()
            await asyncio.sleep(0.25)
        t_sig = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code = await asyncio.to_thread(proc.wait, 15.0)
        exit_s = time.monotonic() - t_sig
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0 and exit_s < 10.0
    # the autopilot left offboard (to its hold, which a 1 Hz heartbeat may not show) and, as
    # `teleopd sim` does at its end, lands
    await wait_for(lambda: autopilot.flight_mode == "LAND", 5.0, "the landing", autopilot)
    after = autopilot.watcher.modes_since(t_sig)[1:]
    assert after and after[0] in HOLD_MODES[kind] | {"LAND"}, after
    assert OFFBOARD_MODE[kind] not in after
    stderr = (log_dir.parent / "stderr.txt").read_text()
    summary_ticks = int(stderr.split("ticks", 1)[1].split()[0]) if "summary" in stderr else None
    ticks = [int(r["tick"]) for r in log_rows(log_dir)]
    assert summary_ticks is not None and ticks == list(range(summary_ticks))
    # (the stop's own event comes after the last tick, so the log cannot hold it: the mode does)


def test_bad_link_url_fails_clearly_and_leaves_the_autopilot_alone(
    autopilot: SitlAutopilot, kind: str, tmp_path: Path
) -> None:
    """With the real autopilot running: a URL that is not a MAVSDK URL exits 2 before anything
    connects, naming the allowed schemes; a well-formed URL where no autopilot is exits 1 naming
    it, after link.connect_timeout_s. The autopilot stays disarmed in its mode throughout."""
    cfg = sim_config(tmp_path)
    mode_before = autopilot.flight_mode
    t0 = time.monotonic()
    bad_scheme = autopilot.client_url.split("://", 1)[1]  # "127.0.0.1:14540": no scheme
    proc = subprocess.run(
        teleopd_sim(cfg, bad_scheme, kind, "--duration", "5"),
        cwd=REPO,
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr[-1500:]
    assert "invalid config: --external" in proc.stderr and "udpin://" in proc.stderr
    assert "Traceback" not in proc.stderr
    # well-formed, but nobody there: PX4's UDP port + 7 (unused), ArduCopter's TCP port + 7
    host, port = autopilot.client_url.rsplit(":", 1)
    nobody = f"{host}:{int(port) + 7}"
    proc = subprocess.run(
        teleopd_sim(cfg, nobody, kind, "--duration", "5"),
        cwd=REPO,
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 1, proc.stderr[-1500:]
    assert f"no autopilot on {nobody}" in proc.stderr or f"cannot open {nobody}" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not autopilot.armed
    assert autopilot.watcher.modes_since(t0) == [mode_before]
