"""Hand-worked small cases, one per step of the LWPR update (see intent/LWPR.md)."""

import math

import numpy as np
import pytest

from intent.lwpr import LWPR


def rfs(model: LWPR, output: int = 0) -> dict:
    return model.to_dict()["sub_models"][output]["rfs"]


def test_first_sample_opens_an_rf_at_the_sample_with_init_d():
    model = LWPR(2, init_D=[[30.0, 4.0], [4.0, 20.0]], init_alpha=7.0)
    model.update(np.array([0.3, -0.2]), 1.5)
    state = rfs(model)
    assert model.n_rfs == 1
    assert state["c"] == [[0.3, -0.2]]
    np.testing.assert_allclose(state["D"][0], [[30.0, 4.0], [4.0, 20.0]], rtol=1e-14)
    M = np.array(state["M"][0])
    assert np.allclose(np.tril(M, -1), 0.0)  # D = M^T M with M upper triangular
    np.testing.assert_allclose(M.T @ M, [[30.0, 4.0], [4.0, 20.0]], rtol=1e-12)
    assert state["beta0"] == [1.5] and state["n_reg"] == [2.0] and state["trust"] == [0.0]


@pytest.mark.parametrize("x, opens", [(0.42, False), (0.44, True)])
def test_activation_against_w_gen_decides_a_new_rf(x, opens):
    # w = exp(-0.5 * 25 * x^2) crosses w_gen = 0.1 at |x| = sqrt(2 ln 10 / 25) = 0.4292
    assert math.exp(-0.5 * 25 * 0.42**2) > 0.1 > math.exp(-0.5 * 25 * 0.44**2)
    model = LWPR(1, init_D=25.0, w_gen=0.1)
    model.update(np.array([0.0]), 0.0)
    model.update(np.array([x]), 1.0)
    assert model.n_rfs == (2 if opens else 1)


def test_bisquare_kernel_has_compact_support():
    model = LWPR(1, init_D=25.0, kernel="bisquare", w_gen=0.1)
    model.update(np.array([0.0]), 0.0)
    # q = 25 x^2 >= 4 at |x| >= 0.4: activation exactly 0, so that RF does not learn at all
    before = rfs(model)
    model.update(np.array([0.41]), 3.0)
    after = rfs(model)
    assert model.n_rfs == 2
    assert after["sum_w"][0] == before["sum_w"][0] and after["beta0"][0] == before["beta0"][0]


def test_pls_update_of_one_rf_by_hand():
    lam, s2_init = 0.999, 1e-10
    model = LWPR(1, init_D=25.0, update_D=False)
    x0, y0, x1, y1 = 0.0, 1.0, 0.1, 2.0
    model.update(np.array([x0]), y0)
    model.update(np.array([x1]), y1)
    st = rfs(model)
    w = math.exp(-0.5 * 25.0 * (x1 - x0) ** 2)
    swl = 1e-10 * lam
    mean_x = (swl * 0.0 + w * x1) / (swl + w)
    beta0 = (swl * y0 + w * y1) / (swl + w)
    xmz, ymz = x1 - mean_x, y1 - beta0
    s = xmz  # U = P = 1 before the update
    SSs2 = lam * s2_init + w * s * s
    SSY = w * s * ymz
    SSX = w * s * xmz
    assert st["mean_x"][0][0] == pytest.approx(mean_x, rel=1e-12)
    assert st["beta0"][0] == pytest.approx(beta0, rel=1e-12)
    assert st["sum_w"][0][0] == pytest.approx(lam * 1e-10 + w, rel=1e-12)
    assert st["SSs2"][0][0] == pytest.approx(SSs2, rel=1e-9)
    assert st["beta"][0][0] == pytest.approx(SSY / SSs2, rel=1e-9)
    assert st["P"][0][0][0] == pytest.approx(SSX / SSs2, rel=1e-9)
    assert st["U"][0][0][0] == pytest.approx(math.copysign(1.0, w * ymz * xmz))
    # forgetting schedule (the RF did not learn from the sample that opened it):
    # n_data <- lambda n_data + 1, lambda <- tau lambda + (1 - tau) final
    assert st["n_data"][0][0] == pytest.approx(1e-10 * lam + 1.0, rel=1e-12)
    assert st["lam"][0][0] == pytest.approx(0.9999 * lam + 0.99999 * (1 - 0.9999), rel=1e-12)


@pytest.mark.parametrize(
    "target, narrows", [(lambda x: 2.0 * x, False), (lambda x: np.sin(12 * x), True)]
)
def test_press_gradient_narrows_on_curvature_and_widens_on_linear_data(target, narrows):
    model = LWPR(1, init_D=25.0, init_alpha=50.0, w_gen=1e-6)
    rng = np.random.default_rng(1)
    for _ in range(2000):
        x = rng.uniform(-0.3, 0.3, 1)
        model.update(x, float(target(x[0])) + 0.01 * rng.standard_normal())
    assert model.n_rfs == 1
    D = rfs(model)["D"][0][0][0]
    assert (D > 25.0) == narrows


