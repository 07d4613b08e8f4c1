"""`teleopd sim`'s config resolution and its tracking figures (speed, height, yaw rate)."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest

from intent.primitives import symmetric_grid
from lab.commands.sim import configure
from lab.flight import ARDUCOPTER_SITL_DRAG_FF_1_S, ARDUCOPTER_SPEED_P_1_S, resolve_config
from lab.flight_trace import FlightTrace
from sim.flight_metrics import heading_rate_rad_s, tracking_figures
from sim.paths import make_path
from sim.pilot import profile
from vehicle.setpoints import SetpointConfig


def sim_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize("external", [(), ("--external", "tcpout://127.0.0.1:5760")])
def test_autopilot_flag_sets_the_thrust_meaning_with_the_mock_and_external(external):
    ardupilot = resolve_config(sim_args("--autopilot", "ardupilot", *external))
    assert ardupilot.sim.autopilot == "ardupilot"
    assert ardupilot.setpoints.thrust_mode == "climb_rate"
    assert ardupilot.setpoints.hover_thrust == 0.5
    assert ardupilot.setpoints.drag_ff_1_s == ARDUCOPTER_SITL_DRAG_FF_1_S
    assert ardupilot.setpoints.speed_p_gain_1_s == ARDUCOPTER_SPEED_P_1_S
    assert ardupilot.setpoints.lateral_speed_p_gain_1_s == ARDUCOPTER_SPEED_P_1_S
    px4 = resolve_config(sim_args("--autopilot", "px4", *external))
    assert px4.setpoints.thrust_mode == "collective"
    assert px4.setpoints.drag_ff_1_s == SetpointConfig().drag_ff_1_s
    assert (
        px4.setpoints.lateral_speed_p_gain_1_s == SetpointConfig().lateral_speed_p_gain_1_s == 2.0
    )


def test_external_url_becomes_the_link_url_and_a_bad_one_is_a_config_error():
    from daemon.config import ConfigError

    cfg = resolve_config(sim_args("--external", "udpin://127.0.0.1:14541"))
    assert cfg.link.url == "udpin://127.0.0.1:14541"
    with pytest.raises(ConfigError, match=r"--external: link.url='127.0.0.1:14540'.*udpin://"):
        resolve_config(sim_args("--external", "127.0.0.1:14540"))


def test_sim_speed_levels_contain_the_simulated_pilots_speed():
    cfg = resolve_config(sim_args())
    pilot_speed = profile(cfg.sim.pilot_profile).speed_m_s
    levels_m_s = symmetric_grid(cfg.engine.speed_levels) * cfg.engine.speed_max_m_s
    assert np.min(np.abs(levels_m_s - pilot_speed)) < 1e-9


def test_tracking_figures_recover_a_known_response():
    period_s = 0.02
    t = np.arange(0.0, 60.0, period_s)
    cmd_yaw = 0.5 * np.sin(2 * np.pi * t / 7.0) + 0.2 * np.sign(np.sin(2 * np.pi * t / 3.1))
    lag = 12  # 240 ms
    measured_rate = np.r_[np.zeros(lag), 0.9 * cmd_yaw[:-lag]]
    yaw = np.cumsum(measured_rate) * period_s
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi  # wrapped, as telemetry gives it
    speed = np.full(t.shape, 0.38)
    vel = np.c_[speed * np.cos(yaw), speed * np.sin(yaw)]
    down = -3.0 + 0.05 * np.sin(t)
    figures = tracking_figures(vel, down, yaw, np.full(t.shape, 0.4), cmd_yaw, period_s)
    assert figures["speed_ratio"] == pytest.approx(0.95)
    assert figures["height_std_m"] == pytest.approx(0.05 / math.sqrt(2), rel=0.01)
    assert figures["yaw_rate_delay_ms"] == pytest.approx(240.0)
    assert figures["yaw_rate_gain"] == pytest.approx(0.9, rel=0.01)


def test_tracking_figures_without_turns_give_no_yaw_figures():
    n = 100
    figures = tracking_figures(
        np.ones((n, 2)), np.zeros(n), np.zeros(n), np.ones(n), np.zeros(n), 0.02
    )
    assert math.isnan(figures["yaw_rate_gain"]) and math.isnan(figures["yaw_rate_delay_ms"])
    assert figures["height_std_m"] == 0.0
    assert np.isnan(heading_rate_rad_s(np.zeros(3), 0.02)).all()


def test_flight_trace_keeps_only_offboard_pilot_ticks_and_summarises_them():
    trace = FlightTrace(make_path("lemniscate"), origin=np.zeros(3))
    row = {
        "state": "OFFBOARD_ASSIST",
        "veh_n_m": 0.0,
        "veh_e_m": 0.0,
        "veh_d_m": -3.0,
        "veh_vn_m_s": 0.5,
        "veh_ve_m_s": 0.0,
        "veh_yaw_rad": 0.0,
        "stick_yaw": 0.0,
        "sp_kind": "pilot",
        "act_speed_m_s": 0.5,
        "act_yaw_rate_rad_s": 0.0,
    }
    for _ in range(30):
        trace.listener(row)
    trace.listener({**row, "sp_kind": "hover"})
    trace.listener({**row, "state": "READY"})
    assert len(trace.tracking) == 30
    figures = trace.tracking_figures(0.02)
    assert figures["speed_ratio"] == 1.0 and figures["height_std_m"] == 0.0
    assert figures["yaw_rate_gain"] is None  # no turn: no figure, JSON null


def test_summary_has_the_documented_keys_in_order():
    from daemon.app import Stats
    from lab.flight_trace import SUMMARY_KEYS, summary

    trace = FlightTrace(make_path("lemniscate"), origin=np.zeros(3))
    assert tuple(summary(Stats(), trace, 0.02)) == SUMMARY_KEYS


def test_summary_gives_the_sticks_and_the_commands_jse_on_the_sticks_alpha():
    """A smoothed command reads lower than the noisy stick it came from; a tick that flew raw
    (no selection, NaN) counts as the stick itself."""
    from types import SimpleNamespace

    from lab.flight_trace import summary

    rng = np.random.default_rng(0)
    t = np.arange(1500) * 0.02
    intended = 0.5 * np.sin(2 * np.pi * t / 12.0)
    stick = intended + rng.normal(0.0, 0.08, t.size)
    base = {"state": "OFFBOARD_ASSIST", "veh_n_m": 0.0, "veh_e_m": 0.0, "sp_kind": "hover"}

    def flown(commands):
        trace = FlightTrace(make_path("lemniscate"), origin=np.zeros(3))
        for s, c in zip(stick, commands, strict=True):
            trace.listener({**base, "stick_yaw": s, "sel_yaw": c})
        stats = SimpleNamespace(
            ticks=t.size, setpoints_sent=t.size, deadline_misses=0, engage_wait_s=0.0
        )
        return summary(stats, trace, 0.02)

    assisted = flown(intended)
    assert assisted["jse_command"] < 0.8 * assisted["jse_stick"]
    raw = flown(np.full(t.size, np.nan))
    assert raw["jse_command"] == raw["jse_stick"] == assisted["jse_stick"]
