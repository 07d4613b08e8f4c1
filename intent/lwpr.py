"""Locally Weighted Projection Regression (LWPR), numpy only, as the reference C library does it.

Vijayakumar, D'Souza & Schaal (2005), as implemented by Klanke, Vijayakumar & Schaal's library
v1.2.6; the algorithm as implemented, with its departures, is written down in ``intent/LWPR.md``.

Public API::

    model = LWPR(n_in, n_out=1, backend="numba", **params)  # params: the reference's names, PARAMS
    model.update(x, y) -> ndarray (n_out,)       # one sample; returns the reference's update value
    model.update_batch(X, Y)                     # sequential semantics, one call
    model.predict(X, cutoff=0.001)               # (n,) for n_out == 1, else (n, n_out)
    model.predict_conf(X, cutoff=0.001)          # (mean, conf), same shapes; conf >= 0
    model.n_rfs, model.capacity_hits, model.to_dict(), LWPR.from_dict(d), model.copy()

Every model's receptive fields (RFs) live in a preallocated bank ``(B, max_rfs, F)``: one packed
row of ``F`` floats per RF. ``B`` independent sub-models (one per output here, one per queued model
in :mod:`intent.model_queue`) share one vectorised update over all active RFs, so a sample costs a
fixed number of numpy calls however many RFs or models there are.

The numpy bank (:mod:`intent.lwpr_bank`) is the readable reference. ``backend="numba"`` (the
default) runs the same algorithm, on the same arrays, in the compiled kernel
:mod:`intent.lwpr_kernel` (:mod:`intent.lwpr_compiled`), falling back to the numpy bank when
numba is unavailable. Imports run one way: ``lwpr`` -> ``lwpr_compiled`` -> ``lwpr_bank``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

# the bank, its parameters and its row layout live in intent.lwpr_bank (shared with the
# compiled backend without an import circle); re-exported here, where their users import them
from intent.lwpr_bank import (  # noqa: F401
    ARRAY_PARAMS,
    DEFAULT_CUTOFF,
    DEFAULTS,
    NO_PREDICTION_CONF,
    PARAMS,
    UPDATE_THRESHOLD,
    Bank,
    Layout,
    LWPRConfig,
    check_rows,
    config_to_params,
    fresh_row,
    make_config,
)
from intent.lwpr_compiled import make_bank, resolve_backend


class LWPR:
    """One LWPR model with ``n_out`` independent sub-models (one per output), as the reference.

    >>> import numpy as np
    >>> model = LWPR(1, init_D=20.0, init_alpha=40.0, penalty=1e-4)
    >>> _ = model.update_batch(np.linspace(0, 1, 50)[:, None], np.linspace(0, 1, 50))
    >>> model.n_rfs >= 1
    True
    """

    def __init__(self, n_in: int, n_out: int = 1, *, backend: str = "numba", **params: Any):
        if (
            isinstance(n_out, bool)
            or not isinstance(n_out, int | np.integer)
            or not 1 <= n_out <= 64
        ):
            raise ValueError(f"n_out={n_out!r} is not allowed: expected an integer in [1, 64]")
        self.cfg = make_config(n_in, params)
        self.n_in = self.cfg.n_in
        self.n_out = int(n_out)
        #: the backend that runs ("numpy" also when "numba" was asked for but is unavailable)
        self.backend = resolve_backend(backend)
        self._bank = make_bank(self.cfg, self.n_out, True, self.backend)

    # ------------------------------------------------------------------ properties
    @property
    def params(self) -> dict[str, Any]:
        """The hyper-parameters (validated, with defaults filled in)."""
        return config_to_params(self.cfg)

    @property
    def n_rfs(self) -> int:
        """Number of receptive fields (summed over outputs)."""
        return int(self._bank.n_rfs.sum())

    @property
    def n_rfs_per_output(self) -> list[int]:
        """Number of receptive fields of each output's sub-model."""
        return [int(v) for v in self._bank.n_rfs]

    @property
    def capacity_hits(self) -> int:
        """How often a new RF was needed but the sub-model held max_rfs already."""
        return int(self._bank.capacity_hits.sum())

    @property
    def n_data(self) -> int:
        """Number of samples learned."""
        return int(self._bank.n_data[0])

    # ------------------------------------------------------------------ learning
    def _check_xy(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        xa = np.asarray(x, dtype=float)
        if xa.shape != (self.n_in,):
            raise ValueError(f"x must have shape ({self.n_in},), got {np.shape(x)}")
        ya = np.asarray(y, dtype=float).reshape(-1) if np.ndim(y) <= 1 else None
        if ya is None or ya.shape != (self.n_out,):
            raise ValueError(f"y must have shape ({self.n_out},) or be a scalar, got {np.shape(y)}")
        if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
            raise ValueError("x and y must be finite (NaN or inf given)")
        return xa, ya

    def update(self, x: Any, y: Any) -> np.ndarray:
        """Learn one sample; returns the reference's update value (n_out,) in output units.

        A sample of the wrong shape or holding NaN/inf raises ValueError and changes nothing.
        """
        xa, ya = self._check_xy(x, y)
        if self._bank.compiled:
            return self._bank.learn_raw(xa[None, :], ya[None, :])[0]
        xn = xa / self.cfg.norm_in
        yn = ya / self.cfg.p["norm_out"]
        return self._bank.update(xa, xn, yn) * self.cfg.p["norm_out"]

    def update_batch(self, X: Any, Y: Any) -> np.ndarray:
        """Learn the rows of X (n, n_in) with targets Y (n,) or (n, n_out) in order.

        Same result as calling update row by row; the whole batch is checked first, so a bad row
        raises ValueError before anything is learned.
        """
        Xa, _ = check_rows(X, self.n_in)
        Ya = np.asarray(Y, dtype=float)
        if Ya.ndim == 1 and self.n_out == 1:
            Ya = Ya[:, None]
        if Ya.shape != (Xa.shape[0], self.n_out):
            raise ValueError(f"Y must have shape ({Xa.shape[0]},) or ({Xa.shape[0]}, {self.n_out})")
        if not np.isfinite(Ya).all():
            raise ValueError("Y holds NaN or inf")
        if self._bank.compiled:
            return self._bank.learn_raw(Xa, Ya)
        Xn = Xa / self.cfg.norm_in
        Yn = Ya / self.cfg.p["norm_out"]
        out = np.empty_like(Yn)
        for i in range(Xn.shape[0]):
            out[i] = self._bank.update(Xa[i], Xn[i], Yn[i])
        return out * self.cfg.p["norm_out"]

    # ------------------------------------------------------------------ prediction
    def _predict(self, X: Any, cutoff: float, with_conf: bool):
        Xa, single = check_rows(X, self.n_in)
        if not (isinstance(cutoff, int | float) and math.isfinite(cutoff) and cutoff >= 0.0):
            raise ValueError(f"cutoff={cutoff!r} is not allowed: expected a finite number >= 0")
        means, confs = [], []
        if self._bank.compiled:
            for b in range(self.n_out):
                mean, conf, _ = self._bank.predict_raw(b, Xa, float(cutoff), with_conf)
                means.append(mean)
                confs.append(conf)
        else:
            Xn = Xa / self.cfg.norm_in
            scale = self.cfg.p["norm_out"]
            for b in range(self.n_out):
                mean, conf, _ = self._bank.predict(b, Xn, float(cutoff), with_conf)
                means.append(mean * scale)
                confs.append(conf * scale if with_conf else None)

        def shape(parts):  # noqa: E306
            arr = np.stack(parts, axis=1)
            if self.n_out == 1:
                arr = arr[:, 0]
            return arr[0] if single else arr

        return shape(means), (shape(confs) if with_conf else None)

    def predict(self, X: Any, cutoff: float = DEFAULT_CUTOFF) -> np.ndarray:
        """Predictions for the rows of X: (n,) for one output, (n, n_out) otherwise.

        A single row (n_in,) gives a scalar array (or (n_out,)). RFs count where their activation
        exceeds ``cutoff`` and they are trustworthy; where none does, the prediction is 0.
        """
        return self._predict(X, cutoff, False)[0]

    def predict_conf(self, X: Any, cutoff: float = DEFAULT_CUTOFF) -> tuple[np.ndarray, np.ndarray]:
        """Predictions and the reference's one-sigma confidence bounds (>= 0; 1e20 where no
        trustworthy RF is active), same shapes as :meth:`predict`."""
        return self._predict(X, cutoff, True)

    # ------------------------------------------------------------------ state
    def to_dict(self) -> dict[str, Any]:
        """Exact, JSON-able state (parameters and every RF); ``from_dict`` inverts it."""
        return {
            "kind": "LWPR",
            "n_in": self.n_in,
            "n_out": self.n_out,
            "params": config_to_params(self.cfg),
            "sub_models": [self._bank.model_state(b) for b in range(self.n_out)],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, backend: str = "numba") -> LWPR:
        """Rebuild a model from :meth:`to_dict` output (ValueError if it is malformed)."""
        if d.get("kind") != "LWPR":
            raise ValueError("not an LWPR state (kind != 'LWPR')")
        model = cls(int(d["n_in"]), int(d["n_out"]), backend=backend, **d["params"])
        subs = d["sub_models"]
        if len(subs) != model.n_out:
            raise ValueError("sub_models does not match n_out")
        for b, state in enumerate(subs):
            model._bank.load_model_state(b, state)
        return model

    def copy(self) -> LWPR:
        """An independent deep copy."""
        other = object.__new__(LWPR)
        other.cfg = self.cfg
        other.n_in = self.n_in
        other.n_out = self.n_out
        other.backend = self.backend
        other._bank = self._bank.copy()
        return other

    def __repr__(self) -> str:
        return f"LWPR(n_in={self.n_in}, n_out={self.n_out}, n_rfs={self.n_rfs})"
