"""The learned centre (intent.centre): cold it is the extrapolation, it learns to predict the
revealed intention better than the extrapolation, it stays deterministic and replayable, and
the engine with it keeps its invariants (full authority, uniform belief = raw input)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.centre import CentreModel, gaussian_weights
from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.filters import AlphaBetaFilter

CFG = EngineConfig()


def tremor_stick(n_ticks: int, tremor: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth intention and the stick: the intention plus 10 Hz tremor and white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_ticks) / 50.0
    intention = 0.5 * np.sin(2 * np.pi * 0.15 * t) + 0.2 * np.sin(2 * np.pi * 0.4 * t + 1.0)
    tremor_part = tremor * np.sin(2 * np.pi * 10.0 * t + 0.3)
    stick = intention + tremor_part + 0.01 * rng.normal(size=n_ticks)
    return intention, np.clip(stick, -1.0, 1.0)


def run(model: CentreModel, stick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model's prediction for t+1 and the alpha-beta extrapolation it corrects, per tick."""
    ab = AlphaBetaFilter(0.02, alpha=0.2, beta=0.01)
    preds, extraps = np.empty(stick.size), np.empty(stick.size)
    for k, u in enumerate(stick):
        ab(np.array([u]))
        extraps[k] = float(ab.predict(0.02)[0])
        preds[k] = model.observe(float(u), extraps[k])
    return preds, extraps


def test_label_weights_are_zero_phase_and_normalised():
    w = gaussian_weights(3.0, 9)
    np.testing.assert_allclose(w, w[::-1], atol=1e-15)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)


def test_a_cold_model_predicts_the_extrapolation():
    model = CentreModel.from_config(CFG)
    for k in range(CFG.centre_taps + 3):
        assert model.observe(0.01 * k, 0.5) == 0.5


@pytest.mark.parametrize("tremor", [0.02, 0.06])
def test_it_learns_to_predict_the_intention_better_than_the_extrapolation(tremor):
    intention, stick = tremor_stick(1500, tremor, seed=2)
    preds, extraps = run(CentreModel.from_config(CFG), stick)
    # the prediction made at t is for t + 1
    err_learned = np.sqrt(np.mean((preds[800:-1] - intention[801:]) ** 2))
    err_extrap = np.sqrt(np.mean((extraps[800:-1] - intention[801:]) ** 2))
    assert err_learned < 0.8 * err_extrap
    assert np.all(np.isfinite(preds))


def test_state_dict_round_trip_continues_identically():
    _, stick = tremor_stick(400, 0.04, seed=5)
    a = CentreModel.from_config(CFG)
    run(a, stick[:200])
    b = CentreModel.from_config(CFG)
    b.load_state_dict(a.state_dict())
    np.testing.assert_array_equal(run(a, stick[200:])[0], run(b, stick[200:])[0])
    with pytest.raises(ValueError, match="taps"):
        CentreModel.from_config(dataclasses.replace(CFG, centre_taps=4)).load_state_dict(
            a.state_dict()
        )


def test_a_long_still_stick_does_not_wind_up_the_covariance():
    model = CentreModel.from_config(CFG)
    run(model, np.zeros(3000))
    assert np.trace(model.P) <= 1e4 * (1 + 1e-9)
    _, stick = tremor_stick(300, 0.04, seed=1)
    preds, _ = run(model, stick)
    assert np.all(np.isfinite(preds)) and np.max(np.abs(preds)) < 2.0


def test_the_engine_learns_the_centre_only_with_learning_on():
    _, stick = tremor_stick(120, 0.04, seed=3)
    raws = np.stack([np.full(120, 0.4), stick, np.zeros(120)], axis=1)
    for beta, learned in ((CFG.beta, True), (0.0, False)):
        engine = IntentEngine(dataclasses.replace(CFG, beta=beta), seed=1)
        for u in raws:
            engine.observe_and_prepare(u, engine.select(u))
        (centre,) = engine.state_dict()["predictive"]["centre_models"]
        assert (centre["n_labelled"] > 0) is learned


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 1000), tremor=st.sampled_from([0.0, 0.03, 0.1]))
def test_full_authority_and_uniform_raw_hold_with_the_learned_centre(seed, tremor):
    _, stick = tremor_stick(120, tremor, seed=seed)
    stick[40:45] = 1.0  # full deflection
    stick[70:75] = 0.0  # centred
    raws = np.stack([np.full(120, 0.4), stick, np.zeros(120)], axis=1)
    engine = IntentEngine(CFG, seed=seed)
    uniform = IntentEngine(dataclasses.replace(CFG, prior="uniform"), seed=seed)
    for k, u in enumerate(raws):
        s = engine.select(u)
        if k in range(40, 45):
            assert s.stick[1] == 1.0
        if k in range(70, 75):
            assert s.stick[1] == 0.0
        engine.observe_and_prepare(u, s)
        su = uniform.select(u)
        nearest = uniform.selector.raw(u).stick[1]
        assert su.stick[1] == nearest or abs(su.stick[1] - u[1]) == pytest.approx(
            abs(nearest - u[1]), abs=1e-12
        )
        uniform.observe_and_prepare(u, su)


def test_nan_stick_is_rejected_without_a_state_change():
    engine = IntentEngine(CFG, seed=0)
    _, stick = tremor_stick(60, 0.03, seed=0)
    for y in stick:
        u = np.array([0.4, y, 0.0])
        engine.observe_and_prepare(u, engine.select(u))
    before = engine.state_dict()
    u = np.array([0.4, np.nan, 0.0])
    with pytest.raises(ValueError):
        engine.observe_and_prepare(u, engine.select(np.array([0.4, 0.0, 0.0])))
    after = engine.state_dict()
    assert after["predictive"]["centre_models"] == before["predictive"]["centre_models"]
