"""`teleopd bench lwpr`: LWPR accuracy and speed on the reference library's own test cases.

Same data recipes (numpy PCG64(seed)) and settings as the reference figures measured with the C
library v1.2.6 (``reference-figures.json`` of the team's reference folder):

- ``cross``: the C example; 20 000 fresh samples in [-1, 1]^2, noise U(-0.05, 0.05),
  init_D = 50 I, init_alpha = 250, w_gen = 0.2, diagonal metric. Reference nMSE 0.022, 58 RFs.
- ``cross-meta``: the Matlab 2-D test; 500 samples, N(0, 0.1^2) noise, 20 epochs, init_D = 25 I,
  init_alpha = 250, w_gen = 0.2, full metric, meta learning. Reference 0.035 (10 seeds), 40 RFs.
- ``sin1d``: the Matlab 1-D test; 500 samples, 20 epochs, init_D = 20, init_alpha = 40,
  penalty = 1e-4. Reference 0.020 (10 seeds), 21 RFs.
- ``cross6d``: the cross of x1, x2 with four irrelevant inputs, cross-meta settings. The reference
  fails (0.91, 485 RFs); by default this runs our documented departure (``--variant ours``, see
  intent/LWPR.md), ``--variant reference`` runs the reference settings.

nMSE = mean squared error on the noiseless test set over the (population) variance of its
targets; predictions with cutoff 0.001 as in the library's tests. One JSON object on stdout;
``--seeds N`` runs seeds seed..seed+N-1 and reports their mean and spread too. ``--backend``
picks the LWPR backend (numba kernel by default); ``both`` runs every seed on both, alternating
which goes first, and adds a ``backends`` block with each one's nMSE, RF count and
``us_per_update`` / ``us_per_predict`` beside the reference's (``REFERENCE_US``).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from typing import Any

import numpy as np

REFERENCE = {  # C library v1.2.6, measured on this machine (reference-figures.json)
    "cross": {"nmse": 0.021985780886814132, "n_rfs": 58, "target_nmse": 0.023},
    "cross-meta": {"nmse": 0.035335491601998135, "n_rfs": 40.3, "target_nmse": 0.039},
    "sin1d": {"nmse": 0.019968421640090536, "n_rfs": 20.9, "target_nmse": 0.022},
    "cross6d": {"nmse": 0.9108589058818435, "n_rfs": 485.5, "target_nmse": 0.1},
}

#: the C library v1.2.6 from C alone on this kind of machine: about 1.5 us per update
REFERENCE_US = {"us_per_update": 1.5}

CROSS_META = {
    "init_alpha": 250.0,
    "w_gen": 0.2,
    "diag_only": False,
    "meta": True,
    "meta_rate": 250.0,
}

#: cross6d departure (intent/LWPR.md): wide initial RFs (init_D = 0.3 I instead of 25 I) so that
#: few RFs cover the 6-D cube and each is activated often enough to learn; a diagonal metric
#: without meta learning (meta drove the irrelevant dimensions narrow faster on the 500 repeated
#: points); error statistics and metric learning from ~10 activations on (metric_start 0.01).
CROSS6D_OURS = {"init_D": 0.3, "diag_only": True, "meta": False, "metric_start": 0.01}


def cross(x: np.ndarray) -> np.ndarray:
    """The reference's 2-D cross function of the first two columns of x."""
    x1, x2 = x[:, 0], x[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


def sin1d(x: np.ndarray) -> np.ndarray:
    """The reference's 1-D test function."""
    return 5 + 10 * np.sin(7.8 * np.log(1 + x)) / (1 + 0.1 * x**2)


def grid2d() -> np.ndarray:
    """The noiseless 41 x 41 test grid on [-1, 1]^2 (step 0.05)."""
    g = np.linspace(-1.0, 1.0, 41)
    a, b = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([a.ravel(), b.ravel()])


def make_case(name: str, seed: int, variant: str) -> dict[str, Any]:
    """Settings, training stream (in presentation order) and test set of one case and seed."""
    rng = np.random.default_rng(seed)
    if name == "cross":
        X = rng.uniform(-1, 1, (20_000, 2))
        Y = cross(X) + rng.uniform(-0.05, 0.05, 20_000)
        Xt = grid2d()
        settings = {"init_D": 50.0, "init_alpha": 250.0, "w_gen": 0.2}
        return {"n_in": 2, "settings": settings, "X": X, "Y": Y, "Xt": Xt, "Yt": cross(Xt)}
    if name == "sin1d":
        x = rng.uniform(0, 10, 500)
        y = sin1d(x) + 0.1 * x * rng.standard_normal(500)
        Xt = np.linspace(0, 10, 500)[:, None]
        settings = {"init_D": 20.0, "init_alpha": 40.0, "penalty": 1e-4}
        n_in, X0, Y0, Yt = 1, x[:, None], y, sin1d(Xt[:, 0])
    elif name == "cross-meta":
        X0 = rng.uniform(-1, 1, (500, 2))
        Y0 = cross(X0) + 0.1 * rng.standard_normal(500)
        Xt = grid2d()
        settings = {"init_D": 25.0, **CROSS_META}
        n_in, Yt = 2, cross(Xt)
    elif name == "cross6d":
        X0 = rng.uniform(-1, 1, (500, 6))
        Y0 = cross(X0) + 0.1 * rng.standard_normal(500)
        rest = np.random.default_rng(12345).uniform(-1, 1, (1681, 4))
        Xt = np.column_stack([grid2d(), rest])
        settings = {"init_D": 25.0, **CROSS_META}
        if variant == "ours":
            settings.update(CROSS6D_OURS)
        n_in, Yt = 6, cross(Xt)
    else:
        raise ValueError(f"unknown case {name!r}: expected one of {', '.join(REFERENCE)}")
    order = np.concatenate([rng.permutation(len(Y0)) for _ in range(20)])  # 20 epochs
    return {"n_in": n_in, "settings": settings, "X": X0[order], "Y": Y0[order], "Xt": Xt, "Yt": Yt}


def run_case(name: str, seed: int, variant: str, backend: str = "numba") -> dict[str, Any]:
    """Train on the case's stream, test on its noiseless set; timings from perf_counter."""
    from intent.lwpr import LWPR

    case = make_case(name, seed, variant)
    model = LWPR(case["n_in"], backend=backend, **case["settings"])
    if model.backend != backend:
        raise RuntimeError(f"backend {backend} is unavailable")
    X, Y = case["X"], case["Y"]
    t0 = time.perf_counter()
    model.update_batch(X, Y)
    t_update = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = model.predict(case["Xt"])
    t_predict = time.perf_counter() - t0
    Yt = case["Yt"]
    nmse = float(np.mean((Yt - pred) ** 2) / np.var(Yt))
    return {
        "case": name,
        "seed": seed,
        "n_train": int(len(Y)),
        "nmse": nmse,
        "n_rfs": model.n_rfs,
        "us_per_update": 1e6 * t_update / len(Y),
        "us_per_predict": 1e6 * t_predict / len(Yt),
        "capacity_hits": model.capacity_hits,
        "backend": model.backend,
    }


#: `teleopd bench lwpr` in one line, for the command line's help (this module joins the command
#: line through the plugin table: pyproject's entry points)
HELP = "LWPR accuracy and speed on the reference library's test cases"


def configure(parser: argparse.ArgumentParser) -> None:
    """Case, seed(s) and variant."""
    parser.add_argument("--case", choices=sorted(REFERENCE), default="cross", help="test case")
    parser.add_argument("--seed", type=int, default=0, help="data seed (PCG64)")
    parser.add_argument("--seeds", type=int, default=1, help="run N seeds from --seed, report mean")
    parser.add_argument(
        "--variant",
        choices=("ours", "reference"),
        default="ours",
        help="cross6d only: our documented departure (default) or the reference settings",
    )
    parser.add_argument(
        "--backend",
        choices=("numba", "numpy", "both"),
        default="numba",
        help="LWPR backend; both = each seed on numba and numpy, alternating",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object (always done)")


def run(args: argparse.Namespace) -> int:
    """Run the case for each seed; one JSON object on stdout, progress on stderr."""
    if args.seeds < 1:
        print("--seeds must be >= 1", file=sys.stderr)
        return 2
    names = ("numba", "numpy") if args.backend == "both" else (args.backend,)
    per_backend: dict[str, list[dict[str, Any]]] = {name: [] for name in names}
    for i, seed in enumerate(range(args.seed, args.seed + args.seeds)):
        for name in names[i % len(names) :] + names[: i % len(names)]:  # alternate the order
            try:
                res = run_case(args.case, seed, args.variant, name)
            except RuntimeError as exc:
                print(str(exc), file=sys.stderr)
                return 1
            print(
                f"{args.case} seed {seed} [{name}]: nMSE {res['nmse']:.4f}, {res['n_rfs']} RFs, "
                f"{res['us_per_update']:.1f} us/update",
                file=sys.stderr,
            )
            per_backend[name].append(res)
    runs = per_backend[names[0]]
    out = (
        dict(runs[0])
        if len(runs) == 1
        else {
            "case": args.case,
            "seed": args.seed,
            "seeds": [r["seed"] for r in runs],
            "n_train": runs[0]["n_train"],
            "nmse": float(np.mean([r["nmse"] for r in runs])),
            "nmse_std": float(np.std([r["nmse"] for r in runs])),
            "nmse_per_seed": [r["nmse"] for r in runs],
            "n_rfs": float(np.mean([r["n_rfs"] for r in runs])),
            "n_rfs_per_seed": [r["n_rfs"] for r in runs],
            "us_per_update": float(np.median([r["us_per_update"] for r in runs])),
            "us_per_predict": float(np.median([r["us_per_predict"] for r in runs])),
            "capacity_hits": int(sum(r["capacity_hits"] for r in runs)),
        }
    )
    if args.case == "cross6d":
        out["variant"] = args.variant
    if len(names) > 1:
        out["backends"] = {
            name: {
                "nmse": float(np.mean([r["nmse"] for r in rs])),
                "n_rfs": float(np.mean([r["n_rfs"] for r in rs])),
                "us_per_update": float(np.median([r["us_per_update"] for r in rs])),
                "us_per_predict": float(np.median([r["us_per_predict"] for r in rs])),
            }
            for name, rs in per_backend.items()
        }
    out["backend"] = args.backend
    ref = REFERENCE[args.case]
    out["reference"] = {"nmse": ref["nmse"], "n_rfs": ref["n_rfs"], **REFERENCE_US}
    out["target_nmse"] = ref["target_nmse"]
    out["machine"] = (
        f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}"
    )
    print(json.dumps(out))
    return 0
