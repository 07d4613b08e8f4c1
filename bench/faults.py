"""`teleopd bench faults --json`: the seventeen fault scenarios, timed, on the real daemon and mock.

Each scenario starts the PX4 mock (``vehicle.mock``) on loopback, connects the real
``VehicleLink`` (MAVSDK), takes off, runs the real ``daemon.app.Service`` with a stick
source, engages offboard with the engage button, injects one fault and measures from
the mock's setpoint record and the service's per-tick rows:

``passed`` (the scenario's conditions held), ``detect_ms`` (fault -> the daemon's reaction),
``recover_ms`` (fault -> the recovery the scenario expects), ``max_gap_ms`` (longest gap
between setpoints in the scenario's window) and ``bad_setpoints`` (non-finite or outside
the envelope, as received). ``details`` says what was checked. Output:
``{"scenarios": {"joystick_unplug": {"passed": .., "detect_ms": .., ...}, ...}}``.

The rig and ``ScriptedStick``, its stick source, are ``lab.faultrig`` (the tests drive the
same scenarios with an SDL virtual joystick through pygame: ``tests/faults``); the scenario
functions are public (``SCENARIOS``) so the tests reuse them. Scenario 10 runs ``teleopd sim
--external`` as a child process; scenario 12 runs ``teleopd run`` on broken configs.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import math
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

from bench import machine_info, print_result
from lab import faultrig

REPO = Path(__file__).resolve().parents[1]  # bench/ sits at the top of the repository
CORPUS = REPO / "tests" / "faults" / "configs"


# ---------------------------------------------------------------------------- scenarios 1-9, 11
async def joystick_unplug(stick: Any = None, stick_control: Any = None) -> dict[str, Any]:
    """1: unplug in offboard -> hover next tick, offboard stopped after input_loss_s; replug."""
    async with faultrig.Rig({"control": {"input_loss_s": 1.0}}, stick, stick_control) as rig:
        ctl = rig.stick_control
        ctl.set(0.4, 0.3, 0.0)
        await asyncio.sleep(0.5)
        t_u = time.monotonic()
        ctl.unplug()
        t_hover = await rig.until(
            lambda: any(faultrig._is_hover(r, rig.service) for r in rig.received(t_u)),
            2.0,
            "hover setpoint",
        )
        hover_row = faultrig._first(rig.rows_between(t_u), lambda r: r["sp_kind"] == "hover")
        t_off = await rig.until(lambda: rig.mock.flight_mode != "OFFBOARD", 5.0, "offboard stopped")
        failsafe_mode = rig.mock.flight_mode
        gap = faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t_u, t_off - 0.1)])
        # Replug with the stick off-centre and press engage: nothing resumes.
        ctl.set(0.5, -0.4, 0.0)
        ctl.plug()
        await asyncio.sleep(0.3)
        ctl.press("engage")
        await asyncio.sleep(1.0)
        resumed_off_centre = rig.state.startswith("OFFBOARD") or rig.mock.flight_mode == "OFFBOARD"
        ctl.set(0.0, 0.0, 0.0)  # centred, but no pilot action yet
        await asyncio.sleep(0.5)
        resumed_centred = rig.state.startswith("OFFBOARD") or rig.mock.flight_mode == "OFFBOARD"
        t_engage = time.monotonic()
        await rig.engage()
        reengage_ms = (time.monotonic() - t_engage) * 1e3
        detect_ms = (t_hover - t_u) * 1e3
        recover_ms = (t_off - t_u) * 1e3
        passed = (
            hover_row is not None
            and hover_row["mono_s"] - t_u <= 1.5 * faultrig.TICK_MS / 1e3
            and 1000.0 <= recover_ms <= 1000.0 + 500.0
            and failsafe_mode == "HOLD"
            and not resumed_off_centre
            and not resumed_centred
        )
        return faultrig._result(
            passed,
            detect_ms,
            recover_ms,
            gap,
            rig.bad_setpoints(),
            first_tick_after_unplug=next(
                (r["sp_kind"] for r in rig.rows_between(t_u) if r["sp_kind"] != "none"), None
            ),
            hover_tick_after_unplug_ms=None
            if hover_row is None
            else round((hover_row["mono_s"] - t_u) * 1e3, 1),
            failsafe_mode=failsafe_mode,
            resumed_off_centre=resumed_off_centre,
            resumed_centred_without_engage=resumed_centred,
            reengage_ms=round(reengage_ms, 1),
        )


async def worker_slow() -> dict[str, Any]:
    """2: worker delays above the deadline: those ticks raw and counted, no setpoint gap."""
    start_tick, n = 400, 50
    async with faultrig.Rig(
        {
            "faults": {
                "worker_delay_ms": 35.0,
                "worker_delay_from_tick": start_tick,
                "worker_delay_ticks": n,
            }
        }
    ) as rig:
        await rig.until(
            lambda: rig.service.stats.ticks > start_tick + n + 100, 30.0, "past the delay window"
        )
        rows = rig.rows
        t_start = faultrig._first(rows, lambda r: r["tick"] == start_tick)["mono_s"]
        t_end = faultrig._first(rows, lambda r: r["tick"] == start_tick + n)["mono_s"]
        window = [r for r in rows if start_tick <= r["tick"] <= start_tick + n + 5]
        misses = [r for r in window if r["deadline_miss"]]
        raw_when_missed = all(not r["assisted"] for r in misses)
        first_miss = misses[0]["mono_s"] if misses else None
        back = faultrig._first(rig.rows_between(t_end), lambda r: r["assisted"])
        gap = faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t_start - 0.2, t_end + 0.5)])
        w0, w1 = t_start - 0.2, t_end + 0.5
        stream = faultrig.stream_ok(rig.rows_between(w0, w1), len(rig.received(w0, w1 + 0.01)))
        passed = len(misses) >= n // 2 and raw_when_missed and back is not None and stream["ok"]
        return faultrig._result(
            passed,
            None if first_miss is None else (first_miss - t_start) * 1e3,
            None if back is None else (back["mono_s"] - t_end) * 1e3,
            gap,
            rig.bad_setpoints(),
            deadline_misses=len(misses),
            raw_when_missed=raw_when_missed,
            stream=stream,
            total_deadline_misses=rig.service.stats.deadline_misses,
        )


async def worker_crash() -> dict[str, Any]:
    """3: an exception in the worker, then its process killed: restarted, assistance back, no gap.

    The exception is raised by the worker's own engine on a poisoned job sent down its real pipe
    (the config hook ``worker_crash_at_tick`` fires only if that exact tick was submitted, which a
    busy worker may skip); the kill is SIGKILL to the worker process.
    """
    async with faultrig.Rig() as rig:
        w = rig.service.worker
        await asyncio.sleep(1.0)
        marks = []
        for how in ("exception", "kill"):
            before = w.restarts
            t_inj = time.monotonic()
            if how == "exception":
                w._backend.send((rig.service.stats.ticks, "poisoned", None, t_inj))
            else:
                w._backend.proc.kill()
            await rig.until(lambda b=before: w.restarts > b, 10.0, f"restart after {how}")
            t_fault = time.monotonic()
            await rig.until(
                lambda t=t_fault: rig.rows[-1]["assisted"] and rig.rows[-1]["mono_s"] > t,
                30.0,
                f"assistance after {how}",
            )
            marks.append((how, t_inj))
            await asyncio.sleep(0.5)
        rows = rig.rows
        t_first = marks[0][1]
        out: dict[str, Any] = {"restarts": w.restarts}
        for how, t_inj in marks:
            fault = faultrig._first(
                rig.rows_between(t_inj), lambda r: "worker_fault" in r["events"]
            )
            healthy = faultrig._first(
                rig.rows_between(t_inj), lambda r: "worker_healthy" in r["events"]
            )
            out[how] = {
                "detect_ms": None if fault is None else round((fault["mono_s"] - t_inj) * 1e3, 1),
                "recover_ms": None
                if healthy is None
                else round((healthy["mono_s"] - t_inj) * 1e3, 1),
            }
        gap = faultrig.max_gap_ms(
            [r.recv_time_s for r in rig.received(t_first - 0.2, rows[-1]["mono_s"])]
        )
        w0, w1 = t_first - 0.2, rows[-1]["mono_s"] - 0.05
        stream = faultrig.stream_ok(rig.rows_between(w0, w1), len(rig.received(w0, w1 + 0.01)))
        states = {r["state"] for r in rows if r["mono_s"] >= t_first}
        passed = (
            w.restarts >= 2
            and all(out[h]["recover_ms"] is not None for h, _ in marks)
            and stream["ok"]
            and states <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
        )
        return faultrig._result(
            passed,
            out["exception"]["detect_ms"],
            out["exception"]["recover_ms"],
            gap,
            rig.bad_setpoints(),
            stream=stream,
            states_after=sorted(states),
            **out,
        )


class _NotifySink:
    """A unix datagram socket standing in for systemd's $NOTIFY_SOCKET, read by its own thread.

    Records (monotonic time, message), so WATCHDOG=1 pings during a loop stall would show.
    """

    def __init__(self) -> None:
        import threading

        self.dir = tempfile.TemporaryDirectory(prefix="teleopd-notify-")
        self.path = os.path.join(self.dir.name, "notify")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.sock.settimeout(0.05)
        self.messages: list[tuple[float, str]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="notify-sink", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(4096)
            except (TimeoutError, OSError):
                continue
            self.messages.append((time.monotonic(), data.decode(errors="replace")))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.sock.close()
        self.dir.cleanup()


async def loop_stall() -> dict[str, Any]:
    """4: a blocking call in the event loop: the watchdog thread hovers and stops offboard in time.

    Also: no WATCHDOG=1 reaches $NOTIFY_SOCKET while the loop is stalled.
    """
    from daemon.sdnotify import SdNotifier

    stall_tick, stall_ms = 400, 1500.0
    sink = _NotifySink()
    notifier = SdNotifier(sink.path)
    try:
        async with faultrig.Rig(
            {
                "faults": {"loop_stall_at_tick": stall_tick, "loop_stall_ms": stall_ms},
                # 400 ms rather than 200: a loaded box must not trip the watchdog before the fault
                "control": {"stall_ms": 400.0},
            },
            notifier=notifier,
        ) as rig:
            await rig.until(
                lambda: rig.service.stats.ticks > stall_tick + 50, 30.0, "past the stall"
            )
            stall_row = faultrig._first(rig.rows, lambda r: r["tick"] == stall_tick)
            t_stall = stall_row["mono_s"]  # the tick that blocked started here
            t_resume = faultrig._first(rig.rows, lambda r: r["tick"] == stall_tick + 1)["mono_s"]
            during = rig.received(t_stall, t_stall + stall_ms / 1e3)
            hover_at = next(
                (r.recv_time_s for r in during if faultrig._is_hover(r, rig.service)), None
            )
            left = rig.modes.first_change_after(t_stall)
            mode_after = rig.mock.flight_mode
            budget_ms = rig.cfg.control.stall_ms + faultrig.MAVSDK_RESEND_MS
            detect = None if hover_at is None else (hover_at - t_stall) * 1e3
            recover = None if left is None else (left - t_stall) * 1e3
            fed = [
                t
                for t, m in sink.messages
                if "WATCHDOG=1" in m and t_stall + 0.01 < t < t_resume - 0.01
            ]
            passed = (
                detect is not None
                and detect <= budget_ms
                and left is not None
                and left - t_stall <= budget_ms / 1e3 + 0.5
                and mode_after != "OFFBOARD"
                and not fed
                and rig.service.stats.watchdog_trips >= 1
            )
            return faultrig._result(
                passed,
                detect,
                recover,
                None,
                rig.bad_setpoints(),
                budget_ms=budget_ms,
                mock_mode_after=mode_after,
                watchdog_trips=rig.service.stats.watchdog_trips,
                setpoints_received_during_stall=len(during),
                sd_watchdog_during_stall=len(fed),
                sd_watchdog_total=sum("WATCHDOG=1" in m for _, m in sink.messages),
                mode_changes=[
                    (round((t - t_stall) * 1e3, 1), m) for t, m in rig.modes.changes if t > t_stall
                ],
                stall_hover_sent_ms=_ms_after(rig.service, "stall_hover_sent_s", t_stall),
                stall_stopped_ms=_ms_after(rig.service, "stall_stopped_s", t_stall),
            )
    finally:
        notifier.close()
        sink.close()


def _ms_after(obj: Any, attr: str, t0: float) -> float | None:
    value = getattr(obj, attr, None)
    return None if value is None else round((value - t0) * 1e3, 1)


async def link_loss() -> dict[str, Any]:
    """5: mock frozen 3 s: loss seen within 1.5 s (FAILSAFE), reconnection, no offboard re-entry."""
    async with faultrig.Rig() as rig:
        t_f, t_det, t_back = await rig.freeze_and_recover(3.0, detect_s=3.0, back_s=8.0)
        await asyncio.sleep(2.0)
        after = rig.rows_between(t_back)
        reentered = (
            any(r["state"].startswith("OFFBOARD") for r in after)
            or rig.mock.flight_mode == "OFFBOARD"
        )
        sent_after = len(rig.received(t_back + 0.2))
        passed = (t_det - t_f) <= 1.5 and not reentered and sent_after == 0
        return faultrig._result(
            passed,
            (t_det - t_f) * 1e3,
            (t_back - t_f) * 1e3,
            None,
            rig.bad_setpoints(),
            reentered_offboard=reentered,
            setpoints_after_reconnect=sent_after,
            mock_mode_after=rig.mock.flight_mode,
        )


async def lossy_link() -> dict[str, Any]:
    """6: 20 % loss and 50 +- 20 ms each way: flight continues, offboard holds, no failsafe."""
    async with faultrig.Rig() as rig:
        t0 = time.monotonic()
        rig.mock.set_drop(to_vehicle=0.2, from_vehicle=0.2)
        rig.mock.set_latency(0.05, 0.02)
        await asyncio.sleep(6.0)
        rig.mock.set_drop(to_vehicle=0.0, from_vehicle=0.0)
        rig.mock.set_latency(0.0, 0.0)
        t1 = time.monotonic()
        rows = rig.rows_between(t0, t1)
        states = {r["state"] for r in rows}
        sent_times = [t for t, _ in rig.service.stats.sent if t0 <= t <= t1]
        send_gap = faultrig.max_gap_ms(sent_times)
        stream = faultrig.stream_ok(rows, len(sent_times))
        recv_gap = faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t0, t1)])
        offboard_held = all(r["mock_mode"] == "OFFBOARD" for r in rows)
        passed = states <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"} and offboard_held and stream["ok"]
        # why the daemon left offboard, if it did: the events of the ticks around the first exit
        out = next((i for i, r in enumerate(rows) if not r["state"].startswith("OFFBOARD")), None)
        around = [] if out is None else rows[max(0, out - 3) : out + 2]
        exit_events = [f"{r['tick']}:{r['state']}:{r['events']}" for r in around]
        return faultrig._result(
            passed,
            None,
            None,
            send_gap,
            rig.bad_setpoints(),
            states=sorted(states),
            stream=stream,
            offboard_held=offboard_held,
            received_max_gap_ms=round(recv_gap, 1),
            received_fraction=round(len(rig.received(t0, t1)) / max(1, len(sent_times)), 3),
            exit_events=exit_events,
            link_events=[e for t, e in rig.link.link_events if t >= t0],
        )


async def autopilot_reboot() -> dict[str, Any]:
    """7: the autopilot reboots mid-flight: detected, CONNECTED, nothing sent as if in offboard."""
    async with faultrig.Rig() as rig:
        t_r = time.monotonic()
        rig.mock.reboot()
        t_det = await rig.until(
            lambda: not rig.state.startswith("OFFBOARD"), 5.0, "offboard released"
        )
        t_conn = await rig.until(lambda: rig.state == "CONNECTED", 10.0, "CONNECTED")
        await asyncio.sleep(1.0)
        late = rig.received(t_det + 0.1)
        rows_after = rig.rows_between(t_det + 0.05)
        sent_rows = [r for r in rows_after if r["sp_kind"] != "none"]
        passed = not late and not sent_rows and rig.mock.boot_count >= 2
        events = [e for r in rig.rows_between(t_r) for e in r["events"].split("|") if e]
        return faultrig._result(
            passed,
            (t_det - t_r) * 1e3,
            (t_conn - t_r) * 1e3,
            None,
            rig.bad_setpoints(),
            setpoints_after_detection=len(late),
            daemon_rows_sending_after=len(sent_rows),
            late_honoured=sum(r.honoured for r in late),
            events=events[:12],
            mock_mode_after=rig.mock.flight_mode,
            boot_count=rig.mock.boot_count,
        )


async def offboard_refused() -> dict[str, Any]:
    """8: autopilot refuses offboard, later an RC switch leaves it: noticed, released, logged."""
    async with faultrig.Rig(engage=False) as rig:
        rig.mock.set_refuse_offboard(True)
        t_e = time.monotonic()
        rig.stick_control.press("engage")
        t_ref = await rig.until(
            lambda: any(
                "offboard_refused" in r["events"] or "autopilot_left_offboard" in r["events"]
                for r in rig.rows_between(t_e)
            ),
            8.0,
            "refusal noticed",
        )
        await rig.until(lambda: rig.state == "READY", 5.0, "READY after the refusal")
        refused_ok = rig.mock.flight_mode != "OFFBOARD"
        rig.mock.set_refuse_offboard(False)
        await rig.engage()
        t_rc = time.monotonic()
        rig.mock.rc_switch("POSCTL")
        t_left = await rig.until(
            lambda: not rig.state.startswith("OFFBOARD"), 5.0, "left offboard noticed"
        )
        await asyncio.sleep(0.5)
        logged = any("autopilot_left_offboard" in r["events"] for r in rig.rows_between(t_rc))
        sent_after = [r for r in rig.rows_between(t_left + 0.05) if r["sp_kind"] != "none"]
        passed = refused_ok and logged and not sent_after and rig.mock.flight_mode == "POSCTL"
        return faultrig._result(
            passed,
            (t_left - t_rc) * 1e3,
            (t_ref - t_e) * 1e3,
            None,
            rig.bad_setpoints(),
            refusal_noticed_ms=round((t_ref - t_e) * 1e3, 1),
            rc_switch_logged=logged,
            sent_after_release=len(sent_after),
            mock_mode_after=rig.mock.flight_mode,
        )


STICK_SEQUENCE: list[tuple[float, float, float]] = [
    (1.0, 1.0, 0.0),
    (-1.0, -1.0, 0.0),
    (1.0, -1.0, 1.0),
    (5.0, -7.0, 0.0),
    (1e308, -1e308, 0.0),
    (math.nan, 0.3, 0.0),
    (0.2, math.inf, 0.0),
    (0.0, -math.inf, math.nan),
    (1.0, 1.0, 0.0),
]


async def stick_limits(
    stick: Any = None, stick_control: Any = None, sequence: Any = None
) -> dict[str, Any]:
    """9: stick at/beyond the limits, stuck, non-finite: never a bad setpoint; full authority."""
    seq = sequence if sequence is not None else STICK_SEQUENCE
    async with faultrig.Rig(None, stick, stick_control) as rig:
        t0 = time.monotonic()
        full_yaw = []
        for u in seq:
            rig.stick_control.set(*u)
            t_u = time.monotonic()
            await asyncio.sleep(0.3)
            if u[1] == 1.0 and u[2] == 0.0 and u[0] == 1.0:
                full_yaw.extend(r.yaw_rate_rad_s for r in rig.received(t_u + 0.1, t_u + 0.3))
        rig.stick_control.set(0.0, 0.0, 0.0)
        await asyncio.sleep(0.3)
        t1 = time.monotonic()
        states = {r["state"] for r in rig.rows_between(t0, t1)}
        cap = min(rig.cfg.engine.yaw_rate_max_rad_s, rig.cfg.setpoints.max_yaw_rate_rad_s)
        authority = bool(full_yaw) and max(full_yaw) >= 0.9 * cap
        gap = faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t0, t1)])
        stream = faultrig.stream_ok(rig.rows_between(t0, t1 - 0.05), len(rig.received(t0, t1)))
        bad = rig.bad_setpoints()
        passed = (
            bad == 0
            and states <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
            and authority
            and stream["ok"]
        )
        return faultrig._result(
            passed,
            None,
            None,
            gap,
            bad,
            states=sorted(states),
            stream=stream,
            full_yaw_rate_rad_s=round(max(full_yaw, default=0.0), 3),
            yaw_cap_rad_s=cap,
            received=len(rig.received(t0, t1)),
            nonfinite_ticks=sum(
                "nonfinite" in r["events"] or "non_finite" in r["events"]
                for r in rig.rows_between(t0, t1)
            ),
        )


async def log_disk_full() -> dict[str, Any]:
    """11: the log's disk fills and its directory goes: flight continues, warning, degraded."""
    records: list[logging.LogRecord] = []

    class Catch(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = Catch(level=logging.WARNING)
    logger = logging.getLogger("teleopd.flightlog")
    old_level = logger.level
    logger.setLevel(logging.WARNING)
    logger.addHandler(handler)
    try:
        async with faultrig.Rig() as rig:
            fl = rig.service.flightlog
            await rig.until(lambda: fl.rows_written > 0 and fl._fd is not None, 5.0, "log written")
            moved = rig.log_dir.with_name("logs-moved")
            t_f = time.monotonic()
            full = os.open("/dev/full", os.O_WRONLY)
            with fl._lock:  # the writer thread is between blocks: its file now says ENOSPC
                os.dup2(full, fl._fd)
                rig.log_dir.rename(moved)
                rig.log_dir.write_text("not a directory\n")  # a new part cannot be opened either
            os.close(full)
            t_det = await rig.until(lambda: bool(rig.rows[-1].get("log_degraded")), 5.0, "degraded")
            await asyncio.sleep(1.0)
            states = {r["state"] for r in rig.rows_between(t_f)}
            rig.log_dir.unlink()
            moved.rename(rig.log_dir)
            t_fix = time.monotonic()
            t_rec = await rig.until(
                lambda: rig.rows[-1].get("log_degraded") is False and fl.rows_written > 0,
                5.0,
                "log writable again",
            )
            gap = faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t_f, t_rec)])
            stream = faultrig.stream_ok(
                rig.rows_between(t_f, t_rec - 0.05), len(rig.received(t_f, t_rec))
            )
            warned = any("degraded" in r.getMessage() for r in records)
            passed = (
                states <= {"OFFBOARD_ASSIST", "OFFBOARD_RAW"}
                and warned
                and fl.rows_dropped > 0
                and stream["ok"]
            )
            return faultrig._result(
                passed,
                (t_det - t_f) * 1e3,
                (t_rec - t_fix) * 1e3,
                gap,
                rig.bad_setpoints(),
                stream=stream,
                rows_dropped=fl.rows_dropped,
                warned=warned,
                states=sorted(states),
            )
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)


