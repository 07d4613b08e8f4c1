"""The fault rig: the real daemon against the mock on loopback, with a fault to inject.

``Rig`` starts the PX4 or ArduCopter mock (``vehicle.mock``) on loopback (or reaches an external
autopilot), connects the real ``VehicleLink`` (MAVSDK), takes off, runs the real
``daemon.app.Service`` with a stick source (``ScriptedStick``, or an SDL virtual joystick in the
tests) and engages offboard; the scenario then injects its fault and reads the mock's setpoint
record and the service's per-tick rows. ``stream_ok``, ``max_gap_ms``, ``in_envelope`` and
``_result`` turn them into a scenario's figures.

The fault scenarios (``bench.faults``, ``bench.faults_gcs``), the SITL tests and the
integration tests fly on it; it names no benchmark.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import socket
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lab.faultplan import FaultPlan
from lab.flight import TIMING_TRACE_TICKS

RATE_HZ = 50.0
TICK_MS = 1000.0 / RATE_HZ
#: Assumed MAVSDK offboard re-send period (it repeats the last setpoint at 20 Hz).
MAVSDK_RESEND_MS = 50.0


# ---------------------------------------------------------------------------- stick source
class ScriptedStick:
    """A stick source (``poll(now_s) -> StickSample``) with controls: set, press, unplug, plug.

    Like ``JoystickReader``: a (re)plugged stick is usable only once seen centred, and
    button actions count only from a usable stick.
    """

    def __init__(self, centre_tolerance: float = 0.05) -> None:
        self.tol = centre_tolerance
        self.stick: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.connected = True
        self.needs_centre = False
        self._pending: list[str] = []

    def set(self, speed: float, yaw: float, climb: float) -> None:
        """Move the stick (stick units; any float, even NaN)."""
        self.stick = (speed, yaw, climb)

    def press(self, action: str = "engage") -> None:
        """Fire a button action at the next poll."""
        self._pending.append(action)

    def unplug(self) -> None:
        """Pull the stick out."""
        self.connected = False
        self._pending.append("unplugged")

    def plug(self) -> None:
        """Plug it back in (must be centred before it counts)."""
        self.connected = True
        self.needs_centre = True
        self._pending.append("plugged")

    def poll(self, now_s: float) -> Any:
        """One reading."""
        from daemon.joystick import StickSample

        events, self._pending = self._pending, []
        if not self.connected:
            return StickSample(
                now_s,
                False,
                False,
                False,
                (0.0, 0.0, 0.0),
                tuple(e for e in events if e == "unplugged"),
            )
        centred = all(math.isfinite(v) and abs(v) <= self.tol for v in self.stick)
        if self.needs_centre and centred:
            self.needs_centre = False
        usable = not self.needs_centre
        events = [e for e in events if usable or e in ("plugged",)]
        return StickSample(now_s, True, usable, centred, self.stick, tuple(events), "scripted")

    def close(self) -> None:
        """Nothing to release."""


# ---------------------------------------------------------------------------- the rig
def base_mapping(log_dir: str) -> dict[str, Any]:
    """A complete daemon config for the scenarios (tests override sections)."""
    from daemon.config import default_mapping

    m = default_mapping()
    # stall_ms 1000 where the stall watchdog is not under test: on a loaded shared box the
    # scheduler alone can hold the loop past 200 ms, and a trip would end the scenario early
    m["control"].update(
        rate_hz=RATE_HZ, deadline_ms=15.0, stall_ms=1000.0, input_loss_s=1.0, link_loss_s=1.0
    )
    m["worker"].update(mode="process", restart_backoff_s=0.2)
    m["log"].update(dir=log_dir, flush_every_ticks=25)
    m["engine"] = {}
    m["setpoints"] = {"thrust_mode": "collective"}
    m["link"] = {"url": "udpin://127.0.0.1:14540"}
    return m


def in_envelope(sp: Any, cfg: Any, tol: float = 1e-4) -> bool:
    """Finite and inside the setpoint envelope (``tol`` for the float32 on the wire)."""
    values = (sp.roll_rate_rad_s, sp.pitch_rate_rad_s, sp.yaw_rate_rad_s, sp.thrust)
    if not all(math.isfinite(v) for v in values):
        return False
    lo, hi = cfg.thrust_bounds
    return (
        abs(sp.roll_rate_rad_s) <= cfg.max_roll_rate_rad_s + tol
        and abs(sp.pitch_rate_rad_s) <= cfg.max_pitch_rate_rad_s + tol
        and abs(sp.yaw_rate_rad_s) <= cfg.max_yaw_rate_rad_s + tol
        and lo - tol <= sp.thrust <= hi + tol
    )


def stream_ok(rows: list[dict[str, Any]], received: int) -> dict[str, Any]:
    """Whether every offboard tick in ``rows`` handed a setpoint to the link and the mock got them.

    "No gap longer than one tick" is judged in ticks, not in milliseconds: on a shared, loaded
    box the scheduler delays whole ticks (reported as ``max_lag_ms``), which is not the fault's
    doing; a tick that sent nothing would be.
    """
    flying = [r for r in rows if str(r["state"]).startswith("OFFBOARD")]
    unsent = sum(r["sp_kind"] == "none" for r in flying)
    return {
        "ok": bool(flying) and unsent == 0 and received >= len(flying) - 2,
        "ticks": len(flying),
        "ticks_without_setpoint": unsent,
        "received": received,
        "max_lag_ms": round(max((float(r["lag_ms"]) for r in rows), default=0.0), 1),
    }


def max_gap_ms(times_s: list[float]) -> float:
    """Longest interval between consecutive times, ms (0 for fewer than two)."""
    return max((b - a for a, b in zip(times_s, times_s[1:], strict=False)), default=0.0) * 1e3


class ModeWatcher:
    """Samples the mock's flight mode every 2 ms on its own thread (it sees past a stalled loop)."""

    def __init__(self, mock: Any) -> None:
        import threading

        self.mock = mock
        self.changes: list[tuple[float, str]] = [(time.monotonic(), mock.flight_mode)]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mode-watcher", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(0.002):
            mode = self.mock.flight_mode
            if mode != self.changes[-1][1]:
                self.changes.append((time.monotonic(), mode))

    def first_change_after(self, t_s: float, away_from: str = "OFFBOARD") -> float | None:
        """When the mode first left ``away_from`` after ``t_s``."""
        return next((t for t, m in self.changes if t > t_s and m != away_from), None)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)


