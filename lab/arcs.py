"""The arc test: a held stick (constant speed and yaw rate) per arc, judged on the truth.

The daemon's job is to fly the arc it selects. ``HeldStick`` is a stick source that, once offboard
starts, holds one stick per arc (``ARCS``: the pilot's 0.5 m/s and yaw rates for radii of 0.5,
1 and 1.5 m, 2.25 laps each after ``SETTLE_S`` of transient) and then centres; ``fly_arcs`` flies it
through the real daemon (``lab.flight.fly``) against the mock or an external autopilot, and
``sim.arcs.arc_figures`` judges each arc on the simulator's ground truth (the rows' ``truth_*``
columns; the estimate where there is none, said in ``view``): the radius flown against the radius
of the arc the daemon selected (its ``act_speed_m_s / act_yaw_rate_rad_s``), the centre's drift
per lap and the side-slip.

``python -m lab.arcs [--external URL] [--autopilot px4|ardupilot] [--json]``: one autopilot's
arcs as one JSON object; ``teleopd bench sitl --arcs`` runs it for the mock, PX4 SITL and
ArduCopter SITL side by side.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import json
import math
import sys
from typing import Any

import numpy as np

from daemon.joystick import StickSample

#: speed stick (of engine.speed_max_m_s 1.0: 0.5 m/s, the simulated pilot's pace) and the
#: radii (m) held, each for LAPS commanded laps after SETTLE_S: a quarter lap more than the two
#: whole laps the drift needs, for a vehicle that turns a few per cent slower than asked
SPEED_STICK = 0.5
RADII_M = (0.5, 1.0, 1.5)
LAPS = 2.25
SETTLE_S = 3.0


@dataclasses.dataclass(frozen=True)
class Arc:
    """One held stick: speed and yaw in stick units, held ``settle_s + hold_s``."""

    speed_stick: float
    yaw_stick: float
    settle_s: float
    hold_s: float


def arcs_for(speed_max_m_s: float, yaw_rate_max_rad_s: float) -> list[Arc]:
    """The ``RADII_M`` arcs at ``SPEED_STICK``, in stick units of this engine's full scale."""
    speed = SPEED_STICK * speed_max_m_s
    out = []
    for radius in RADII_M:
        rate = speed / radius
        if rate > yaw_rate_max_rad_s:
            raise ValueError(
                f"radius {radius} m at {speed} m/s needs {rate:.2f} rad/s, beyond the engine's "
                f"yaw_rate_max_rad_s={yaw_rate_max_rad_s}"
            )
        lap_s = 2 * math.pi * radius / speed
        out.append(Arc(SPEED_STICK, rate / yaw_rate_max_rad_s, SETTLE_S, LAPS * lap_s))
    return out


class HeldStick:
    """A stick source holding each arc's stick in turn once ``fly_from`` is called (centred
    before and after); ``current`` is the arc being held and whether it is past its settling,
    ``done`` turns True after the last one. Offers what ``lab.flight.fly`` asks of a hand."""

    def __init__(self, arcs: list[Arc]) -> None:
        self.arcs = arcs
        self._t0_s: float | None = None
        self._flying = False
        self._pending: list[str] = []
        self.current: tuple[int, bool] | None = None
        self.done = False

    def press(self, action: str) -> None:
        self._pending.append(action)

    def centre(self) -> None:
        self._flying = False

    def resume(self) -> None:
        self._flying = True

    def fly_from(self, origin_ned_m: Any) -> None:
        self._flying, self._t0_s = True, None

    def _stick_at(self, t_s: float) -> tuple[float, float, float]:
        start = 0.0
        for k, arc in enumerate(self.arcs):
            end = start + arc.settle_s + arc.hold_s
            if t_s < end:
                self.current = (k, t_s >= start + arc.settle_s)
                return (arc.speed_stick, arc.yaw_stick, 0.0)
            start = end
        self.current, self.done = None, True
        return (0.0, 0.0, 0.0)

    def poll(self, now_s: float) -> StickSample:
        events, self._pending = tuple(self._pending), []
        stick = (0.0, 0.0, 0.0)
        if self._flying and not self.done:
            if self._t0_s is None:
                self._t0_s = now_s
            stick = self._stick_at(now_s - self._t0_s)
        centred = all(abs(v) <= 0.05 for v in stick)
        return StickSample(now_s, True, True, centred, stick, events, "held stick")

    def close(self) -> None:
        """Nothing to release."""


