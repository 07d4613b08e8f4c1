"""LWPR learns the reference library's test problems to the library's accuracy.

Same data recipes as ``teleopd bench lwpr`` (numpy PCG64(seed)); the reference figures are those
of the C library v1.2.6 for the same seed and settings. Accuracy thresholds only, no timings.
"""

import numpy as np
import pytest

from intent.lwpr import LWPR


def cross(x):
    x1, x2 = x[:, 0], x[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


def nmse(y, yhat):
    return float(np.mean((y - yhat) ** 2) / np.var(y))


@pytest.mark.slow
def test_sin1d_reaches_the_reference_accuracy_in_20_epochs():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, 500)
    f = lambda v: 5 + 10 * np.sin(7.8 * np.log(1 + v)) / (1 + 0.1 * v**2)  # noqa: E731
    y = f(x) + 0.1 * x * rng.standard_normal(500)
    model = LWPR(1, init_D=20.0, init_alpha=40.0, penalty=1e-4)
    xt = np.linspace(0, 10, 500)
    for epoch in range(20):
        order = rng.permutation(500)
        model.update_batch(x[order, None], y[order])
        if epoch == 0:
            assert nmse(f(xt), model.predict(xt[:, None])) < 0.15  # reference: 0.086
    # reference (C library, seed 0): nMSE 0.0259 with 22 RFs
    assert nmse(f(xt), model.predict(xt[:, None])) <= 0.0259 * 1.1
    assert 22 * 0.75 <= model.n_rfs <= 22 * 1.25


@pytest.mark.slow
def test_cross_reaches_the_c_examples_accuracy_in_20000_samples():
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (20_000, 2))
    Y = cross(X) + rng.uniform(-0.05, 0.05, 20_000)
    model = LWPR(2, init_D=50.0, init_alpha=250.0, w_gen=0.2)
    model.update_batch(X, Y)
    g = np.linspace(-1, 1, 41)
    Xt = np.column_stack([a.ravel() for a in np.meshgrid(g, g, indexing="ij")])
    # reference (the C example, one run): nMSE 0.022 with 58 RFs
    assert nmse(cross(Xt), model.predict(Xt)) <= 0.023
    assert 58 * 0.75 <= model.n_rfs <= 58 * 1.25
    assert model.capacity_hits == 0
