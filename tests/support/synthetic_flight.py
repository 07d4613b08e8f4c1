"""A synthetic flight log written by the real FlightLog, with known numbers (for the report).

``write_synthetic_flight(directory, seconds)`` writes a 50 Hz flight with this script:
CONNECTED for the first 10 %, READY until 20 %, engaged (OFFBOARD_ASSIST) until 90 % with a
OFFBOARD_RAW stretch from 50 % to 60 %, then READY; a deadline miss every 250th tick while
assisted; the worker restarted once (at 70 %); the stick yaw a sine, the selected yaw its
smoothed copy. Returns the columns of the engine and what the summary must say.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from daemon.app import engine_columns
from daemon.config import SIM_CONFIG_PATH, load_config
from daemon.flightlog import FlightLog

RATE_HZ = 50.0


def _state(frac: float) -> str:
    if frac < 0.1:
        return "CONNECTED"
    if frac < 0.2 or frac >= 0.9:
        return "READY"
    if 0.5 <= frac < 0.6:
        return "OFFBOARD_RAW"
    return "OFFBOARD_ASSIST"


def write_synthetic_flight(
    directory: str | Path,
    seconds: float,
    max_file_mb: float = 64.0,
    stamp: str = "20260101T000000Z",
) -> dict[str, Any]:
    """Write the flight; returns the paths and the expected summary numbers."""
    import dataclasses

    cfg = load_config(SIM_CONFIG_PATH)
    log_cfg = dataclasses.replace(
        cfg.log, dir=str(directory), max_file_mb=max_file_mb, flush_every_ticks=50
    )
    log = FlightLog(log_cfg, extra_columns=engine_columns(cfg.engine), stamp=stamp)
    n = int(seconds * RATE_HZ)
    expected = {"ticks": n, "misses": 0, "time_in_state_s": {}, "events": []}
    previous = None
    restarts = 0
    smoothed = 0.0
    for tick in range(n):
        t = tick / RATE_HZ
        frac = tick / n
        state = _state(frac)
        events = []
        if state != previous and previous is not None:
            events.append(f"{previous}->{state}")
        if previous is not None and frac >= 0.7 and restarts == 0:
            restarts = 1
            events.append("worker_fault")
        miss = state == "OFFBOARD_ASSIST" and tick % 250 == 0
        expected["misses"] += miss
        stick_yaw = 0.6 * math.sin(2 * math.pi * 0.2 * t) + 0.05 * math.sin(2 * math.pi * 3.1 * t)
        smoothed += 0.2 * (stick_yaw - smoothed)
        engaged = state.startswith("OFFBOARD")
        row = {
            "t_s": t,
            "tick": tick,
            "wall_time_s": 1_767_225_600.0 + t,
            "lag_ms": 0.2 + 0.1 * (tick % 5),
            "tick_compute_ms": 0.5,
            "state": state,
            "assist_on": True,
            "assisted": state == "OFFBOARD_ASSIST" and not miss,
            "deadline_miss": miss,
            "worker_restarts": restarts,
            "stick_connected": True,
            "stick_usable": True,
            "stick_speed": 0.3 if engaged else 0.0,
            "stick_yaw": stick_yaw if engaged else 0.0,
            "stick_climb": 0.0,
            "sp_kind": "pilot" if engaged else "none",
            "flight_mode": "OFFBOARD" if engaged else "HOLD",
            "armed": True,
            "link_ok": True,
            "infer_us": 2000.0 + 10 * (tick % 7),
            "events": "|".join(events),
            "veh_n_m": 5 * math.sin(0.1 * t),
            "veh_e_m": 5 * math.sin(0.2 * t),
            "veh_d_m": -2.0,
        }
        if engaged:
            row.update(
                sel_speed=0.3,
                sel_yaw=smoothed,
                sel_climb=0.0,
                sp_pitch_rate_rad_s=0.05,
                sp_yaw_rate_rad_s=smoothed,
                sp_thrust=0.49,
                eng_belief_mean_yaw=smoothed,
                eng_belief_lo_yaw=smoothed - 0.1,
                eng_belief_hi_yaw=smoothed + 0.1,
            )
        log.append(row)
        dt = 1.0 / RATE_HZ
        expected["time_in_state_s"][state] = expected["time_in_state_s"].get(state, 0.0) + dt
        expected["events"] += [(t, e) for e in events]
        previous = state
    log.close()
    expected["paths"] = list(log.paths)
    return expected