class ArcRecorder:
    """Service listener: per held arc, the truth's (else the estimate's) track of the pilot ticks
    past the arc's settling, and the arc the daemon selected on each."""

    def __init__(self, stick: HeldStick) -> None:
        self.stick = stick
        self.rows: dict[int, list[tuple[float, ...]]] = {}
        self.truth_ticks = self.estimate_ticks = 0

    def listener(self, row: dict[str, Any]) -> None:
        current = self.stick.current
        if current is None or not current[1] or row.get("sp_kind") != "pilot":
            return
        if not str(row["state"]).startswith("OFFBOARD") or "act_speed_m_s" not in row:
            return
        prefix = "truth_" if math.isfinite(row.get("truth_n_m", math.nan)) else "veh_"
        self.truth_ticks += prefix == "truth_"
        self.estimate_ticks += prefix == "veh_"
        values = tuple(row[prefix + k] for k in ("n_m", "e_m", "vn_m_s", "ve_m_s", "yaw_rad")) + (
            row["act_speed_m_s"],
            row["act_yaw_rate_rad_s"],
        )
        self.rows.setdefault(current[0], []).append(values)

    def figures(self) -> list[dict[str, Any]]:
        from sim.arcs import arc_figures

        out = []
        for k, arc in enumerate(self.stick.arcs):
            a = np.array(self.rows.get(k, []), dtype=float).reshape(-1, 7)
            fig = arc_figures(a[:, 0:2], a[:, 2:4], a[:, 4], a[:, 5], a[:, 6])
            out.append(
                {
                    "speed_stick": round(arc.speed_stick, 4),
                    "yaw_stick": round(arc.yaw_stick, 4),
                    "ticks": len(a),
                    **{k2: (round(v, 4) if math.isfinite(v) else None) for k2, v in fig.items()},
                }
            )
        return out

    @property
    def view(self) -> str:
        """What the arcs were judged on: "truth", "estimate" or "mixed"."""
        if not self.truth_ticks:
            return "estimate"
        return "truth" if not self.estimate_ticks else "mixed"


async def fly_arcs(cfg: Any, external: str | None, estimate_errors: str = "none") -> dict[str, Any]:
    """Fly the arcs against the mock (``external`` None; its estimate with ``estimate_errors``)
    or the autopilot at ``external``."""
    from daemon.app import route_mavsdk_logs
    from lab.flight import fly, start_mock
    from vehicle.link import VehicleLink

    route_mavsdk_logs()
    arcs = arcs_for(cfg.engine.speed_max_m_s, cfg.engine.yaw_rate_max_rad_s)
    total_s = sum(a.settle_s + a.hold_s for a in arcs)
    sim = dataclasses.replace(cfg.sim, duration_s=total_s + 10.0)
    cfg = dataclasses.replace(cfg, sim=sim)
    mock = None
    try:
        if external is None:
            mock = start_mock(cfg.sim.autopilot, estimate_errors=estimate_errors)
            cfg = dataclasses.replace(cfg, link=dataclasses.replace(cfg.link, url=mock.client_url))
        stick = HeldStick(arcs)
        recorder = ArcRecorder(stick)
        async with VehicleLink(cfg.link) as link:
            service = await fly(
                cfg,
                link,
                stick,
                simulated=stick,
                status=False,
                service_hook=lambda s: s.listeners.append(recorder.listener),
                finished=lambda: stick.done,
            )
        return {
            "autopilot": cfg.sim.autopilot,
            "against": "sitl" if external else "mock",
            "estimate_errors": None if external else estimate_errors,
            "view": recorder.view,
            "deadline_misses": service.stats.deadline_misses,
            "arcs": recorder.figures(),
        }
    finally:
        if mock is not None:
            mock.stop()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--external", default=None, metavar="URL")
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--config", default=None)
    parser.add_argument("--estimate-errors", choices=("none", "px4_ekf2"), default="none")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    from lab.flight import resolve_config

    ns = argparse.Namespace(
        config=args.config,
        duration=None,
        autopilot=args.autopilot,
        auto_engage=False,
        external=args.external,
        gcs_url=None,
    )
    cfg = resolve_config(ns)
    result = asyncio.run(fly_arcs(cfg, args.external, args.estimate_errors))
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