# ---------------------------------------------------------------------------- scenario 10: signals
def _teleopd() -> list[str]:
    return [sys.executable, "-m", "daemon.cli"]


async def _sim_child(
    mock: Any, log_dir: Path, duration_s: float = 60.0, autopilot: str = "px4"
) -> subprocess.Popen:
    """`teleopd sim --external` flying ``mock`` (anything with a ``client_url``: the mock, a
    SITL) as a child process, its log in ``log_dir``, its stderr beside it in stderr.txt."""
    import yaml

    from daemon.config import SIM_CONFIG_PATH

    data = yaml.safe_load(SIM_CONFIG_PATH.read_text())
    data["log"] = {**data.get("log", {}), "dir": str(log_dir), "flush_every_ticks": 25}
    data["sim"] = {**data.get("sim", {}), "takeoff_alt_m": 2.0}
    cfg_path = log_dir.parent / "sim-faults.yaml"
    cfg_path.write_text(yaml.safe_dump(data))
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(REPO))
    with open(log_dir.parent / "stderr.txt", "wb") as stderr:  # the child keeps its own copy
        return _popen(
            [
                *_teleopd(),
                "sim",
                "--config",
                str(cfg_path),
                "--external",
                mock.client_url,
                "--autopilot",
                autopilot,
                "--duration",
                str(duration_s),
                "--quiet",
            ],
            cwd=REPO,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=stderr,
        )