def test_no_metric_learning_when_update_d_is_off():
    model = LWPR(1, init_D=25.0, update_D=False, w_gen=1e-6)
    rng = np.random.default_rng(1)
    for _ in range(500):
        x = rng.uniform(-0.3, 0.3, 1)
        model.update(x, float(np.sin(12 * x[0])))
    assert rfs(model)["D"] == [[[25.0]]]


def test_projection_added_after_the_mse_ratio_test_and_enough_data():
    model = LWPR(3, init_D=0.05, w_gen=0.1, update_D=False)
    rng = np.random.default_rng(0)
    added_at = None
    for i in range(1500):
        z = rng.uniform(-1, 1, 3)
        model.update(z * [1.0, 0.1, 0.01], z[0] + z[1] + 0.3 * z[2])
        n_reg = rfs(model)["n_reg"][0]
        if added_at is None and n_reg == 3:
            added_at = i
    assert model.n_rfs == 1
    # n_data * (1 - lambda) > 0.5 needs ~700 activations at lambda ~ 0.999
    assert added_at is not None and 690 < added_at < 1500
    assert rfs(model)["n_reg"] == [3.0]  # never more than n_in


def test_prune_removes_one_of_two_overlapping_rfs():
    model = LWPR(1, init_D=25.0, w_gen=0.1, w_prune=0.5)
    model.update(np.array([0.0]), 0.0)
    model.update(np.array([0.44]), 0.0)  # w = 0.089 <= w_gen: second RF
    assert model.n_rfs == 2
    # at 0.21: w = 0.576 and 0.516, both above w_prune; equal traces: the less active one goes
    model.update(np.array([0.21]), 0.0)
    assert model.n_rfs == 1
    assert rfs(model)["c"] == [[0.0]]
    assert model.to_dict()["sub_models"][0]["n_pruned"] == 1


def test_capacity_bound_counts_refused_rfs():
    model = LWPR(1, init_D=25.0, max_rfs=3)
    for x in [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]:
        model.update(np.array([x]), x)
    assert model.n_rfs == 3 and model.capacity_hits == 3


def test_new_rf_copies_the_metric_of_a_trustworthy_neighbour():
    model = LWPR(1, init_D=25.0, init_alpha=50.0, w_gen=0.2)
    rng = np.random.default_rng(3)
    for _ in range(400):
        x = rng.uniform(-0.15, 0.15, 1)
        model.update(x, float(np.sin(12 * x[0])))
    assert model.n_rfs == 1
    learned_D = rfs(model)["D"][0][0][0]
    assert learned_D != 25.0
    # w = exp(-0.5 D x^2) between 0.1*w_gen and w_gen: the new RF copies D
    x_new = math.sqrt(2 * math.log(1 / 0.1) / learned_D)
    model.update(np.array([x_new]), 0.0)
    assert model.n_rfs == 2
    state = rfs(model)  # the template is the neighbour after it learned from this sample
    assert state["D"][1] == state["D"][0] and state["alpha"][1] == state["alpha"][0]
    assert state["beta0"][1] == state["beta0"][0]


def test_outputs_are_independent_sub_models():
    both = LWPR(1, n_out=2, init_D=10.0)
    first, second = LWPR(1, init_D=10.0), LWPR(1, init_D=10.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        x = rng.uniform(-1, 1, 1)
        y = np.array([np.sin(3 * x[0]), x[0] ** 2])
        both.update(x, y)
        first.update(x, y[0])
        second.update(x, y[1])
    X = np.linspace(-1, 1, 11)[:, None]
    np.testing.assert_array_equal(
        both.predict(X), np.stack([first.predict(X), second.predict(X)], 1)
    )
    assert both.n_rfs_per_output == [first.n_rfs, second.n_rfs]


def test_normalisation_scales_inputs_and_outputs():
    plain = LWPR(1, init_D=25.0)
    scaled = LWPR(1, init_D=25.0, norm_in=10.0, norm_out=4.0)
    rng = np.random.default_rng(0)
    for _ in range(300):
        x = rng.uniform(-1, 1, 1)
        plain.update(x, float(np.sin(3 * x[0])))
        scaled.update(10.0 * x, 4.0 * float(np.sin(3 * x[0])))
    X = np.linspace(-1, 1, 7)[:, None]
    np.testing.assert_allclose(
        scaled.predict(10.0 * X), 4.0 * plain.predict(X), rtol=1e-9, atol=1e-12
    )
    assert scaled.n_rfs == plain.n_rfs
