"""One trial's live bookkeeping inside the daemon's ticks: progress and laps, the window's state,
the person's raw stick, and the figures of the flown trial.

``TrialTrace`` extends the sim's ``FlightTrace`` (``lab.flight_trace``; ``lab.flight.fly`` sets its
``origin`` when offboard starts and clears it at the end). Its listener runs inside the tick,
so it only projects the position onto the course (a slice of a few hundred points around the
last progress), appends, and publishes about twenty floats to the window.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from lab.flight_trace import FlightTrace


class TrialTrace(FlightTrace):
    """Laps, the window's state and the raw stick of one trial."""

    def __init__(
        self, path: Any, laps: int, stick: Any, channel: Any = None, hovering: Any = None
    ) -> None:
        super().__init__(path)
        self.laps = laps
        self.stick = stick
        self.channel = channel
        self.hovering = hovering
        self.view_origin: np.ndarray | None = None
        self.progress_m = 0.0
        self.offboard_t0_s: float | None = None
        self.lap_time_s: float | None = None
        self.sticks: list[tuple[float, int, float, float, float]] = []
        self.ended_by: str | None = None
        self.course_origin: list[float] | None = None

    @property
    def laps_done(self) -> int:
        """Completed laps (an open course: 1 once its end is reached)."""
        length = self.path.length_m
        if not self.path.closed:
            return int(self.progress_m >= length - 0.02)
        return max(0, int(self.progress_m // length))

    def finished(self) -> bool:
        """Whether the trial's laps are flown (``fly``'s end condition; the time limit is
        ``sim.duration_s``)."""
        if self.laps_done >= self.laps:
            self.ended_by = "laps"
            return True
        return False

    def listener(self, row: dict[str, Any]) -> None:
        """Per tick (inside the daemon's tick: appends and a few float writes only)."""
        offboard = str(row["state"]).startswith("OFFBOARD")
        if self.origin is not None and offboard:
            super().listener(row)
            if self.offboard_t0_s is None:
                self.offboard_t0_s = row["t_s"]
                self.course_origin = [float(self.origin[0]), float(self.origin[1])]
            rel = np.array([row["veh_n_m"] - self.origin[0], row["veh_e_m"] - self.origin[1]])
            self.progress_m = self.path.project(rel, self.progress_m)
            raw = self.stick.last_raw
            self.sticks.append((row["t_s"], row["tick"], raw[0], raw[1], raw[2]))
            if self.lap_time_s is None and self.laps_done >= self.laps:
                self.lap_time_s = row["t_s"] - self.offboard_t0_s
        if self.channel is None:
            return
        origin = self.origin if self.origin is not None else self.view_origin
        if origin is None and self.hovering is not None and self.hovering.is_set():
            self.view_origin = origin = np.array([row["veh_n_m"], row["veh_e_m"]])
        values = {
            "engaged": 1.0 if offboard else 0.0,
            "stick_speed": row["stick_speed"],
            "stick_yaw": row["stick_yaw"],
            "stick_climb": row["stick_climb"],
            "tick": float(row["tick"]),
            "laps_done": float(self.laps_done),
            "progress_m": self.progress_m,
        }
        if self.offboard_t0_s is not None:
            end = self.lap_time_s if self.lap_time_s is not None else None
            values["lap_time_s"] = end if end is not None else row["t_s"] - self.offboard_t0_s
        if origin is not None:
            values.update(
                has_origin=1.0,
                north_m=row["veh_n_m"] - origin[0],
                east_m=row["veh_e_m"] - origin[1],
                yaw_rad=row["veh_yaw_rad"],
            )
        self.channel.publish(values)

    def figures(self, period_s: float, stats: Any) -> dict[str, Any]:
        """The trial's own figures for trial.json (the report recomputes the JSE on one alpha
        shared by every trial of the participant)."""
        from intent.metrics import path_rms_m, steering_entropy

        raw_yaw = np.array([s[3] for s in self.sticks], dtype=float)
        jse = steering_entropy(raw_yaw, period_s) if raw_yaw.size > 10 else None
        return {
            "ended_by": self.ended_by or "time_limit",
            "course_origin_ne_m": self.course_origin,
            "laps_done": self.laps_done,
            "lap_time_s": None if self.lap_time_s is None else round(self.lap_time_s, 3),
            "progress_m": round(self.progress_m, 3),
            "offboard_ticks": len(self.sticks),
            "path_rms_m": round(path_rms_m(self.distances_m()), 4),
            "jse_stick_own_alpha": None if jse is None or not math.isfinite(jse) else round(jse, 4),
            "ticks": stats.ticks,
            "deadline_misses": stats.deadline_misses,
            "lagging_ticks": stats.lagging_ticks,
            "watchdog_trips": stats.watchdog_trips,
            "finished_unix_s": time.time(),
        }