def _popen(argv: list[str], **kwargs: Any) -> subprocess.Popen:
    return subprocess.Popen(argv, **kwargs)


def _read_ticks(log_dir: Path) -> tuple[list[int], float]:
    """Tick numbers of every row in the log parts, and the wall time of the last row."""
    from daemon.flightlog import read_flight_log

    ticks: list[int] = []
    last_wall = 0.0
    for path in sorted(log_dir.glob("flight-*.csv.gz")):
        _, rows = read_flight_log(path)
        ticks.extend(int(r["tick"]) for r in rows)
        if rows:
            last_wall = max(last_wall, float(rows[-1]["wall_time_s"]))
    return ticks, last_wall


async def _offboard_for(
    mock: Any, proc: subprocess.Popen, seconds: float, timeout_s: float = 60.0
) -> None:
    end = time.monotonic() + timeout_s
    since = None
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"teleopd sim exited early ({proc.returncode}): see its stderr.txt")
        if mock.flight_mode == "OFFBOARD":
            since = since or time.monotonic()
            if time.monotonic() - since >= seconds:
                return
        else:
            since = None
        await asyncio.sleep(0.02)
    raise RuntimeError(f"teleopd sim never flew offboard (mock mode {mock.flight_mode})")


async def _service_sigterm() -> dict[str, Any]:
    """SIGTERM to this very process while the in-process Service flies offboard (the run path).

    ``install_signal_handlers`` turns it into the stop event; measured: signal -> mock out of
    offboard, signal -> ``Service.run`` returned (hover, stop offboard, worker stopped, log
    flushed and fsynced), and the log holds every tick up to the last one.
    """
    from daemon.app import install_signal_handlers

    async with faultrig.Rig() as rig:
        remove = install_signal_handlers(rig.stop)
        try:
            await asyncio.sleep(0.5)
            t_sig = time.monotonic()
            os.kill(os.getpid(), signal.SIGTERM)
            await asyncio.wait_for(asyncio.shield(rig.task), 10.0)
            t_done = time.monotonic()
        finally:
            remove()
        left = rig.modes.first_change_after(t_sig)
        ticks, _ = _read_ticks(rig.log_dir)
        last = rig.service.stats.ticks - 1
        complete = ticks == list(range(0, last + 1))
        return {
            "shutdown_s": round(t_done - t_sig, 3),
            "offboard_left_ms": None if left is None else round((left - t_sig) * 1e3, 1),
            "mock_mode_after": rig.mock.flight_mode,
            "log_rows": len(ticks),
            "log_complete_to_last_tick": complete,
        }