class Rig:
    """Mock + link + Service, flying in offboard with a stick source; rows and receipts recorded.

    ``external``: an autopilot already running (``bench.sitl.SitlAutopilot``: PX4 or
    ArduCopter SITL) instead of a mock of its own. ``rig.mock`` then names that autopilot: its
    ``client_url`` and ``flight_mode`` (the autopilot's own, watched on a port of its own) serve
    as the mock's do; it has no setpoint record (``received`` and ``bad_setpoints`` need the
    mock). A real autopilot boots slower (ArduCopter's EKF wants GPS, ~40 s), so the waits for
    health and the take-off are longer.

    ``overrides`` change config sections; its ``faults`` entry (``lab.faultplan.FAULT_KEYS``) is
    no config section but the fault plan, handed to the service as an object.
    """

    def __init__(
        self,
        overrides: dict[str, dict[str, Any]] | None = None,
        stick: Any = None,
        stick_control: Any = None,
        notifier: Any = None,
        engage: bool = True,
        autopilot: str = "px4",
        stick_factory: Callable[[Rig], Any] | None = None,
        external: Any = None,
    ) -> None:
        self.overrides = overrides or {}
        #: makes the stick once the link is up (the ground stick is fed by the link); the mock then
        #: has a ground-station port (``bench.faults_gcs``)
        self.stick_factory = stick_factory
        self.side_tasks: list[asyncio.Task] = []  # e.g. a simulated ground station; cancelled last
        self.external = external
        self.autopilot = external.kind if external is not None else autopilot
        # the mock's own name for offboard: ArduCopter flies the setpoints in GUIDED
        self.mock_offboard = "OFFBOARD" if self.autopilot == "px4" else "GUIDED"
        self.stick_control = stick_control or (stick if stick is not None else ScriptedStick())
        self.stick = stick if stick is not None else self.stick_control
        self.notifier = notifier
        self.engage_on_start = engage
        self.rows: list[dict[str, Any]] = []
        self._tmp = tempfile.TemporaryDirectory(prefix="teleopd-faults-")
        self.log_dir = Path(self._tmp.name) / "logs"

    async def __aenter__(self) -> Rig:
        from daemon.config import config_from_mapping
        from vehicle.link import VehicleLink
        from vehicle.mock import MockAutopilot, MockConfig

        if self.external is not None:
            self.mock = self.external
        else:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            # PX4 sends UDP to the link as SITL does; ArduCopter is a TCP server as its SITL is
            url = f"udpout://127.0.0.1:{port}" if self.autopilot == "px4" else "tcpin://127.0.0.1:0"
            self.mock = MockAutopilot(
                MockConfig(
                    autopilot=self.autopilot,
                    url=url,
                    ekf_ready_s=0.5,
                    gcs_port=0 if self.stick_factory is not None else None,
                )
            ).start()
        self.modes = ModeWatcher(self.mock)
        slow = 6.0 if self.external is not None else 1.0
        m = base_mapping(str(self.log_dir))
        m["link"] = {"url": self.mock.client_url, "connect_timeout_s": 10.0}
        if self.autopilot == "ardupilot":  # as `teleopd sim --autopilot ardupilot` flies it
            m["setpoints"] = {"thrust_mode": "climb_rate", "hover_thrust": 0.5}
        for section, values in self.overrides.items():
            if section != "faults":  # the fault plan goes to the service, not into its config
                m.setdefault(section, {}).update(values)
        self.cfg = config_from_mapping(m, "<fault scenario>")
        self.faults = FaultPlan.from_mapping(self.overrides.get("faults"))
        self.link = VehicleLink(self.cfg.link)
        self.task = None
        try:
            await self._take_off(slow)
        except BaseException:
            await self.__aexit__()  # a link left open would outlive its MAVSDK (an abort at GC)
            raise
        return self

    async def _arm(self, attempts: int) -> None:
        """Arm, with the autopilot's reason on a refusal; a real autopilot just landed may refuse
        for a moment (ArduCopter after LAND), so it is asked up to ``attempts`` times."""
        from daemon.firstrun import arm_or_explain
        from vehicle.link import VehicleError

        for attempt in range(attempts):
            try:
                await arm_or_explain(self.link)
                return
            except VehicleError:
                if attempt == attempts - 1:
                    raise
                await asyncio.sleep(2.0)

    async def _take_off(self, slow: float) -> None:
        """Connect, arm, take off to 2 m, start the Service, engage (unless told not to)."""
        from daemon.app import Service

        await self.link.connect()
        await self.link.wait_healthy(timeout_s=15.0 * slow)
        await self._arm(3 if self.external is not None else 1)
        await self.link.takeoff(2.0)
        await self.link.wait_for(
            lambda t: (
                t.in_air
                and abs(t.relative_altitude_m - 2.0) < 0.3
                and t.flight_mode == ("HOLD" if self.autopilot == "px4" else "OFFBOARD")
            ),
            timeout_s=20.0 * slow,
            what="hover at 2 m",
        )
        if self.stick_factory is not None:
            self.stick = self.stick_factory(self)
        kwargs = {"notifier": self.notifier} if self.notifier is not None else {}
        self.service = Service(self.cfg, self.link, self.stick, faults=self.faults, **kwargs)
        self.service.stats.trace_limit = TIMING_TRACE_TICKS  # the fault benchmarks read them
        self.service.listeners.append(self._on_row)
        self.stop = asyncio.Event()
        self.task = asyncio.create_task(self.service.run(self.stop))
        await self.until(lambda: self.state == "READY", 10.0, "READY")
        if self.engage_on_start:
            await self.engage()

    async def engage(self, timeout_s: float = 10.0) -> None:
        """Press engage and wait for offboard on both sides, the daemon's confirmation of it from
        telemetry (so a scenario's fault does not start inside the confirmation window) and
        assistance once the worker is up.

        If the daemon drops out of offboard meanwhile (a stall watchdog trip on a loaded box),
        or refuses the press because the vehicle did not settle in ``control.engage_wait_s`` (a
        real autopilot's hold can drift for a while), the pilot presses again, up to three times.
        """
        # the daemon holds a press until the vehicle has settled (daemon.engage)
        timeout_s += self.cfg.control.engage_wait_s if self.external is not None else 0.0
        for attempt in range(3):
            await self.until(lambda: self.state == "READY", 10.0, "READY before engaging")
            refusals = self.service.stats.engage_refusals
            self.stick_control.press("engage")
            await self.until(
                lambda r=refusals: (
                    (
                        self.state.startswith("OFFBOARD")
                        and self.mock.flight_mode == self.mock_offboard
                    )
                    or self.service.stats.engage_refusals > r
                ),
                timeout_s,
                "offboard",
            )
            if self.service.stats.engage_refusals > refusals:
                if attempt == 2:
                    raise RuntimeError("engage refused three times: the vehicle did not settle")
                continue
            with contextlib.suppress(RuntimeError):  # the daemon saw the autopilot in offboard
                await self.until(
                    lambda: (
                        self.service.offboard_confirmed or not self.state.startswith("OFFBOARD")
                    ),
                    5.0,
                    "offboard confirmed by telemetry",
                )
            with contextlib.suppress(RuntimeError):
                await self.until(
                    lambda: (
                        (self.state == "OFFBOARD_ASSIST" and self.rows[-1].get("assisted"))
                        or not self.state.startswith("OFFBOARD")
                    ),
                    20.0,
                    "assistance",
                )
            if self.state == "OFFBOARD_ASSIST":
                return
            if attempt == 2 or self.state.startswith("OFFBOARD"):
                raise RuntimeError(f"no assisted offboard flight (state {self.state})")
            await asyncio.sleep(0.7)

    def _on_row(self, row: dict[str, Any]) -> None:
        row["mono_s"] = self.service.t0_s + row["t_s"]
        row["mock_mode"] = self.mock.flight_mode
        self.rows.append(row)  # by reference: the service sets log_degraded after the listeners

    @property
    def state(self) -> str:
        """The service's state machine state."""
        return self.service.sm.mode.state.value

    async def until(self, pred: Callable[[], bool], timeout_s: float, what: str) -> float:
        """Wait (polling every 5 ms) until ``pred()``; returns the monotonic time it became true."""
        end = time.monotonic() + timeout_s
        while True:
            if self.task.done():
                self.task.result()
                raise RuntimeError(f"service stopped while waiting for {what}")
            if pred():
                return time.monotonic()
            if time.monotonic() > end:
                raise RuntimeError(
                    f"timed out after {timeout_s:g} s waiting for {what} (state {self.state}, "
                    f"mock {self.mock.flight_mode})"
                )
            await asyncio.sleep(0.005)

    async def freeze_and_recover(
        self, seconds: float, detect_s: float, back_s: float
    ) -> tuple[float, float, float]:
        """Freeze the mock autopilot for ``seconds``; wait (at most ``detect_s``) for the daemon's
        FAILSAFE, then (at most ``back_s``) for it to be CONNECTED or READY again after the
        freeze. Returns the monotonic times (frozen, FAILSAFE, back)."""
        t_freeze = time.monotonic()
        self.mock.freeze(seconds)
        t_det = await self.until(lambda: self.state == "FAILSAFE", detect_s, "FAILSAFE")
        t_back = await self.until(
            lambda: self.state in ("CONNECTED", "READY") and time.monotonic() > t_freeze + seconds,
            back_s,
            "reconnected",
        )
        return t_freeze, t_det, t_back

    def received(self, t_from: float = -math.inf, t_to: float = math.inf) -> list[Any]:
        """Setpoints the mock received in [t_from, t_to] (monotonic)."""
        return [
            r for r in self.mock.setpoints_received.snapshot() if t_from <= r.recv_time_s <= t_to
        ]

    def bad_setpoints(self) -> int:
        """Received setpoints that are non-finite or outside the envelope."""
        return sum(not in_envelope(r, self.cfg.setpoints) for r in self.received())

    def rows_between(self, t_from: float, t_to: float = math.inf) -> list[dict[str, Any]]:
        """Service rows whose tick started in [t_from, t_to]."""
        return [r for r in self.rows if t_from <= r["mono_s"] <= t_to]

    async def __aexit__(self, *exc: object) -> None:
        if self.task is not None:
            with contextlib.suppress(Exception):
                self.stop.set()
                await asyncio.wait_for(self.task, 5.0)
        for task in self.side_tasks:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        with contextlib.suppress(Exception):
            await self.link.close()
        self.modes.stop()
        if self.external is None:
            self.mock.stop()
        self._tmp.cleanup()


def _result(
    passed: bool,
    detect_ms: float | None,
    recover_ms: float | None,
    gap_ms: float | None,
    bad: int,
    **details: Any,
) -> dict[str, Any]:
    r = lambda x: None if x is None else round(float(x), 1)  # noqa: E731
    return {
        "passed": bool(passed),
        "detect_ms": r(detect_ms),
        "recover_ms": r(recover_ms),
        "max_gap_ms": r(gap_ms),
        "bad_setpoints": int(bad),
        "details": details,
    }


def _first(
    rows: list[dict[str, Any]], pred: Callable[[dict[str, Any]], bool]
) -> dict[str, Any] | None:
    return next((r for r in rows if pred(r)), None)


def _is_hover(sp: Any, service: Any) -> bool:
    """Zero rates at the daemon's hover thrust (its online estimate, ``Service.hover``)."""
    return (
        abs(sp.roll_rate_rad_s) < 1e-6
        and abs(sp.pitch_rate_rad_s) < 1e-6
        and abs(sp.yaw_rate_rad_s) < 1e-6
        and abs(sp.thrust - service.hover.thrust) < 1e-4
    )
