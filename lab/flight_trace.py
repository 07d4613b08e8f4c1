"""What a sim flight records and how it is summed up: ``FlightTrace`` (the service's per-tick rows
during offboard) and ``summary`` (``SUMMARY_KEYS``: ticks, setpoints sent, deadline misses, path
error, the JSE of the stick and of the command flown on the stick's alpha, the tracking figures of
``sim.flight_metrics`` and the engage wait), the same against the mock and an external autopilot.

Two figures, apart: ``path_rms_m`` is the course error of what the pilot sees, the simulator's
ground truth (the rows' ``truth_*`` columns, ``vehicle.truth``) wherever there is one, from where
the truth was when offboard started (``pilot_view`` says "truth", or "estimate" for a flight
without a truth, "mixed" for one where it came and went); ``path_rms_estimate_m`` the same course
error on the estimate the daemon flew on; and the estimate's own error, truth minus estimate
tick by tick (``estimate_pos_rms_m`` horizontal, ``estimate_height_rms_m``,
``estimate_vel_rms_m_s``, ``estimate_yaw_rms_deg``; ``sim.flight_metrics``), null without a truth.
A bad flight then says which made it: the estimate, or the flying.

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
    #: the true NED position (m) offboard started at (None without a simulator's truth)
    truth_origin: np.ndarray | None = None
    #: where the pilot saw the vehicle, from its origin: the truth, else the estimate
    positions_ne_m: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    #: the estimate's position from the estimate's origin (the daemon's view)
    estimate_ne_m: list[tuple[float, float]] = dataclasses.field(default_factory=list)
    #: per offboard tick with a truth: truth n, e, d, vn, ve, vd, yaw, then the estimate's
    truth_pairs: list[tuple[float, ...]] = dataclasses.field(default_factory=list)
    truth_ticks: int = 0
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
        estimate = (row["veh_n_m"] - self.origin[0], row["veh_e_m"] - self.origin[1])
        self.estimate_ne_m.append(estimate)
        truth_n = row.get("truth_n_m", math.nan)
        if self.truth_origin is not None and math.isfinite(truth_n):
            self.truth_ticks += 1
            self.positions_ne_m.append(
                (truth_n - self.truth_origin[0], row["truth_e_m"] - self.truth_origin[1])
            )
            self.truth_pairs.append(tuple(row[k] for k in _TRUTH_PAIR_KEYS))
        else:
            self.positions_ne_m.append(estimate)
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

    def distances_m(self, positions: list[tuple[float, float]] | None = None) -> np.ndarray:
        """Distance to the path of every recorded position (the pilot's view by default)."""
        import numpy as np

        positions = self.positions_ne_m if positions is None else positions
        if not positions:
            return np.zeros(0)
        return np.array([float(self.path.distance_to(np.array(p))) for p in positions])

    @property
    def pilot_view(self) -> str:
        """What the course error was measured on: "truth", "estimate" or "mixed"."""
        if self.truth_ticks == 0:
            return "estimate"
        return "truth" if self.truth_ticks == len(self.positions_ne_m) else "mixed"

    def estimate_figures(self) -> dict[str, float | None]:
        """Truth minus estimate over the offboard ticks (``sim.flight_metrics``); None without
        a truth."""
        import numpy as np

        from sim.flight_metrics import estimate_error_figures

        keys = ESTIMATE_KEYS
        if len(self.truth_pairs) < 10:
            return dict.fromkeys(keys)
        a = np.array(self.truth_pairs, dtype=float)
        figures = estimate_error_figures(
            a[:, 0:3], a[:, 7:10], a[:, 3:6], a[:, 10:13], a[:, 6], a[:, 13]
        )
        return {k: (round(v, 4) if math.isfinite(v) else None) for k, v in figures.items()}


#: a truth pair's columns: the truth's position, velocity and yaw, then the estimate's
_TRUTH_PAIR_KEYS = (
    "truth_n_m",
    "truth_e_m",
    "truth_d_m",
    "truth_vn_m_s",
    "truth_ve_m_s",
    "truth_vd_m_s",
    "truth_yaw_rad",
    "veh_n_m",
    "veh_e_m",
    "veh_d_m",
    "veh_vn_m_s",
    "veh_ve_m_s",
    "veh_vd_m_s",
    "veh_yaw_rad",
)
#: the estimate's error figures (``sim.flight_metrics.estimate_error_figures``)
ESTIMATE_KEYS = (
    "estimate_pos_rms_m",
    "estimate_height_rms_m",
    "estimate_vel_rms_m_s",
    "estimate_yaw_rms_deg",
)


#: the closing summary's keys, in order (the same against the mock and an external autopilot)
SUMMARY_KEYS = (
    "ticks",
    "setpoints_sent",
    "deadline_misses",
    "path_rms_m",
    "pilot_view",
    "path_rms_estimate_m",
    *ESTIMATE_KEYS,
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
        "pilot_view": trace.pilot_view,
        "path_rms_estimate_m": round(path_rms_m(trace.distances_m(trace.estimate_ne_m)), 4),
        **trace.estimate_figures(),
        "jse_stick": round(float(jse_stick), 4),
        "jse_command": round(float(jse_command), 4),
        **trace.tracking_figures(period_s),
        "engage_wait_s": round(stats.engage_wait_s, 2),
    }