async def _signal_child(sig: signal.Signals, tmp: Path) -> dict[str, Any]:
    """One `teleopd sim --external` child flying its own mock, sent ``sig`` in offboard: its
    exit code and time, when the mock left offboard, and its log as the signal left it."""
    from vehicle.mock import MockAutopilot, MockConfig

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mock = MockAutopilot(
        MockConfig(autopilot="px4", url=f"udpout://127.0.0.1:{port}", ekf_ready_s=0.5)
    ).start()
    log_dir = tmp / sig.name / "logs"
    log_dir.parent.mkdir(parents=True)
    proc = await _sim_child(mock, log_dir)
    try:
        try:
            await _offboard_for(mock, proc, 2.0)
        except RuntimeError as exc:
            tail = (log_dir.parent / "stderr.txt").read_text(errors="replace")[-800:]
            raise RuntimeError(f"{exc}; its stderr ends: {tail}") from None
        t_sig = time.monotonic()
        proc.send_signal(sig)
        left = None
        while proc.poll() is None and time.monotonic() - t_sig < 5.0:
            if left is None and mock.flight_mode != "OFFBOARD":
                left = time.monotonic()
            await asyncio.sleep(0.005)
        exit_s = time.monotonic() - t_sig
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        if left is None and mock.flight_mode != "OFFBOARD":
            left = time.monotonic()
        received = mock.setpoints_received.snapshot()
        last_rx = max((r.recv_time_s for r in received), default=t_sig)
        ticks, _ = _read_ticks(log_dir)
        # the child's closing summary says how many ticks the service ran (SIGTERM only);
        # wall_time_s cannot place rows against the signal: the log keeps 9 digits of it
        summary = re.search(
            r"^\s*ticks\s+(\d+)",
            (log_dir.parent / "stderr.txt").read_text(errors="replace"),
            re.MULTILINE,
        )
        summary_ticks = int(summary.group(1)) if summary else None
        contiguous = (
            bool(ticks) and ticks == list(range(ticks[0], ticks[0] + len(ticks))) and ticks[0] == 0
        )
        return {
            "exit_code": proc.returncode,
            "exit_s": round(exit_s, 3),
            "offboard_left_ms": None if left is None else round((left - t_sig) * 1e3, 1),
            "log_rows": len(ticks),
            "log_contiguous_from_0": contiguous,
            "log_complete_to_summary": summary_ticks is not None
            and len(ticks) == summary_ticks
            and contiguous,
            "summary_ticks": summary_ticks,
            "last_setpoint_after_signal_ms": round((last_rx - t_sig) * 1e3, 1),
            "bad_setpoints": sum(not _rx_ok(r) for r in received),
        }
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        mock.stop()


