"""Invariants of LWPR for any finite input (hypothesis): finite outputs, untouched on rejection,
batch = sequence, exact serialisation, validated parameters."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intent.lwpr import DEFAULTS, LWPR

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
SETTINGS = settings(max_examples=25, deadline=None)


def trained(n_in: int, seed: int, n: int = 120, **params) -> LWPR:
    model = LWPR(n_in, init_D=4.0, init_alpha=20.0, w_gen=0.3, init_lambda=0.99, **params)
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, n_in))
    model.update_batch(X, np.sin(2 * X.sum(1)) + 0.05 * rng.standard_normal(n))
    return model


def state_bytes(model: LWPR) -> str:
    return json.dumps(model.to_dict(), sort_keys=True)


@SETTINGS
@given(
    seed=st.integers(0, 10_000), rows=st.lists(st.tuples(finite, finite), min_size=1, max_size=8)
)
def test_predictions_finite_and_confidence_non_negative(seed, rows):
    model = trained(2, seed, meta=bool(seed % 2), diag_only=bool(seed % 3))
    X = np.array(rows)
    mean, conf = model.predict_conf(X)
    assert mean.shape == conf.shape == (len(rows),)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(conf)) and np.all(conf >= 0)
    np.testing.assert_array_equal(model.predict(X), mean)


@SETTINGS
@given(seed=st.integers(0, 10_000), x=st.tuples(finite, finite), y=finite)
def test_learning_any_finite_sample_keeps_the_model_finite(seed, x, y):
    model = trained(2, seed, n=40)
    model.update(np.array(x), y)
    mean, conf = model.predict_conf(np.array([x, (0.0, 0.0)]))
    assert np.all(np.isfinite(mean)) and np.all(conf >= 0)


BAD_SAMPLES = [
    (np.array([np.nan, 0.0]), 1.0),
    (np.array([0.0, np.inf]), 1.0),
    (np.array([0.0, 0.0]), np.nan),
    (np.array([0.0, 0.0]), -np.inf),
    (np.array([0.0, 0.0, 0.0]), 1.0),
    (np.array([[0.0, 0.0]]), 1.0),
    (np.array([0.0, 0.0]), [1.0, 2.0]),
]


@pytest.mark.parametrize("x, y", BAD_SAMPLES)
def test_rejected_sample_leaves_the_model_bit_identical(x, y):
    model = trained(2, 7)
    before = state_bytes(model)
    with pytest.raises(ValueError):
        model.update(x, y)
    with pytest.raises(ValueError):
        model.update_batch(np.vstack([np.zeros(2), np.ones(2)]), [0.0, np.nan])
    assert state_bytes(model) == before


@pytest.mark.parametrize("X", [np.array([[np.nan, 0.0]]), np.zeros((2, 3)), np.zeros((2, 2, 1))])
def test_bad_prediction_rows_raise(X):
    model = trained(2, 7)
    with pytest.raises(ValueError):
        model.predict(X)


@SETTINGS
@given(seed=st.integers(0, 10_000), n=st.integers(1, 60), meta=st.booleans())
def test_update_batch_equals_repeated_update(seed, n, meta):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 2))
    Y = np.cos(3 * X[:, 0]) * X[:, 1]
    params = dict(init_D=9.0, w_gen=0.3, init_lambda=0.98, meta=meta, diag_only=not meta)
    batch, single = LWPR(2, **params), LWPR(2, **params)
    out_batch = batch.update_batch(X, Y)
    out_single = np.array([single.update(x, y) for x, y in zip(X, Y, strict=True)])
    assert state_bytes(batch) == state_bytes(single)
    np.testing.assert_array_equal(out_batch, out_single)


@SETTINGS
@given(seed=st.integers(0, 10_000), n_in=st.integers(1, 3))
def test_to_dict_round_trips_exactly(seed, n_in):
    model = trained(n_in, seed, n=80, meta=True, diag_only=False)
    d = json.loads(json.dumps(model.to_dict()))
    clone = LWPR.from_dict(d)
    assert state_bytes(clone) == state_bytes(model)
    rng = np.random.default_rng(seed + 1)
    X = rng.uniform(-1, 1, (5, n_in))
    Y = rng.uniform(-1, 1, 5)
    model.update_batch(X, Y)
    clone.update_batch(X, Y)
    assert state_bytes(clone) == state_bytes(model)


@pytest.mark.parametrize(
    "name, value",
    [
        ("init_alpha", 0.0),
        ("w_gen", 1.5),
        ("w_gen", 0.0),
        ("penalty", -1.0),
        ("init_lambda", 1.1),
        ("kernel", "box"),
        ("meta", 1),
        ("max_rfs", 0),
        ("max_rfs", 2.5),
        ("init_S2", math.nan),
        ("init_D", -1.0),
        ("init_D", [[1.0, 2.0], [2.0, 1.0]]),
        ("init_D", [1.0, 2.0, 3.0]),
        ("norm_in", 0.0),
        ("norm_out", math.inf),
        ("no_such_parameter", 1.0),
        ("init_D", "wide"),
    ],
)
def test_bad_parameter_names_itself(name, value):
    with pytest.raises(ValueError, match=name):
        LWPR(2, **{name: value})


def test_defaults_are_the_reference_library_defaults():
    assert DEFAULTS["init_D"] == 25.0 and DEFAULTS["init_alpha"] == 50.0
    assert DEFAULTS["w_gen"] == 0.1 and DEFAULTS["w_prune"] == 1.0
    assert (DEFAULTS["init_lambda"], DEFAULTS["final_lambda"], DEFAULTS["tau_lambda"]) == (
        0.999,
        0.99999,
        0.9999,
    )
    assert DEFAULTS["diag_only"] and not DEFAULTS["meta"] and DEFAULTS["update_D"]
    assert DEFAULTS["penalty"] == 1e-6 and DEFAULTS["add_threshold"] == 0.5
    assert DEFAULTS["metric_start"] == 0.1
    params = LWPR(2).params
    assert params["init_D"] == [[25.0, 0.0], [0.0, 25.0]] and params["kernel"] == "gaussian"


def test_empty_model_predicts_zero_with_no_confidence():
    mean, conf = LWPR(2).predict_conf(np.zeros((3, 2)))
    np.testing.assert_array_equal(mean, 0.0)
    np.testing.assert_array_equal(conf, 1e20)
