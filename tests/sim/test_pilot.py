"""Pilot model: seeded, bounded and quantized output, reaction delay, intermittent revisions."""

from __future__ import annotations

import math
import types
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.paths import make_path
from sim.pilot import PROFILE_NAMES, PilotModel, PilotProfile, profile

DT_S = 0.02
PATH = make_path("circle", radius_m=0.8)


def _obs(x: float, y: float, yaw: float, speed: float = 0.5):
    vel = np.array([speed * math.cos(yaw), speed * math.sin(yaw), 0.0])
    return types.SimpleNamespace(pos_ned_m=np.array([x, y, -2.0]), yaw_rad=yaw, vel_ned_m_s=vel)


def _pilot(prof: PilotProfile, seed: int = 0) -> PilotModel:
    return PilotModel(
        prof,
        seed,
        path=PATH,
        dt_s=DT_S,
        speed_max_m_s=1.25,
        yaw_rate_max_rad_s=2.0,
        hold_altitude_m=2.0,
    )


def _fly_static(pilot: PilotModel, n: int, obs) -> np.ndarray:
    return np.array([pilot.stick(obs, k * DT_S) for k in range(n)])


@pytest.mark.parametrize("name", PROFILE_NAMES)
def test_seeded_bounded_and_quantized(name):
    prof = profile(name)
    obs = _obs(0.0, 0.3, 0.4)
    a = _fly_static(_pilot(prof, 1), 200, obs)
    b = _fly_static(_pilot(prof, 1), 200, obs)
    c = _fly_static(_pilot(prof, 2), 200, obs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.all(np.abs(a) <= 1.0)
    steps = a / prof.stick_resolution
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_reaction_delay_holds_back_the_response():
    quiet = replace(
        profile("expert"),
        noise_floor=0.0,
        sdn_gain=0.0,
        tremor_rms=0.0,
        refractory_s=0.0,
        revise_threshold=0.0,
        correction_gain_sd=0.0,
        stick_resolution=0.0,
        lead_s=0.0,
        reaction_delay_s=0.2,
    )
    pilot = _pilot(quiet)
    on_path = _obs(0.0, 0.0, 0.0)
    off_path = _obs(0.0, 0.0, -1.0)  # suddenly heading well left of the path
    intended = []
    for k in range(40):
        pilot.stick(on_path if k < 10 else off_path, k * DT_S)
        intended.append(pilot.intended_yaw_stick)
    delay_ticks = round(0.2 / DT_S)
    before = intended[: 10 + delay_ticks]
    assert max(before) - min(before) < 1e-9  # nothing changes until the delay has passed
    assert intended[10 + delay_ticks] > before[-1] + 0.1  # then it steers right, back to the path


def test_intermittent_revisions_respect_the_refractory_period():
    prof = replace(profile("novice"), refractory_s=0.3)
    pilot = _pilot(prof)
    rng = np.random.default_rng(0)
    changes = []
    last = None
    for k in range(500):
        pilot.stick(_obs(*rng.normal(0, 0.3, 2), rng.uniform(-3, 3)), k * DT_S)
        if last is not None and pilot.intended_yaw_stick != last:
            changes.append(k)
        last = pilot.intended_yaw_stick
    assert len(changes) > 5
    assert np.min(np.diff(changes)) * DT_S >= 0.3 - 1e-9


@settings(max_examples=15, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-math.pi, math.pi))
def test_any_pose_gives_a_finite_stick(x, y, yaw):
    out = _fly_static(_pilot(profile("fatigued")), 30, _obs(x, y, yaw))
    assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= 1.0)


def test_profiles_from_yaml_mappings():
    p = PilotProfile.from_mapping({"profile": "fatigued", "tremor_rms": 0.05})
    assert p.tremor_rms == 0.05 and p.reaction_delay_s == profile("fatigued").reaction_delay_s
    with pytest.raises(ValueError, match="pilot.tremor_hz"):
        PilotProfile.from_mapping({"tremor_hz": 100.0})
    with pytest.raises(ValueError, match="pilot.delay: unknown key"):
        PilotProfile.from_mapping({"delay": 0.2})
    with pytest.raises(ValueError, match="profile='pro'"):
        profile("pro")


def test_every_pilot_of_configs_pilots_yaml_is_its_built_in_profile():
    from pathlib import Path

    import yaml

    text = (Path(__file__).resolve().parents[2] / "configs" / "pilots.yaml").read_text()
    pilots = yaml.safe_load(text)
    assert set(pilots) == {"novice", "shaky", "hurried", "cautious", "lapsing"}
    for name, section in pilots.items():
        assert PilotProfile.from_mapping(section) == profile(name), name
