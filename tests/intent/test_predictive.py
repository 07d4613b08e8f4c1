"""The predictive belief: its hindsight smoothing, the learned pilot noise, the prior's
recurrence without learning, and the invariants (uniform = raw, full authority)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.predictive import NoiseModel, log_predictive_belief, prior_width, zero_phase_weights

CFG = EngineConfig()


def smooth_stick(n_ticks: int, noise_std: float, seed: int) -> np.ndarray:
    """A pilot's smooth intention plus white stick noise of ``noise_std``, (n, 3) sticks."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / 50.0
    yaw = 0.5 * np.sin(2 * np.pi * 0.15 * t) + 0.2 * np.sin(2 * np.pi * 0.4 * t + 1.0)
    yaw = np.clip(yaw + noise_std * rng.standard_normal(n_ticks), -1.0, 1.0)
    return np.stack([np.full(n_ticks, 0.4), yaw, np.zeros(n_ticks)], axis=1)


def fly(engine: IntentEngine, raws: np.ndarray) -> tuple[list, list]:
    sels, recs = [], []
    for u in raws:
        sels.append(engine.select(u))
        recs.append(engine.observe_and_prepare(u, sels[-1]))
    return sels, recs


@pytest.mark.parametrize("half", [1, 3, 5, 8])
def test_hindsight_smoothing_is_zero_phase_and_passes_quadratics(half):
    w = zero_phase_weights(half)
    j = np.arange(-half, half + 1)
    np.testing.assert_allclose(w, w[::-1], atol=1e-12)  # zero phase: symmetric
    for poly in (np.ones_like(j), j, j * j, 0.3 - 0.02 * j + 0.004 * j * j):
        centre = poly[half]
        assert float(w @ poly) == pytest.approx(centre, abs=1e-9)


@pytest.mark.parametrize("noise_std", [0.01, 0.03])
def test_noise_model_learns_the_pilots_stick_noise(noise_std):
    model = NoiseModel(CFG, groups=1)
    raws = smooth_stick(900, noise_std, seed=3)[:, 1]
    estimates = []
    for k, u in enumerate(raws):
        model.learn((float(u),))
        if k > 400:
            estimates.append(model.noise_std(0, float(u))[0])
        model.rotate()
    # the quadratic smoothing's residual of white noise has std sigma * sqrt(1 - w_0)
    expected = noise_std * np.sqrt(1.0 - zero_phase_weights(CFG.noise_window)[CFG.noise_window])
    assert np.median(estimates) == pytest.approx(expected, rel=0.2)


def test_without_learning_the_prior_is_the_alpha_beta_recurrence():
    cfg = dataclasses.replace(CFG, beta=0.0, hold_ticks=0)
    engine = IntentEngine(cfg, seed=2)
    raws = smooth_stick(300, 0.03, seed=4)
    g = cfg.predict_std**2 / (cfg.predict_std**2 + cfg.sigma_sel**2)
    dt = 1.0 / cfg.rate_hz
    centre, rate = None, 0.0
    for u in raws:
        sel = engine.select(u)
        engine.observe_and_prepare(u, sel)
        if centre is None or sel.authority:
            estimate = float(sel.stick[1])
        else:
            r = float(u[1]) - centre
            estimate = centre + g * r
            rate += cfg.predict_rate_gain * r / dt
        centre = min(1.0, max(-1.0, estimate + rate * dt))
        state = engine.state_dict()["predictive"]
        assert state["centre"][0] == pytest.approx(centre, abs=1e-12)
        assert state["width"][0] == cfg.predict_std  # fixed: nothing is learned


def test_a_noisier_pilot_gets_a_narrower_prior_and_more_smoothing():
    noise_width = dataclasses.replace(CFG, centre_width="noise")

    def fly_profile(noise_std):
        recs = fly(IntentEngine(noise_width, seed=1), smooth_stick(600, noise_std, seed=5))[1]
        noise = np.median([r.conf_median[1] for r in recs[300:]])
        width = np.median([r.belief_upper[1] - r.belief_lower[1] for r in recs[300:]]) / 4.0
        return noise, width

    steady, shaky = fly_profile(0.008), fly_profile(0.03)
    assert shaky[0] > 2.0 * steady[0]  # the learned noise
    assert shaky[1] < 0.6 * steady[1]  # the belief's std follows it
    assert prior_width(CFG, shaky[0]) < CFG.predict_std < prior_width(CFG, steady[0])


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000), noise=st.sampled_from([0.0, 0.02, 0.1]))
def test_uniform_prior_with_learning_is_raw_input_for_the_whole_flight(seed, noise):
    cfg = dataclasses.replace(CFG, prior="uniform", noise_queue_length=10)
    engine = IntentEngine(cfg, seed=seed)
    raws = smooth_stick(120, noise, seed=seed)
    for u in raws:
        s = engine.select(u)
        nearest = engine.selector.raw(u).stick[1]
        # the nearest primitive, or at an exact tie its equally near twin
        assert s.stick[1] == nearest or abs(s.stick[1] - u[1]) == pytest.approx(
            abs(nearest - u[1]), abs=1e-12
        )
        engine.observe_and_prepare(u, s)


def test_tail_keeps_a_far_stick_reachable():
    grid = np.linspace(-1.0, 1.0, 101)
    narrow = log_predictive_belief(grid, 0.0, 0.01, 0.0)
    tailed = log_predictive_belief(grid, 0.0, 0.01, 0.05)
    assert np.all(np.isfinite(tailed)) and np.all(np.isfinite(narrow))
    assert tailed[-1] - tailed.max() > -10.0 > narrow[-1] - narrow.max()
