"""One conformance suite over every incremental learner in intent/ (river/scikit-learn style):
inputs not mutated, deterministic, finite outputs, copy and serialise round-trip.

A learner is any class in an ``intent`` module with ``update``, ``to_dict``, ``from_dict`` and
``copy``; each needs a factory below (the discovery test fails for a new, unregistered one).
"""

import importlib
import inspect
import json
import pickle
import pkgutil

import numpy as np
import pytest

import intent
from intent.lwpr import LWPR
from intent.model_queue import ModelQueue


def _lwpr_feed(model, X, Y):
    model.update_batch(X, Y)


def _lwpr_predict(model, X):
    return np.concatenate(model.predict_conf(X))


def _queue_feed(queue, X, Y):
    for i in range(0, len(X), 6):
        queue.update(X[i : i + 6], Y[i : i + 6])
        queue.rotate()


def _queue_predict(queue, X):
    pred = queue.predict_front(X)
    return np.concatenate([pred.mean, pred.conf, pred.trusted.astype(float)])


LEARNERS = {
    "LWPR": (
        lambda: LWPR(3, init_D=4.0, w_gen=0.3, init_lambda=0.99, meta=True),
        _lwpr_feed,
        _lwpr_predict,
    ),
    "ModelQueue": (
        lambda: ModelQueue(4, 3, init_D=4.0, w_gen=0.3, init_lambda=0.95),
        _queue_feed,
        _queue_predict,
    ),
}


def discover():
    found = {}
    for info in pkgutil.iter_modules(intent.__path__):
        module = importlib.import_module(f"intent.{info.name}")
        for name, obj in inspect.getmembers(module, inspect.isclass):
            if obj.__module__ != module.__name__:
                continue
            if all(
                callable(getattr(obj, a, None)) for a in ("update", "to_dict", "from_dict", "copy")
            ):
                found[name] = obj
    return found


def data(seed=0, n=60):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, 3))
    return X, np.sin(3 * X[:, 0]) * X[:, 1] + 0.05 * rng.standard_normal(n)


def state(learner):
    return json.dumps(learner.to_dict(), sort_keys=True)


def test_every_learner_in_intent_is_covered():
    assert set(discover()) <= set(LEARNERS), "register a factory for the new learner"
    assert {"LWPR", "ModelQueue"} <= set(discover())


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_inputs_are_not_mutated(name):
    make, feed, predict = LEARNERS[name]
    X, Y = data()
    X0, Y0 = X.copy(), Y.copy()
    learner = make()
    feed(learner, X, Y)
    predict(learner, X)
    np.testing.assert_array_equal(X, X0)
    np.testing.assert_array_equal(Y, Y0)


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_deterministic_and_finite(name):
    make, feed, predict = LEARNERS[name]
    X, Y = data(1)
    a, b = make(), make()
    feed(a, X, Y)
    feed(b, X, Y)
    assert state(a) == state(b)
    out = predict(a, X)
    np.testing.assert_array_equal(out, predict(b, X))
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_copy_is_independent_and_equal(name):
    make, feed, predict = LEARNERS[name]
    X, Y = data(2)
    learner = make()
    feed(learner, X[:30], Y[:30])
    twin = learner.copy()
    assert state(twin) == state(learner)
    frozen = state(learner)
    feed(twin, X[30:], Y[30:])
    assert state(learner) == frozen  # learning in the copy leaves the original alone
    feed(learner, X[30:], Y[30:])
    assert state(twin) == state(learner)


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_serialise_round_trip_continues_identically(name):
    make, feed, predict = LEARNERS[name]
    X, Y = data(3)
    learner = make()
    feed(learner, X[:30], Y[:30])
    clone = type(learner).from_dict(json.loads(json.dumps(learner.to_dict())))
    assert state(clone) == state(learner)
    feed(learner, X[30:], Y[30:])
    feed(clone, X[30:], Y[30:])
    np.testing.assert_array_equal(predict(clone, X), predict(learner, X))


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_pickles_for_the_worker_process(name):
    make, feed, predict = LEARNERS[name]
    X, Y = data(4)
    learner = make()
    feed(learner, X, Y)
    clone = pickle.loads(pickle.dumps(learner))
    assert state(clone) == state(learner)
    np.testing.assert_array_equal(predict(clone, X), predict(learner, X))
