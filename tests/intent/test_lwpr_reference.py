"""Our LWPR replays the reference C library's first 400 updates: same RF counts, same predictions.

The fixture holds the inputs, targets, RF counts and probe predictions/confidences that the
reference library v1.2.6 produced (``tests/intent/data/lwpr_reference_traces.json``).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from intent.lwpr import LWPR

TRACES = json.loads((Path(__file__).parent / "data" / "lwpr_reference_traces.json").read_text())
PRED_TOL = 1e-9  # absolute, on outputs of order 1..10
# Confidences are compared squared (they are the square root of a difference that can cancel to
# ~1e-15): relative 1e-6, absolute 1e-12; 1e20 ("no RF qualifies") must match exactly.
CONF2_RTOL, CONF2_ATOL = 1e-6, 1e-12


def _model(case: dict, backend: str) -> LWPR:
    settings = dict(case["settings"])
    settings["kernel"] = settings.get("kernel", "Gaussian").lower()
    model = LWPR(case["n_in"], backend=backend, **settings)
    assert model.backend == backend
    return model


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("name", sorted(TRACES["cases"]))
def test_replays_reference_trace(name, backend):
    case = TRACES["cases"][name]
    model = _model(case, backend)
    n_probes = 0
    for step, (x, y, n_rfs) in enumerate(zip(case["x"], case["y"], case["n_rfs"], strict=True), 1):
        model.update(np.array(x), y)
        assert model.n_rfs == n_rfs, f"step {step}: {model.n_rfs} RFs, reference {n_rfs}"
        probes = case["probes"].get(str(step))
        if probes is None:
            continue
        X = np.array([p["x"] for p in probes])
        mean, conf = model.predict_conf(X)
        ref_mean = np.array([p["y"] for p in probes])
        ref_conf = np.array([p["conf"] for p in probes])
        np.testing.assert_allclose(mean, ref_mean, rtol=0, atol=PRED_TOL, err_msg=f"step {step}")
        none = ref_conf >= 1e19
        np.testing.assert_array_equal(conf[none], ref_conf[none], err_msg=f"step {step}")
        np.testing.assert_allclose(
            conf[~none] ** 2,
            ref_conf[~none] ** 2,
            rtol=CONF2_RTOL,
            atol=CONF2_ATOL,
            err_msg=f"step {step}",
        )
        np.testing.assert_allclose(model.predict(X), mean, rtol=0, atol=1e-12)
        n_probes += len(probes)
    assert n_probes >= 50