async def signals() -> dict[str, Any]:
    """10: SIGTERM in offboard: offboard stopped, log complete, exit 0 in 2 s; SIGKILL: log ok.

    Three runs: SIGTERM to this process with the Service in offboard (the 2 s budget: signal ->
    run() returned); SIGTERM and SIGKILL to a `teleopd sim --external` child flying the mock
    (exit code, offboard stopped, the log files as a crash leaves them).
    """
    with tempfile.TemporaryDirectory(prefix="teleopd-signals-") as tmp:
        # the two children fly side by side, each against its own mock: half the wall time
        term, kill = await asyncio.gather(
            _signal_child(signal.SIGTERM, Path(tmp)), _signal_child(signal.SIGKILL, Path(tmp))
        )
        results: dict[str, Any] = {"SIGTERM": term, "SIGKILL": kill}
        service = results["SIGTERM_service"] = await _service_sigterm()
        passed = (
            service["shutdown_s"] <= 2.0
            and service["offboard_left_ms"] is not None
            and service["log_complete_to_last_tick"]
            and term["exit_code"]
            == 0  # `teleopd sim` disengages and lands first: its exit_s is longer
            and term["offboard_left_ms"] is not None
            and term["log_contiguous_from_0"]
            and term["log_complete_to_summary"]
            and kill["log_contiguous_from_0"]
            and kill["log_rows"] > 0
        )
        return faultrig._result(
            passed,
            service["offboard_left_ms"],
            service["shutdown_s"] * 1e3,
            None,
            term["bad_setpoints"] + kill["bad_setpoints"],
            **results,
        )


