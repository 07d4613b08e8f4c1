"""The summary's two figures apart (lab/flight_trace.py): the course error on what the pilot sees
(the truth where the rows carry one) and the estimate's own error, on rows whose answers are
known; and the arc test's held stick and targets (lab/arcs.py, bench/sitl.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bench.sitl import arc_targets_met
from lab.arcs import HeldStick, arcs_for
from lab.flight_trace import FlightTrace
from sim.paths import make_path

NAN = float("nan")


def _row(n, e, truth_n=NAN, truth_e=NAN, yaw=0.0, truth_yaw=NAN) -> dict:
    return {
        "state": "OFFBOARD_ASSIST",
        "sp_kind": "pilot",
        "stick_yaw": 0.0,
        "veh_n_m": n,
        "veh_e_m": e,
        "veh_d_m": -3.0,
        "veh_vn_m_s": 0.5,
        "veh_ve_m_s": 0.0,
        "veh_vd_m_s": 0.0,
        "veh_yaw_rad": yaw,
        "truth_n_m": truth_n,
        "truth_e_m": truth_e,
        "truth_d_m": -3.0 if math.isfinite(truth_n) else NAN,
        "truth_vn_m_s": 0.5,
        "truth_ve_m_s": 0.1,
        "truth_vd_m_s": 0.0,
        "truth_yaw_rad": truth_yaw,
        "act_speed_m_s": 0.5,
        "act_yaw_rate_rad_s": 0.0,
    }


def test_the_pilot_view_is_the_truth_and_the_estimate_error_is_apart() -> None:
    """The estimate sits on the course, the truth 0.3 m beside it: the pilot's course error is
    0.3 m, the daemon's view 0, and the estimate is 0.3 m and 2 degrees off."""
    path = make_path("circle")
    trace = FlightTrace(path, origin=np.zeros(3), truth_origin=np.zeros(3))
    for arc_m in np.linspace(0.0, 2.0, 40):
        p = np.asarray(path.point_at(arc_m), dtype=float)[:2]
        h = float(path.heading_at(arc_m))
        off = p + 0.3 * np.array([-math.sin(h), math.cos(h)])  # 0.3 m to the side
        trace.listener(_row(p[0], p[1], off[0], off[1], yaw=0.0, truth_yaw=math.radians(2.0)))
    from daemon.app import Stats
    from lab.flight_trace import summary

    s = summary(Stats(), trace, 0.02)
    assert s["pilot_view"] == "truth"
    assert s["path_rms_estimate_m"] == pytest.approx(0.0, abs=1e-3)
    assert s["path_rms_m"] == pytest.approx(0.3, abs=0.02)
    assert s["estimate_pos_rms_m"] == pytest.approx(0.3, abs=1e-3)
    assert s["estimate_yaw_rms_deg"] == pytest.approx(2.0, abs=1e-3)
    assert s["estimate_vel_rms_m_s"] == pytest.approx(0.1, abs=1e-6)


def test_without_a_truth_the_pilot_view_is_the_estimate_and_its_error_null() -> None:
    trace = FlightTrace(make_path("lemniscate"), origin=np.zeros(3), truth_origin=None)
    for k in range(30):
        trace.listener(_row(0.01 * k, 0.0))
    from daemon.app import Stats
    from lab.flight_trace import summary

    s = summary(Stats(), trace, 0.02)
    assert s["pilot_view"] == "estimate"
    assert s["path_rms_m"] == s["path_rms_estimate_m"]
    assert s["estimate_pos_rms_m"] is None and s["estimate_yaw_rms_deg"] is None


def test_held_stick_holds_each_arc_then_centres() -> None:
    arcs = arcs_for(1.0, 2.0)
    assert [round(0.5 / (a.yaw_stick * 2.0), 6) for a in arcs] == [0.5, 1.0, 1.5]  # radii
    stick = HeldStick(arcs)
    assert stick.poll(0.0).stick == (0.0, 0.0, 0.0)  # centred before offboard
    stick.fly_from(np.zeros(3))
    first = stick.poll(10.0)
    assert first.stick == (0.5, arcs[0].yaw_stick, 0.0) and stick.current == (0, False)
    stick.poll(10.0 + arcs[0].settle_s + 0.1)
    assert stick.current == (0, True)
    end = 10.0 + sum(a.settle_s + a.hold_s for a in arcs)
    assert stick.poll(end - 0.01).stick[1] == arcs[2].yaw_stick
    assert stick.poll(end + 0.01).centred and stick.done
    with pytest.raises(ValueError, match="yaw_rate_max_rad_s"):
        arcs_for(1.0, 0.5)


def test_arc_targets() -> None:
    good = {"radius_error_fraction": 0.03, "centre_drift_m_per_lap": 0.05}
    assert arc_targets_met([good, good])
    assert not arc_targets_met([good, {**good, "radius_error_fraction": -0.06}])
    assert not arc_targets_met([good, {**good, "centre_drift_m_per_lap": 0.1}])
    assert not arc_targets_met([{**good, "centre_drift_m_per_lap": None}])
    assert not arc_targets_met([])
