"""What a sim flight records and how it is summed up: ``FlightTrace`` (the service's per-tick rows
during offboard) and ``summary`` (``SUMMARY_KEYS``: ticks, setpoints sent, deadline misses, path
error, the JSE of the stick and of the command flown on the stick's alpha, the tracking figures of
``sim.flight_metrics`` and the engage wait), the same against the mock and an external autopilot.

``teleopd sim`` prints it; the study's trial trace extends ``FlightTrace``; the benchmarks read it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from daemon.app import Stats
    from sim.paths import Path


@dataclasses.dataclass
class FlightTrace:
    """What the summary needs, collected from the service's per-tick rows during offboard."""

    path: Path
    #: the NED position (m) offboard started at; None outside offboard
    origin: np.ndarray | None = None
    positions_ne_m: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    yaw_stick: list[float] = dataclasses.field(default_factory=list)
    #: the yaw the tick flew, in stick units (the selection, or the stick where it flew raw)
    yaw_command: list[float] = dataclasses.field(default_factory=list)
    #: per offboard pilot tick: vn, ve, down, yaw, selected speed, selected yaw rate
    tracking: list[tuple[float, float, float, float, float, float]] = dataclasses.field(
        default_factory=list
    )

    def listener(self, row: dict[str, Any]) -> None:
        """Service listener (runs inside the tick, so it only appends): position and yaw stick in
        offboard."""
        if self.origin is None or not str(row["state"]).startswith("OFFBOARD"):
            return
        self.positions_ne_m.append(
            (row["veh_n_m"] - self.origin[0], row["veh_e_m"] - self.origin[1])
        )
        stick_yaw = float(row["stick_yaw"])
        selected_yaw = float(row.get("sel_yaw", float("nan")))
        self.yaw_stick.append(stick_yaw)
        self.yaw_command.append(selected_yaw if math.isfinite(selected_yaw) else stick_yaw)
        if row.get("sp_kind") == "pilot" and "act_speed_m_s" in row:
            self.tracking.append(
                (
                    row["veh_vn_m_s"],
                    row["veh_ve_m_s"],
                    row["veh_d_m"],
                    row["veh_yaw_rad"],
                    row["act_speed_m_s"],
                    row["act_yaw_rate_rad_s"],
                )
            )

    def tracking_figures(self, period_s: float) -> dict[str, float | None]:
        """Speed ratio, height std, yaw-rate gain and delay of the offboard pilot ticks."""
        import numpy as np

        from sim.flight_metrics import tracking_figures

        keys = ("speed_ratio", "height_std_m", "yaw_rate_gain", "yaw_rate_delay_ms")
        if len(self.tracking) < 20:
            return dict.fromkeys(keys)
        a = np.array(self.tracking, dtype=float)
        figures = tracking_figures(a[:, 0:2], a[:, 2], a[:, 3], a[:, 4], a[:, 5], period_s)
        digits = {"yaw_rate_delay_ms": 0}
        return {
            k: (round(v, digits.get(k, 4)) if math.isfinite(v) else None)
            for k, v in figures.items()
        }

    def distances_m(self) -> np.ndarray:
        """Distance to the path of every recorded position."""
        import numpy as np

        if not self.positions_ne_m:
            return np.zeros(0)
        return np.array([float(self.path.distance_to(np.array(p))) for p in self.positions_ne_m])


#: the closing summary's keys, in order (the same against the mock and an external autopilot)
SUMMARY_KEYS = (
    "ticks",
    "setpoints_sent",
    "deadline_misses",
    "path_rms_m",
    "jse_stick",
    "jse_command",
    "speed_ratio",
    "height_std_m",
    "yaw_rate_gain",
    "yaw_rate_delay_ms",
    "engage_wait_s",
)


def summary(stats: Stats, trace: FlightTrace, period_s: float) -> dict[str, Any]:
    """The closing summary: ticks, setpoints sent, deadline misses, path RMS error, the stick's
    and the command's JSE (on the stick's alpha)."""
    import numpy as np

    from intent.metrics import path_rms_m, stick_and_command_jse

    jse_stick, jse_command = (
        stick_and_command_jse(np.asarray(trace.yaw_stick), np.asarray(trace.yaw_command), period_s)
        if len(trace.yaw_stick) > 10
        else (0.0, 0.0)
    )
    return {
        "ticks": stats.ticks,
        "setpoints_sent": stats.setpoints_sent,
        "deadline_misses": stats.deadline_misses,
        "path_rms_m": round(path_rms_m(trace.distances_m()), 4),
        "jse_stick": round(float(jse_stick), 4),
        "jse_command": round(float(jse_command), 4),
        **trace.tracking_figures(period_s),
        "engage_wait_s": round(stats.engage_wait_s, 2),
    }