def _rx_ok(r: Any) -> bool:
    from vehicle.setpoints import SetpointConfig

    return faultrig.in_envelope(r, SetpointConfig())


# ---------------------------------------------------------------------------- scenario 12: configs
async def bad_configs(limit: int | None = None) -> dict[str, Any]:
    """12: every broken config of the corpus: exit 2, key path in the message, nothing connects."""
    import yaml

    manifest = yaml.safe_load((CORPUS / "manifest.yaml").read_text()) if CORPUS.is_dir() else {}
    names = sorted(manifest)[:limit] if limit else sorted(manifest)
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(
        ("127.0.0.1", 14599)
    )  # the corpus' link.url points here: anything arriving means it connected
    listener.setblocking(False)
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(REPO))
    failures, times = [], []
    try:
        for name in names:
            t0 = time.monotonic()
            p = await asyncio.create_subprocess_exec(
                *_teleopd(),
                "run",
                "--config",
                str(CORPUS / name),
                cwd=REPO,
                env=env,
                stdout=asyncio.subprocess.DEVNULL,
                stderr=asyncio.subprocess.PIPE,
            )
            _, err = await asyncio.wait_for(p.communicate(), 30.0)
            times.append((time.monotonic() - t0) * 1e3)
            if p.returncode != 2 or manifest[name]["expect"] not in err.decode(errors="replace"):
                failures.append(name)
        await asyncio.sleep(0.2)
        packets = 0
        with contextlib.suppress(BlockingIOError):
            while listener.recv(65535):
                packets += 1
    finally:
        listener.close()
    times.sort()
    passed = bool(names) and not failures and packets == 0
    return faultrig._result(
        passed,
        times[len(times) // 2] if times else None,
        None,
        None,
        0,
        files=len(names),
        failures=failures,
        packets_to_autopilot=packets,
    )


# ---------------------------------------------------------------------------- scenario 13
FOREIGN_WINDOW_S = 3.0  # the foreign component talks over a flying vehicle this long
FOREIGN_ATTITUDE_TOL_RAD = 0.1  # telemetry vs. the mock's truth (the foreigner claims 0.5 rad)
FOREIGN_POSITION_TOL_M = 1.0  # (the foreigner claims 36 m away)


async def foreign_component_on(autopilot: str) -> dict[str, Any]:
    """Scenario 13 on one autopilot flavour: fly assisted offboard while a foreign component
    talks, then freeze the autopilot while the foreigner keeps talking."""
    from vehicle.mock.foreign import ForeignComponent

    async with faultrig.Rig(autopilot=autopilot) as rig:
        rig.stick_control.set(0.3, 0.2, 0.0)
        await asyncio.sleep(0.5)
        foreign = ForeignComponent(rig.mock).start()
        try:
            t_f = time.monotonic()
            att_err = pos_err = 0.0
            modes, armed = set(), set()
            while time.monotonic() < t_f + FOREIGN_WINDOW_S:
                tel, truth = rig.link.telemetry, rig.mock.state
                att_err = max(
                    att_err,
                    abs(tel.state.roll_rad - truth.roll_rad),
                    abs(tel.state.pitch_rad - truth.pitch_rad),
                )
                pos_err = max(pos_err, math.dist(tel.state.pos_ned_m, truth.pos_ned_m))
                modes.add(tel.flight_mode)
                armed.add(tel.armed)
                await asyncio.sleep(0.02)
            t_end = time.monotonic()
            window = rig.rows_between(t_f, t_end)
            states = sorted({r["state"] for r in window})
            events = sorted({e for r in window for e in r["events"].split("|") if e})
            stream = faultrig.stream_ok(window, len(rig.received(t_f, t_end + 0.01)))
            dropped = rig.link.source.dropped_total
            # the autopilot dies; the foreigner keeps beating: the loss must still be seen
            t_freeze, t_det, t_back = await rig.freeze_and_recover(3.0, detect_s=4.0, back_s=10.0)
        finally:
            foreign.stop()
        detect_s = t_det - t_freeze
        link_loss_s = rig.cfg.control.link_loss_s
        passed = (
            states == ["OFFBOARD_ASSIST"]
            and not [e for e in events if "offboard" in e or "link" in e]
            and modes == {"OFFBOARD"}
            and armed == {True}
            and att_err <= FOREIGN_ATTITUDE_TOL_RAD
            and pos_err <= FOREIGN_POSITION_TOL_M
            and stream["ok"]
            and dropped > 0
            and detect_s <= link_loss_s + 0.5
        )
        return faultrig._result(
            passed,
            detect_s * 1e3,
            (t_back - t_freeze) * 1e3,
            faultrig.max_gap_ms([r.recv_time_s for r in rig.received(t_f, t_end)]),
            rig.bad_setpoints(),
            states=states,
            events=events,
            telemetry_modes=sorted(modes),
            telemetry_armed=sorted(armed),
            max_attitude_error_rad=round(att_err, 4),
            max_position_error_m=round(pos_err, 3),
            stream=stream,
            foreign_frames_sent=foreign.sent,
            foreign_messages_dropped=dropped,
            dropped_by_sender=rig.link.source.dropped(),
            link_loss_s=link_loss_s,
        )


async def foreign_component() -> dict[str, Any]:
    """13: a second sender on the link (component 191 of the autopilot's system) sends banked
    ATTITUDE, far-away LOCAL_POSITION_NED, on-ground EXTENDED_SYS_STATE and HEARTBEATs with
    another mode, disarmed: nothing the daemon does changes (no bad setpoint, no state change,
    telemetry still the autopilot's), and with the autopilot frozen the link loss is still seen
    within link_loss_s + 0.5 s while the foreigner keeps beating. PX4 (UDP) and ArduCopter (TCP).
    """
    flavours = {ap: await foreign_component_on(ap) for ap in ("px4", "ardupilot")}
    worst = lambda key: max(  # noqa: E731
        (f[key] for f in flavours.values() if f[key] is not None), default=None
    )
    return faultrig._result(
        all(f["passed"] for f in flavours.values()),
        worst("detect_ms"),
        worst("recover_ms"),
        worst("faultrig.max_gap_ms"),
        sum(f["bad_setpoints"] for f in flavours.values()),
        **flavours,
    )


SCENARIOS: dict[str, Callable[[], Awaitable[dict[str, Any]]]] = {
    "joystick_unplug": joystick_unplug,
    "worker_slow": worker_slow,
    "worker_crash": worker_crash,
    "loop_stall": loop_stall,
    "link_loss": link_loss,
    "lossy_link": lossy_link,
    "autopilot_reboot": autopilot_reboot,
    "offboard_refused": offboard_refused,
    "stick_limits": stick_limits,
    "signals": signals,
    "log_disk_full": log_disk_full,
    "bad_configs": bad_configs,
    "foreign_component": foreign_component,
}


def _ground_stick_scenario(name: str) -> Callable[[], Awaitable[dict[str, Any]]]:
    async def scenario() -> dict[str, Any]:
        from bench import faults_gcs

        return await getattr(faults_gcs, name)()

    scenario.__name__ = name
    return scenario


# 14-17: the stick at the ground station (MANUAL_CONTROL through a radio; bench/faults_gcs.py)
for _name in ("gcs_radio_loss", "gcs_heavy_jitter", "gcs_second_station", "gcs_malformed"):
    SCENARIOS[_name] = _ground_stick_scenario(_name)


#: `teleopd bench faults` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "run the fault scenarios and report detection and recovery"


def configure(parser: argparse.ArgumentParser) -> None:
    """Options: which scenarios, output."""
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument(
        "--only",
        action="append",
        choices=sorted(SCENARIOS),
        default=[],
        help="run only this scenario (repeatable)",
    )


async def _run_all(names: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in names:
        print(f"faults: {name} ...", file=sys.stderr, flush=True)
        t0 = time.monotonic()
        try:
            out[name] = await SCENARIOS[name]()
        except Exception as exc:  # a scenario that cannot complete is a failed scenario, reported
            out[name] = faultrig._result(
                False, None, None, None, 0, error=f"{type(exc).__name__}: {exc}"
            )
        out[name]["wall_s"] = round(time.monotonic() - t0, 1)
        print(
            f"faults: {name}: {'passed' if out[name]['passed'] else 'FAILED'}",
            file=sys.stderr,
            flush=True,
        )
    return out


def run(args: argparse.Namespace) -> int:
    """Run the scenarios and print ``{"scenarios": {...}}``; exit 0 (the JSON says what passed)."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    logging.basicConfig(level=logging.ERROR)
    names = args.only or list(SCENARIOS)
    scenarios = asyncio.run(_run_all(names))
    result = {
        "benchmark": "faults",
        "scenarios": scenarios,
        "passed": sum(s["passed"] for s in scenarios.values()),
        "total": len(scenarios),
        "machine": machine_info(),
    }
    print_result(result, args.json)
    return 0


#: the benchmark's own names: the scenarios, their tolerances and the command; the rig they fly
#: on is ``lab.faultrig``'s
__all__ = [
    "FOREIGN_ATTITUDE_TOL_RAD",
    "FOREIGN_POSITION_TOL_M",
    "HELP",
    "SCENARIOS",
    "configure",
    "run",
]
