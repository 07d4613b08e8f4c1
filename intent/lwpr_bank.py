"""The LWPR bank, numpy only: the readable reference the compiled kernel is held equal to.

Vijayakumar, D'Souza & Schaal (2005), as implemented by Klanke, Vijayakumar & Schaal's library
v1.2.6 (``intent/LWPR.md``). The hyper-parameters (``PARAMS``, ``make_config``), the packed row
of one receptive field (``Layout``) and ``Bank``, ``B`` independent sub-models learning and
predicting in one vectorised step. :mod:`intent.lwpr` builds its models on it and
:mod:`intent.lwpr_compiled` runs the same arrays in :mod:`intent.lwpr_kernel`; this module
imports neither, so the two do not import each other.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from spec import Spec, bad_value, validate

#: Scalar parameters, the reference's names and defaults (``lwpr_init_model``).
PARAMS: dict[str, Spec] = {
    "init_alpha": Spec(float, 0.0, None, lo_open=True, doc="learning rate of the elements of M"),
    "diag_only": Spec(bool, doc="learn only the diagonal of M"),
    "meta": Spec(bool, doc="incremental delta-bar-delta adaptation of the learning rates"),
    "meta_rate": Spec(float, 0.0, None, doc="meta learning rate"),
    "penalty": Spec(float, 0.0, None, doc="weight of the penalty on the size of D"),
    "w_gen": Spec(float, 0.0, 1.0, lo_open=True, doc="add an RF when no activation exceeds this"),
    "w_prune": Spec(float, 0.0, 1.0, lo_open=True, doc="prune when two RFs are active above this"),
    "init_lambda": Spec(float, 0.0, 1.0, lo_open=True, doc="initial forgetting factor"),
    "final_lambda": Spec(float, 0.0, 1.0, lo_open=True, doc="final forgetting factor"),
    "tau_lambda": Spec(float, 0.0, 1.0, doc="time constant of the forgetting schedule"),
    "init_S2": Spec(float, 0.0, None, lo_open=True, doc="initial SSs2 of a projection"),
    "add_threshold": Spec(float, 0.0, None, lo_open=True, doc="MSE ratio to add a projection"),
    "kernel": Spec("choice", choices=("gaussian", "bisquare"), doc="activation kernel"),
    "update_D": Spec(bool, doc="learn the distance metric at all"),
    "norm_out": Spec(float, 0.0, None, lo_open=True, doc="outputs are divided by this"),
    "max_rfs": Spec(
        int, 1, 100_000, doc="capacity of receptive fields per output (bounded memory)"
    ),
    "metric_start": Spec(
        float,
        0.0,
        1.0,
        lo_open=True,
        doc="departure knob: errors and metric learning start once n_data*(1-lambda) exceeds this "
        "(reference 0.1, about 108 activations)",
    ),
}

DEFAULTS: dict[str, Any] = {
    "init_D": 25.0,
    "init_alpha": 50.0,
    "diag_only": True,
    "meta": False,
    "meta_rate": 250.0,
    "penalty": 1e-6,
    "w_gen": 0.1,
    "w_prune": 1.0,
    "init_lambda": 0.999,
    "final_lambda": 0.99999,
    "tau_lambda": 0.9999,
    "init_S2": 1e-10,
    "add_threshold": 0.5,
    "kernel": "gaussian",
    "update_D": True,
    "norm_in": 1.0,
    "norm_out": 1.0,
    "max_rfs": 200,
    "metric_start": 0.1,
}

#: Parameters given as arrays (checked by hand: shape, finiteness, definiteness).
ARRAY_PARAMS = ("init_D", "norm_in")

UPDATE_THRESHOLD = 0.001  # an RF with activation above this learns from the sample (reference)
DEFAULT_CUTOFF = 0.001  # prediction cutoff of the reference's C++ wrapper and tests
NO_PREDICTION_CONF = 1e20  # the reference's confidence where no RF qualifies


@dataclass(frozen=True)
class LWPRConfig:
    """Validated, immutable hyper-parameters plus derived constants (init_M, fresh RF rows)."""

    n_in: int
    params: Mapping[str, Any]
    init_D: np.ndarray
    init_M: np.ndarray
    norm_in: np.ndarray

    @property
    def p(self) -> Mapping[str, Any]:
        """Shorthand for the scalar parameters."""
        return self.params


def _as_matrix(name: str, value: Any, n_in: int) -> np.ndarray:
    """A scalar, a diagonal (n_in,) or a full (n_in, n_in) SPD matrix, as a float matrix."""
    allowed = (
        f"a positive scalar, a ({n_in},) vector or a symmetric positive definite "
        f"({n_in}, {n_in}) matrix of finite numbers"
    )
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise bad_value(name, value, allowed) from None
    if arr.ndim == 0:
        arr = np.eye(n_in) * float(arr)
    elif arr.shape == (n_in,):
        arr = np.diag(arr)
    if arr.shape != (n_in, n_in) or not np.all(np.isfinite(arr)):
        raise bad_value(name, value, allowed)
    if not np.allclose(arr, arr.T) or np.any(np.linalg.eigvalsh(0.5 * (arr + arr.T)) <= 0.0):
        raise bad_value(name, value, allowed)
    return arr


def make_config(n_in: int, params: Mapping[str, Any]) -> LWPRConfig:
    """Validate ``params`` once (ValueError naming the parameter and its range) into a config."""
    if isinstance(n_in, bool) or not isinstance(n_in, int | np.integer) or not 1 <= n_in <= 64:
        raise bad_value("n_in", n_in, "an integer in [1, 64]")
    n_in = int(n_in)
    params = dict(params)
    arrays = {k: params.pop(k) for k in ARRAY_PARAMS if k in params}
    scalars = {
        **{k: v for k, v in DEFAULTS.items() if k not in ARRAY_PARAMS},
        **validate(PARAMS, params),
    }
    init_D = _as_matrix("init_D", arrays.get("init_D", DEFAULTS["init_D"]), n_in)
    init_D = 0.5 * (init_D + init_D.T)
    init_M = np.linalg.cholesky(init_D).T  # upper triangular, D = M^T M
    norm_in = np.array(arrays.get("norm_in", DEFAULTS["norm_in"]), dtype=float)
    if norm_in.ndim == 0:
        norm_in = np.full(n_in, float(norm_in))
    if norm_in.shape != (n_in,) or not np.all(np.isfinite(norm_in)) or np.any(norm_in <= 0):
        raise bad_value(
            "norm_in",
            arrays.get("norm_in"),
            f"a positive number or ({n_in},) positive finite numbers",
        )
    return LWPRConfig(n_in, scalars, init_D, init_M, norm_in)


def config_to_params(cfg: LWPRConfig) -> dict[str, Any]:
    """Plain (JSON-able) parameters that rebuild ``cfg`` exactly."""
    out = dict(cfg.params)
    out["init_D"] = cfg.init_D.tolist()
    out["norm_in"] = cfg.norm_in.tolist()
    return out


class Layout:
    """Column slices of one packed RF row for an input dimension ``n`` (R = n projections max)."""

    # (name, shape as a function of n); order defines the packed row
    FIELDS: tuple[tuple[str, str], ...] = (
        ("c", "n"),
        ("D", "nn"),
        ("M", "nn"),
        ("alpha", "nn"),
        ("b", "nn"),
        ("hM", "nn"),
        ("mean_x", "n"),
        ("beta0", "1"),
        ("var_x", "n"),
        ("U", "nn"),
        ("P", "nn"),
        ("SXresYres", "nn"),
        ("SSXres", "nn"),
        ("sum_w", "n"),
        ("SSs2", "n"),
        ("SSYres", "n"),
        ("beta", "n"),
        ("n_data", "n"),
        ("lam", "n"),
        ("sum_e_cv2", "n"),
        ("H", "n"),
        ("r", "n"),
        ("sum_e2", "1"),
        ("SSp", "1"),
        ("n_reg", "1"),
        ("trust", "1"),
        ("err_ready", "1"),
    )

    def __init__(self, n: int):
        self.n = n
        self.slices: dict[str, slice] = {}
        self.shapes: dict[str, tuple[int, ...]] = {}
        off = 0
        for name, kind in self.FIELDS:
            shape = {"n": (n,), "nn": (n, n), "1": ()}[kind]
            size = int(np.prod(shape)) if shape else 1
            self.slices[name] = slice(off, off + size) if shape else slice(off, off + 1)
            self.shapes[name] = shape
            off += size
        self.width = off

    def view(self, rows: np.ndarray, name: str) -> np.ndarray:
        """A view of field ``name`` of packed ``rows`` (..., F), shaped (..., *field_shape)."""
        sl = self.slices[name]
        shape = self.shapes[name]
        if not shape:
            return rows[..., sl.start]
        return rows[..., sl].reshape(rows.shape[:-1] + shape)


def fresh_row(cfg: LWPRConfig, layout: Layout, n_reg: int) -> np.ndarray:
    """The packed row of a new RF with ``n_reg`` projections, init_D/init_M/init_alpha (no centre).

    Unused projections keep U = P = 0 and SSs2 = 1 (an inert placeholder that keeps every division
    finite; they are masked everywhere and set to the reference's values when added).
    """
    n = cfg.n_in
    row = np.zeros(layout.width)
    v = lambda name: layout.view(row, name)  # noqa: E731
    v("D")[...] = cfg.init_D
    v("M")[...] = cfg.init_M
    v("alpha")[...] = cfg.p["init_alpha"]
    upper = np.triu(np.ones((n, n), dtype=bool))
    v("b")[...] = np.where(upper, np.log(v("alpha") + 1e-10), 0.0)
    v("SSs2")[...] = 1.0
    for r in range(n_reg):
        v("U")[r, r] = 1.0
        v("P")[r, r] = 1.0
        v("SSs2")[r] = cfg.p["init_S2"]
        v("sum_w")[r] = 1e-10
        v("n_data")[r] = 1e-10
        v("lam")[r] = cfg.p["init_lambda"]
    row[layout.slices["n_reg"].start] = n_reg
    return row


# the ufunc reductions themselves: ndarray.max/min and np.nonzero add Python layers per call
_max = np.maximum.reduce
_min = np.minimum.reduce


def _sum_last(x: np.ndarray) -> np.ndarray:
    """Sum over a short last axis, left to right as the reference's loops do (cheaper than
    numpy's reduction over a tiny inner axis)."""
    n = x.shape[-1]
    if n == 0:
        return np.zeros(x.shape[:-1])
    out = x[..., 0].copy() if n == 1 else x[..., 0] + x[..., 1]
    for i in range(2, n):
        out += x[..., i]
    return out


_add_reduce = np.add.reduce


def _sum_rows(x: np.ndarray) -> np.ndarray:
    """Sum over a short first axis, first row to last as the reference's loops do; a single row
    is returned as a view, two rows are added directly (cheaper than numpy's reduction, which
    wins from three rows on and, over a leading axis, also adds row by row)."""
    rows = x.shape[0]
    if rows == 1:
        return x[0]
    if rows == 2:
        return x[0] + x[1]
    return _add_reduce(x, 0)


def _max_rows(x: np.ndarray) -> np.ndarray:
    """Largest value over a short first axis (unrolled: numpy's axis reduction is slower)."""
    out = x[0]
    for i in range(1, x.shape[0]):
        out = np.maximum(out, x[i])
    return out


class _Constants:
    """Named float constants as 0-d arrays: numpy converts a Python float operand on every call,
    which costs about as much as the operation itself on the hot path's small arrays."""

    def __init__(self, **values: float):
        for name, value in values.items():
            setattr(self, name, np.array(float(value)))


class Bank:
    """``B`` independent LWPR sub-models over the same inputs, their RFs packed in one array.

    Sub-model ``b`` owns rows ``rows[b, :n_rfs[b]]`` in creation order (pruning moves the last RF
    into the gap, as the reference does). ``update`` applies one sample to every sub-model.
    """

    #: whether learning and prediction run in the compiled kernel (intent.lwpr_compiled)
    compiled = False

    def __init__(self, cfg: LWPRConfig, n_models: int, track_input_stats: bool = True):
        self.cfg = cfg
        self.track_input_stats = track_input_stats
        self.layout = Layout(cfg.n_in)
        self.n_models = n_models
        self.capacity = cfg.p["max_rfs"]
        self.rows = np.zeros((n_models, self.capacity, self.layout.width))
        self.n_rfs = np.zeros(n_models, dtype=np.int64)
        self.capacity_hits = np.zeros(n_models, dtype=np.int64)
        self.n_pruned = np.zeros(n_models, dtype=np.int64)
        self.n_data = np.zeros(n_models, dtype=np.int64)
        self.mean_x = np.zeros((n_models, cfg.n_in))
        self.var_x = np.zeros((n_models, cfg.n_in))
        n = cfg.n_in
        self._fresh = [fresh_row(cfg, self.layout, r) for r in range(n + 1)]
        self._upper = np.triu(np.ones((n, n), dtype=bool))
        self._learn_mask = np.eye(n, dtype=bool) if cfg.p["diag_only"] else self._upper
        self._learn_f = self._learn_mask.astype(float)
        self._eye = np.eye(n)
        self._r_index = np.arange(n)
        self._slot_index = np.arange(self.capacity)
        self._model_index = np.arange(n_models)
        L = self.layout
        # column slices of every field, plus adjacent blocks and strided diagonals for the hot path
        sl = dict(L.slices)
        sl["mean_x_beta0"] = slice(L.slices["mean_x"].start, L.slices["beta0"].stop)
        sl["sum_w_SSs2_SSYres"] = slice(L.slices["sum_w"].start, L.slices["SSYres"].stop)
        for name in ("M", "D", "alpha", "b", "hM"):
            sl[name + "_diag"] = slice(L.slices[name].start, L.slices[name].stop, n + 1)
        self._s = sl
        # with a diagonal metric that stays diagonal, activations need only the diagonal of D
        self._diag_D = bool(cfg.p["diag_only"]) and bool(
            np.all(cfg.init_D == np.diag(np.diag(cfg.init_D)))
        )
        # D = M*M exactly for every RF (init_M**2 == init_D): D need not be masked after a step
        self._dd_exact = self._diag_D and bool(
            np.all(np.diag(cfg.init_M) ** 2 == np.diag(cfg.init_D))
        )
        col = {name: sl.start for name, sl in L.slices.items() if not L.shapes[name]}
        col.update(
            lam0=L.slices["lam"].start,
            n_data0=L.slices["n_data"].start,
            sum_w0=L.slices["sum_w"].start,
        )
        self._col = col
        # first row of every field in the transposed (F, A) block of the active RFs
        self._o = {name: sl.start for name, sl in L.slices.items()}
        self._r_col = np.arange(n)[:, None]
        self._learn_mask = self._learn_mask[:, :, None]
        self._learn_f = self._learn_f[:, :, None]
        self._rows_flat = self.rows.reshape(-1, L.width)
        self._ones = np.ones(self.capacity)
        # slot b, i holds an RF of model b (1.0) or not (0.0): masks the activations
        self._valid = np.zeros((n_models, self.capacity))
        self._all_models = np.ones(n_models, dtype=bool)
        self._n_reg_new = min(2, n)
        # D, M, alpha are adjacent fields (Layout.FIELDS): one copy, then beta0
        self._template_slices = (
            slice(L.slices["D"].start, L.slices["alpha"].stop),
            L.slices["beta0"],
        )
        self._upper_flat = self._upper.ravel()
        p = cfg.p
        self._gaussian = p["kernel"] == "gaussian"
        self._meta = bool(p["meta"])
        self._diag_only = bool(p["diag_only"])
        self._update_D = bool(p["update_D"])
        self._k = _Constants(
            one=1.0, zero=0.0, two=2.0, four=4.0, half=0.5, tenth=0.1, quarter=0.25,
            mhalf=-0.5, eps=1e-10, tiny_norm=1e-24, lam_slow0=0.9, lam_slow1=0.1,
            near_all=0.99, two_n=2.0 * n, update_threshold=UPDATE_THRESHOLD,
            metric_start=p["metric_start"], add_threshold=p["add_threshold"], w_gen=p["w_gen"],
            pen2=2.0 * p["penalty"] / n, tau=p["tau_lambda"],
            lam_step=p["final_lambda"] * (1.0 - p["tau_lambda"]),
        )  # fmt: skip

    # ------------------------------------------------------------------ bookkeeping
    def reset_model(self, b: int) -> None:
        """Empty sub-model ``b`` (its rows are left as they are; they are masked by n_rfs)."""
        self.n_rfs[b] = 0
        self._valid[b] = 0.0
        self.capacity_hits[b] = 0
        self.n_pruned[b] = 0
        self.n_data[b] = 0
        self.mean_x[b] = 0.0
        self.var_x[b] = 0.0

    def copy(self) -> Bank:
        """A deep copy sharing only the immutable config."""
        other = object.__new__(type(self))
        other.__dict__.update(self.__dict__)
        for name in (
            "rows",
            "n_rfs",
            "capacity_hits",
            "n_pruned",
            "n_data",
            "mean_x",
            "var_x",
            "_valid",
        ):
            setattr(other, name, getattr(self, name).copy())
        other._rows_flat = other.rows.reshape(-1, self.layout.width)
        return other

    def model_state(self, b: int) -> dict[str, Any]:
        """Exact, JSON-able state of sub-model ``b``: model statistics and its RFs by field."""
        n = int(self.n_rfs[b])
        rows = self.rows[b, :n]
        return {
            "n_data": int(self.n_data[b]),
            "mean_x": self.mean_x[b].tolist(),
            "var_x": self.var_x[b].tolist(),
            "capacity_hits": int(self.capacity_hits[b]),
            "n_pruned": int(self.n_pruned[b]),
            "rfs": {name: self.layout.view(rows, name).tolist() for name, _ in Layout.FIELDS},
        }

    def load_model_state(self, b: int, state: Mapping[str, Any]) -> None:
        """Inverse of :meth:`model_state` (raises ValueError on a malformed state)."""
        try:
            rfs = state["rfs"]
            n = len(rfs["c"])
            if n > self.capacity:
                raise ValueError(f"state holds {n} RFs, more than max_rfs={self.capacity}")
            rows = np.zeros((n, self.layout.width))
            for name, _ in Layout.FIELDS:
                arr = np.array(rfs[name], dtype=float).reshape((n,) + self.layout.shapes[name])
                sl = self.layout.slices[name]
                rows[:, sl] = arr.reshape(n, sl.stop - sl.start)
            mean_x = np.array(state["mean_x"], dtype=float).reshape(self.cfg.n_in)
            var_x = np.array(state["var_x"], dtype=float).reshape(self.cfg.n_in)
        except (KeyError, TypeError) as exc:
            raise ValueError(f"malformed LWPR state: {exc!r}") from exc
        self.rows[b, :n] = rows
        self.n_rfs[b] = n
        self._valid[b] = 0.0
        self._valid[b, :n] = 1.0
        self.n_data[b] = int(state["n_data"])
        self.mean_x[b] = mean_x
        self.var_x[b] = var_x
        self.capacity_hits[b] = int(state.get("capacity_hits", 0))
        self.n_pruned[b] = int(state.get("n_pruned", 0))

    # ------------------------------------------------------------------ kernel
    def _kernel(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Activation w, dw/dq and d2w/dq2 of the quadratic form q."""
        if self.cfg.p["kernel"] == "gaussian":
            w = np.exp(-0.5 * q)
            return w, -0.5 * w, 0.25 * w
        base = 1.0 - 0.25 * q
        inside = base >= 0.0
        w = np.where(inside, base * base, 0.0)
        return w, np.where(inside, -0.5 * base, 0.0), np.where(inside, 0.125, 0.0)

    def _kernel_derivatives(self, q, bi, ri, w) -> tuple[np.ndarray, np.ndarray]:
        """dw/dq and d2w/dq2 of the learning RFs (``q[bi, ri]``, activations ``w``): the same
        values as :meth:`_kernel`, computed only where they are used."""
        if self.cfg.p["kernel"] == "gaussian":
            return -0.5 * w, 0.25 * w
        return self._kernel(q[bi, ri])[1:]

    def activations(self, xn: np.ndarray) -> tuple[np.ndarray, int]:
        """Quadratic forms q (B, m) of normalised input xn, shared (N,) or one row per sub-model
        (B, N), for the first m RF slots (invalid slots hold whatever their stale rows give;
        callers mask them with ``n_rfs``)."""
        m = int(_max(self.n_rfs)) if self.n_models else 0
        rows = self.rows[:, :m]
        n = self.cfg.n_in
        dx = (xn if xn.ndim == 1 else xn[:, None, :]) - rows[..., self._s["c"]]
        if self._diag_D:
            # (einsum adds the few products in order, as the unrolled sum did, in fewer calls)
            return np.einsum("bmi,bmi->bm", rows[..., self._s["D_diag"]], dx * dx), m
        D = rows[..., self._s["D"]].reshape(self.n_models, m, n, n)
        return np.einsum("bmi,bmi->bm", np.einsum("bmij,bmj->bmi", D, dx), dx), m

    # ------------------------------------------------------------------ update
    def update(
        self, x: np.ndarray, xn: np.ndarray, yn: np.ndarray, want_value: bool = True
    ) -> np.ndarray | None:
        """Learn one sample (raw x and normalised xn, both (N,) shared by every sub-model or (B, N)
        one row per sub-model; normalised yn (B,)) in every sub-model; returns the reference's
        update value per sub-model (weighted post-update fits of the trustworthy RFs, 0 without
        any), or None if not ``want_value``."""
        K = self._k
        self.n_data += 1
        if self.track_input_stats:
            # model statistics of the raw input (not used for learning; the reference keeps them)
            cnt = (self.n_data - 1).astype(float)[:, None]
            inv_n1 = 1.0 / (cnt + 1.0)
            self.mean_x[...] = (self.mean_x * cnt + x) * inv_n1
            dev = x - self.mean_x
            self.var_x[...] = (self.var_x * cnt + dev * dev) * inv_n1
        q, m = self.activations(xn)
        yp_out = np.zeros(self.n_models) if want_value else None
        if m == 0:
            self._add_or_prune(xn, yn, None, 0)
            return yp_out
        if self._gaussian:  # in place: q is not needed again for this kernel
            np.multiply(q, K.mhalf, out=q)
            w_all = np.exp(q, out=q)
        else:
            w_all = self._kernel(q)[0]
        if self.n_models > 1:
            w_all *= self._valid[:, :m]  # slots past a model's n_rfs are not RFs
        bi, ri = (w_all > K.update_threshold).nonzero()
        if bi.size:
            flat = bi * self.capacity + ri
            rows_flat = self._rows_flat
            # (F, A): each field a contiguous row block (take + copy: fancy indexing costs more)
            rec = rows_flat.take(flat, axis=0).T.copy()
            w = w_all[bi, ri]
            if self._gaussian:
                dwdq = w * K.mhalf
                ddwdqdq = w * K.quarter if self._meta else None
            else:
                dwdq, ddwdqdq = self._kernel(q[bi, ri])[1:]
            # the input of each active RF as an (N, 1) column that broadcasts, or (N, A)
            x_cols = xn[:, None] if xn.ndim == 1 else xn[bi].T
            yp_n, trust = self._update_rows(rec, x_cols, yn[bi], w, dwdq, ddwdqdq, want_value)
            if want_value:
                wt = w * trust  # (trust is a row of rec: used before the block is written back)
                num = np.bincount(bi, weights=wt * yp_n, minlength=self.n_models)
                den = np.bincount(bi, weights=wt, minlength=self.n_models)
                np.divide(num, den, out=yp_out, where=den > 0.0)
            rows_flat.T[:, flat] = rec  # cheaper than writing rec.T into the rows
        self._add_or_prune(xn, yn, w_all, m)
        return yp_out

    def _update_rows(self, rec, x_cols, y, w, dwdq, ddwdqdq, want_fit=True):
        """Update the active RFs in place (steps a-e of LWPR.md); ``rec`` (F, A) holds one RF
        per column, so every field is a contiguous (rows, A) block and per-RF scalars (A,)
        broadcast over it; ``x_cols`` is the normalised input, (N, 1) shared or (N, A) per RF.
        Returns each RF's post-update fit (None unless ``want_fit``) and whether it is
        trustworthy.

        Constants are 0-d arrays (``self._k``): numpy converts a Python float on every call."""
        K, o = self._k, self._o
        n = self.cfg.n_in
        A = rec.shape[1]
        n_reg_f = rec[o["n_reg"]]
        R = int(_max(n_reg_f))
        uniform = R == 1 or _min(n_reg_f) == R
        lam = rec[o["lam"] : o["lam"] + n]
        n_data = rec[o["n_data"] : o["n_data"] + n]
        lam0 = lam[0]
        nd0 = n_data[0]
        # views: lam and n_data change only in step e, after their last use
        if uniform:
            n_reg = None
            lam_last = lam[R - 1]
            nd_last = n_data[R - 1]
        else:
            n_reg = n_reg_f.astype(np.int64)
            ar = np.arange(A)
            lam_last = lam[n_reg - 1, ar]
            nd_last = n_data[n_reg - 1, ar]

        # a. weighted means with forgetting; mean_x, beta0, var_x are adjacent: one block
        # (per-RF factors are expanded once: same-shape operations skip numpy's broadcasting)
        swl = rec[o["sum_w"]] * lam0
        inv = K.one / (swl + w)
        xy = np.empty((n + 1, A))
        xy[:n] = x_cols
        xy[n] = y
        fac = np.empty((2 * n + 1, A))
        fac[...] = swl
        mv = rec[o["mean_x"] : o["mean_x"] + 2 * n + 1]
        mv *= fac
        wf = np.empty((n + 1, A))
        wf[...] = w
        mb = mv[: n + 1]
        mb += wf * xy
        fac[...] = inv
        mb *= fac[: n + 1]
        xy -= mb
        xmz = xy[:n]
        ymz = xy[n]
        var_x = mv[n + 1 :]
        var_x += wf[:n] * (xmz * xmz)
        var_x *= fac[n + 1 :]
        beta0 = mb[n]

        # b. PLS regression: project with the old U, P (direction r is rows r*n .. r*n+n-1)
        U = rec[o["U"] : o["U"] + R * n]
        P = rec[o["P"] : o["P"] + R * n]
        xres = np.empty((R, n, A))
        xres[0] = xmz
        s_old = np.empty((R, A))
        for r in range(R):
            if n > 2:  # the sum over the inputs written straight into its row
                _add_reduce(U[r * n : r * n + n] * xres[r], 0, None, s_old[r])
            else:
                s_old[r] = _sum_rows(U[r * n : r * n + n] * xres[r])
            if r + 1 < R:
                np.subtract(xres[r], P[r * n : r * n + n] * s_old[r], xres[r + 1])
        beta = rec[o["beta"] : o["beta"] + R]
        # cum[r + 1] = sum_{k <= r} beta_k s_k (old betas), so ev[0] = y~ (target of direction 1)
        # and ev[r + 1] = e_cv of direction r (target of direction r + 1)
        cum = np.empty((R + 1, A))
        cum[0] = 0.0
        np.multiply(beta, s_old, out=cum[1:])
        for r in range(2, R + 1):
            cum[r] += cum[r - 1]
        ev = ymz - cum
        target = ev[:R]
        e_cv = ev[1:]
        if uniform:
            act_r = None
            lam_eff = lam[:R]
            w_eff = w
        else:  # directions an RF does not have: forgetting 1, weight 0 (left unchanged)
            act_r = self._r_col[:R] < n_reg
            lam_eff = np.where(act_r, lam[:R], K.one)
            w_eff = w * act_r
        # sum_w, SSs2, SSYres share the forgetting factor: one block update
        stats = rec[o["sum_w"] : o["sum_w"] + 3 * n].reshape(3, n, A)[:, :R]
        ws = w_eff * s_old
        incr = np.empty((3, R, A))
        incr[0] = w_eff
        np.multiply(s_old, ws, incr[1])
        np.multiply(target, ws, incr[2])
        stats *= lam_eff
        stats += incr
        SXY = rec[o["SXresYres"] : o["SXresYres"] + R * n].reshape(R, n, A)
        SXY *= (K.lam_slow0 + K.lam_slow1 * lam_eff)[:, None]
        SXY += (w_eff * target)[:, None] * xres
        unorm2 = _add_reduce(SXY * SXY, 1)  # over the inputs, row by row
        U3 = U.reshape(R, n, A)
        if _min(unorm2, axis=None) > K.tiny_norm:
            np.divide(SXY, np.sqrt(unorm2)[:, None], U3)
        else:
            u_ok = unorm2 > K.tiny_norm
            U3[...] = np.where(
                u_ok[:, None], SXY / np.sqrt(np.where(u_ok, unorm2, K.one))[:, None], U3
            )
        SSX = rec[o["SSXres"] : o["SSXres"] + R * n].reshape(R, n, A)
        SSX *= lam_eff[:, None]
        SSX += ws[:, None] * xres
        SSs2 = stats[1]
        inv_s2 = K.one / SSs2
        np.multiply(stats[2], inv_s2, beta)
        np.multiply(SSX, inv_s2[:, None], P.reshape(R, n, A))
        SSp = rec[o["SSp"]]
        SSp *= lam_last
        SSp += _sum_rows(ws * ws * inv_s2)

        # project again with the new U, P
        s_new = np.empty((R, A))
        xr = xmz
        for r in range(R):
            if n > 2:
                _add_reduce(U[r * n : r * n + n] * xr, 0, None, s_new[r])
            else:
                s_new[r] = _sum_rows(U[r * n : r * n + n] * xr)
            if r + 1 < R:
                xr = xr - P[r * n : r * n + n] * s_new[r]
        last_ok = nd_last > K.two_n
        bs = beta * s_new
        if uniform:  # the last direction counts once its n_data > 2N: adding 0 * it is exact
            head = _sum_rows(bs[: R - 1]) if R > 1 else K.zero
            ypred = head + bs[R - 1] * last_ok
            e_cv_R = np.where(last_ok, e_cv[R - 1], e_cv[max(R - 2, 0)])
        else:
            n_use = n_reg - (~last_ok)
            ypred = _sum_rows(np.where(self._r_col[:R] < n_use, bs, K.zero))
            e_cv_R = e_cv[np.maximum(n_use - 1, 0), ar]
        e = ymz - ypred
        oml0 = K.one - lam0
        err_on = nd0 * oml0 > K.metric_start
        n_on = np.count_nonzero(err_on)
        if n_on:
            sum_e2 = rec[o["sum_e2"]]
            sec = rec[o["sum_e_cv2"] : o["sum_e_cv2"] + R]
            ready = rec[o["err_ready"]]
            # an RF that never collected errors holds sum_e2 = sum_e_cv2 = 0, so a zero weight
            # keeps it at exactly 0: masks only for RFs that collected errors and stopped
            w_on = w if n_on == A else w * err_on
            if act_r is None and (n_on == A or not np.count_nonzero(ready > err_on)):
                sum_e2 *= lam_last
                sum_e2 += w_on * e * e
                sec *= lam[:R]
                sec += w_on * e_cv * e_cv
            else:
                new_e2 = sum_e2 * lam_last + w * e * e
                new_sec = sec * lam[:R] + w * e_cv * e_cv
                on = err_on if act_r is None else err_on & act_r
                sum_e2[...] = np.where(err_on, new_e2, sum_e2)
                sec[...] = np.where(on, new_sec, sec)
            ready[...] = 1.0 if n_on == A else np.maximum(ready, err_on)
        trust = rec[o["trust"]]
        np.maximum(trust, nd0 > K.two_n, out=trust)
        yp_n = ypred + beta0 if want_fit else None

        # c. distance metric from the PRESS gradient
        if n_on and self._update_D:
            self._update_metric(
                rec, x_cols, w, dwdq, ddwdqdq, e_cv_R, e, s_new, R, n_reg, oml0, err_on, n_on == A,
                last_ok, SSs2,
            )  # fmt: skip

        # d. add a PLS direction
        added = False
        if n > 1 and (R < n or not uniform):
            added = self._maybe_add_projection(rec, n_reg_f, nd_last, lam_last, uniform)

        # e. forgetting schedule over the directions in use (after a possible addition)
        R2 = R
        if added:
            R2 = int(n_reg_f.max())
            uniform = R2 == 1 or n_reg_f.min() == R2
            n_reg = n_reg_f.astype(np.int64)
        nd = n_data[:R2]
        lm = lam[:R2]
        if uniform:
            nd *= lm
            nd += K.one
            lm *= K.tau
            lm += K.lam_step
        else:
            act = self._r_col[:R2] < n_reg
            nd[...] = np.where(act, nd * lm + K.one, nd)
            lm[...] = np.where(act, K.tau * lm + K.lam_step, lm)
        return yp_n, trust

    def _update_metric(
        self, rec, x_cols, w, dwdq, ddwdqdq, e_cv, e, s, R, n_reg, oml0, ok, all_ok, last_ok, SSs2
    ):
        """Step c: one PRESS-gradient step on M (optionally with IDBD meta learning), on the
        (F, A) block of :meth:`_update_rows`; ``n_reg`` is None when all RFs have R directions."""
        K, o = self._k, self._o
        n = self.cfg.n_in
        dir_ok = rec[o["n_data"] : o["n_data"] + R] * oml0 > K.metric_start  # (R, A)
        all_dir = np.count_nonzero(dir_ok) == dir_ok.size
        # directions not yet counted take s = 0 (exact with the 0/1 mask, finite values): their
        # terms and their H, r gains vanish
        s_m = s if all_dir else s * dir_ok.astype(float)
        Ps = s_m / SSs2
        ss = s_m * s_m / SSs2
        h = w * _sum_rows(ss)
        Pse = e * Ps
        W = rec[o["sum_w"]]
        sec = rec[o["sum_e_cv2"] : o["sum_e_cv2"] + R]
        if R == 1:
            E = sec[0].copy()
        elif n_reg is None:  # every RF has R directions: plain row picks
            E = np.where(last_ok, sec[R - 1], sec[R - 2])
        else:
            ar = np.arange(rec.shape[1])
            E = np.where(
                last_ok | (n_reg == 1), sec[n_reg - 1, ar], sec[np.maximum(n_reg - 2, 0), ar]
            )
        trans = rec[o["sum_e2"]] / (E + K.eps)
        trans = trans * trans
        trans = trans * trans  # to the 4th power, as the reference squares twice
        trans = np.minimum(trans, K.one)
        if not all_ok:
            trans = trans * ok  # RFs not yet collecting errors take no step
        H = rec[o["H"] : o["H"] + R]
        rr = rec[o["r"] : o["r"] + R]
        e_cv2 = e_cv * e_cv
        dJ1dw = (e_cv2 - E / W - K.two * _sum_rows(Pse * H + Ps * Ps * rr)) / W
        wW = w / W
        dx = x_cols - rec[o["c"] : o["c"] + n]
        pen2 = K.pen2  # 2 penalty / N: the penalty enters with a factor 2
        meta = self._meta
        nn = n * n
        if self._diag_only:
            # the diagonals of M, D, alpha, b, hM are strided row views of the block
            d = n + 1
            Md = rec[o["M"] : o["M"] + nn : d]
            Dd = rec[o["D"] : o["D"] + nn : d]
            alpha = rec[o["alpha"] : o["alpha"] + nn : d]
            aux = K.two * Md
            dx2 = dx * dx
            # dJ/dM = (w/W) 2 penalty/N D 2M + dJ1/dw dw/dq dx^2 2M, per-RF factors first
            dJdM = aux * ((wW * pen2) * Dd + (dwdq * dJ1dw) * dx2)
            maxM = _max_rows(np.abs(Md))
            if meta:
                dqdM = dx2 * aux
                dwdM = dqdM * dwdq
                ddwdMdM = ddwdqdq * dqdM * dqdM + K.two * dwdq * dx * dx
                ddJ2dMdM = pen2 * (K.two * Dd + aux * aux)
                ddJdMdM = self._ddJ1dwdw_terms(
                    e, h, w, e_cv2, W, E, Pse, Ps, s, H, wW, ddJ2dMdM, ddwdMdM, dJ1dw, dwdM
                )
                self._idbd(
                    rec[o["b"] : o["b"] + nn : d],
                    rec[o["hM"] : o["hM"] + nn : d],
                    alpha,
                    trans,
                    dJdM,
                    ddJdMdM,
                    ok,
                )
            dM = alpha * trans * dJdM
            big = dM > K.tenth * maxM
            if np.count_nonzero(big):
                alpha[...] = np.where(big, K.half * alpha, alpha)
                dM = np.where(big, K.zero, dM)
            Md -= dM
            # an RF that took no step keeps M, and D = M*M already holds where init_D does
            if all_ok or self._dd_exact:
                np.multiply(Md, Md, Dd)
            else:
                Dd[...] = np.where(ok, Md * Md, Dd)
        else:
            A = rec.shape[1]
            M = rec[o["M"] : o["M"] + nn].reshape(n, n, A)
            D = rec[o["D"] : o["D"] + nn].reshape(n, n, A)
            alpha = rec[o["alpha"] : o["alpha"] + nn].reshape(n, n, A)
            Mdx = np.einsum("nja,ja->na", M, dx)
            dqdM = K.two * Mdx[:, None] * dx[None]
            dwdM = dqdM * dwdq
            dJ2dM = K.two * pen2 * np.einsum("nia,ima->nma", M, D)
            mask = self._learn_f
            dJdM = (wW * dJ2dM + dwdM * dJ1dw) * mask
            maxM = np.max(np.abs(M) * mask, axis=(0, 1))
            if meta:
                ddwdMdM = ddwdqdq * dqdM * dqdM + K.two * dwdq * (dx * dx)[None]
                row_sq = np.sum(M * M, axis=1)
                Ddiag = D.reshape(nn, A)[:: n + 1]
                ddJ2dMdM = K.two * pen2 * (Ddiag[None] + row_sq[:, None] + M * M)
                ddJdMdM = self._ddJ1dwdw_terms(
                    e, h, w, e_cv2, W, E, Pse, Ps, s, H, wW, ddJ2dMdM, ddwdMdM, dJ1dw, dwdM
                )
                bM = rec[o["b"] : o["b"] + nn].reshape(n, n, A)
                hM = rec[o["hM"] : o["hM"] + nn].reshape(n, n, A)
                self._idbd(bM, hM, alpha, trans, dJdM, ddJdMdM, self._learn_mask & ok)
            dM = alpha * trans * dJdM
            big = dM > K.tenth * maxM
            alpha[...] = np.where(big & self._learn_mask, K.half * alpha, alpha)
            M[...] = M - np.where(big, K.zero, dM)
            D[...] = np.where(ok, np.einsum("kia,kja->ija", M, M), D)
        lam_r = rec[o["lam"] : o["lam"] + R]
        if not all_dir:  # uncounted directions: forgetting 1 and a zero gain leave H, r as they are
            lam_r = np.where(dir_ok, lam_r, K.one)
        one_mh = K.one - h
        gain_H = s_m * ((w / one_mh) * e_cv * trans)
        gain_r = (s_m * s_m) * ((w * w * e_cv2 / one_mh) * trans)
        H *= lam_r
        H += gain_H
        rr *= lam_r
        rr += gain_r

    def _ddJ1dwdw_terms(
        self, e, h, w, e_cv2, W, E, Pse, Ps, s, H, wW, ddJ2dMdM, ddwdMdM, dJ1dw, dwdM
    ):
        """Second derivative of the cost w.r.t. the elements of M (meta learning only); per-RF
        values (A,) broadcast over the trailing RF axis of the (..., A) element arrays."""
        K = self._k
        sPse = _sum_rows(s * Pse)
        dd = K.two * (e * e * h / w - e_cv2 / W) + E / (W * W)
        dd = (dd + _sum_rows(K.four * (Pse / W + Ps * sPse) * H)) / W
        return wW * ddJ2dMdM + ddwdMdM * dJ1dw + dwdM * dwdM * dd

    def _idbd(self, b, h, alpha, T, g, g2, on):
        """Incremental delta-bar-delta (Sutton 1992) with the reference's safety clips, on the
        learnable elements ``on``: b <- clip(b - clip(rate T g h)), alpha = exp(b),
        h <- h max(0, 1 - alpha T g2) - alpha T g."""
        b_new = np.clip(b - np.clip(self.cfg.p["meta_rate"] * T * g * h, -0.1, 0.1), -10.0, 10.0)
        a_new = np.exp(b_new)
        h_new = h * np.maximum(1.0 - a_new * g2 * T, 0.0) - a_new * T * g
        b[...] = np.where(on, b_new, b)
        alpha[...] = np.where(on, a_new, alpha)
        h[...] = np.where(on, h_new, h)

    def _maybe_add_projection(self, rec, n_reg_f, nd_last, lam_last, uniform):
        """Step d: add a PLS direction where the MSE ratio test and the data counts say so
        (``nd_last``, ``lam_last``: n_data and lambda of each RF's last direction; ``uniform``:
        all RFs have the same projection count); returns whether any RF got one."""
        K, o = self._k, self._o
        n = self.cfg.n_in
        ready = nd_last * (K.one - lam_last) > K.half
        if not uniform:  # (uniform: the caller checked that R < N)
            ready &= n_reg_f < n
        if not np.count_nonzero(ready):
            return False
        sec = rec[o["sum_e_cv2"] : o["sum_e_cv2"] + n]
        sum_w = rec[o["sum_w"] : o["sum_w"] + n]
        R = int(n_reg_f[0])
        if uniform and R > 1:  # the last two directions of every RF: one (2, A) block
            mse = sec[R - 2 : R] / sum_w[R - 2 : R]
            mse += K.eps
            mse_r1 = mse[0]
            mse_r = mse[1]
        elif uniform:
            mse_r = mse_r1 = sec[0] / sum_w[0] + K.eps
        else:
            ar = np.arange(rec.shape[1])
            last = n_reg_f.astype(np.int64) - 1
            prev = np.maximum(last - 1, 0)
            mse_r = sec[last, ar] / sum_w[last, ar] + K.eps
            mse_r1 = sec[prev, ar] / sum_w[prev, ar] + K.eps
        add = ready & (mse_r < K.add_threshold * mse_r1) & (nd_last > K.near_all * rec[o["n_data"]])
        if not np.count_nonzero(add):
            return False
        p = self.cfg.p
        for a in np.flatnonzero(add):
            r = int(n_reg_f[a])
            for name in ("U", "P", "SXresYres", "SSXres"):
                rec[o[name] + r * n : o[name] + r * n + n, a] = 0.0
            rec[o["U"] + r * n + r, a] = 1.0
            rec[o["P"] + r * n + r, a] = 1.0
            for name in ("SSYres", "beta", "n_data", "sum_e_cv2", "H", "r"):
                rec[o[name] + r, a] = 0.0
            rec[o["SSs2"] + r, a] = p["init_S2"]
            rec[o["sum_w"] + r, a] = 1e-10
            rec[o["lam"] + r, a] = p["init_lambda"]
            rec[o["n_reg"], a] = r + 1
            rec[o["SSp"], a] = 0.0
        return True

    # ------------------------------------------------------------------ add / prune
    def _add_or_prune(self, xn: np.ndarray, yn: np.ndarray, w_all, m: int) -> None:
        """Step 4: a new RF where no RF is activated above w_gen (centred at that sub-model's
        input: xn is (N,) shared or (B, N)); else prune an overlapping pair.
        ``w_all`` (B, m): activations of the first m slots (0 past each model's n_rfs)."""
        p = self.cfg.p
        w_gen = p["w_gen"]
        if m:
            w_max = _max(w_all, axis=1)
            need = w_max <= self._k.w_gen
        else:
            need = self._all_models
        ind_max = None
        if np.count_nonzero(need):
            if m:
                ind_max = w_all.argmax(axis=1)
            col = self._col
            for b in need.nonzero()[0].tolist():
                k = int(self.n_rfs[b])
                if k >= self.capacity:
                    self.capacity_hits[b] += 1
                    continue
                row = self.rows[b, k]
                src = self.rows[b, int(ind_max[b])] if m else None
                if m and float(w_max[b]) > 0.1 * w_gen and src[col["trust"]] > 0.0:
                    # copy D, M, alpha, beta0 and the projection count of the trustworthy
                    # most active RF (the template), the rest as a fresh RF
                    row[...] = self._fresh[int(src[col["n_reg"]])]
                    for sl in self._template_slices:
                        row[sl] = src[sl]
                    alpha = row[self._s["alpha"]]
                    row[self._s["b"]] = np.where(self._upper_flat, np.log(alpha + 1e-10), 0.0)
                else:
                    row[...] = self._fresh[self._n_reg_new]
                    row[col["beta0"]] = yn[b]
                row[self._s["c"]] = xn if xn.ndim == 1 else xn[b]
                self.n_rfs[b] = k + 1
                self._valid[b, k] = 1.0
        if p["w_prune"] < 1.0 and m >= 2:
            if ind_max is None:
                ind_max = w_all.argmax(axis=1)
            L = self.layout
            prune = ~need & (self.n_rfs >= 2)
            for b in np.flatnonzero(prune):
                w = w_all[b].copy()
                i_max = int(ind_max[b])
                w[i_max] = -1.0
                i_sec = int(np.argmax(w))
                if w[i_sec] <= p["w_prune"]:
                    continue
                tr_max = np.trace(L.view(self.rows[b, i_max], "D"))
                tr_sec = np.trace(L.view(self.rows[b, i_sec], "D"))
                gone = i_max if tr_max < tr_sec else i_sec
                last = int(self.n_rfs[b]) - 1
                if gone < last:
                    self.rows[b, gone] = self.rows[b, last]
                self.n_rfs[b] = last
                self._valid[b, last] = 0.0
                self.n_pruned[b] += 1

    # ------------------------------------------------------------------ predict
    def predict(self, b: int, Xn: np.ndarray, cutoff: float, with_conf: bool):
        """Mean, confidence and 'trusted' flag (n,) of sub-model ``b`` at normalised rows Xn.

        Everything per (row, RF) is an (n, m) array: the quadratic forms come from one matrix
        product, x'Dx - 2 x'Dc + c'Dc, and the PLS projections from another, s_r = x.u_r -
        mean_x.u_r - sum_{k<r} s_k (p_k.u_r), so nothing is formed per (row, RF, input)."""
        S, col = self._s, self._col
        n_in = self.cfg.n_in
        n = Xn.shape[0]
        m = int(self.n_rfs[b])
        if m == 0:
            return np.zeros(n), np.full(n, NO_PREDICTION_CONF), np.zeros(n, dtype=bool)
        rows = self.rows[b, :m]
        c = rows[:, S["c"]]
        D = rows[:, S["D"]]
        Dc = np.matmul(D.reshape(m, n_in, n_in), c[:, :, None])[:, :, 0]
        XX = (Xn[:, :, None] * Xn[:, None, :]).reshape(n, n_in * n_in)
        q = XX @ D.T - 2.0 * (Xn @ Dc.T) + _sum_last(Dc * c)
        w = np.exp(-0.5 * q) if self._gaussian else self._kernel(q)[0]  # no derivatives here
        trust = rows[:, col["trust"]] > 0.0
        sel = (w > cutoff) & trust
        ws = w * sel
        n_reg = rows[:, col["n_reg"]].astype(np.int64)
        ar = np.arange(m)
        n_data = rows[:, S["n_data"]]
        n_use = n_reg - (n_data[ar, n_reg - 1] <= 2.0 * n_in)
        n_use = np.maximum(n_use, 1)
        R = int(n_use.max())
        # directions an RF does not use get beta 0 and 1/SSs2 0: they add exactly 0
        use = self._r_index[:R] < n_use[:, None]  # (m, R)
        U = rows[:, S["U"]].reshape(m, n_in, n_in)[:, :R]
        P = rows[:, S["P"]].reshape(m, n_in, n_in)[:, :R]
        beta = rows[:, S["beta"]][:, :R] * use
        inv_s2 = use / rows[:, S["SSs2"]][:, :R]
        lin = (Xn @ U.reshape(m * R, n_in).T).reshape(n, m, R)
        off = np.matmul(U, rows[:, S["mean_x"]][:, :, None])[:, :, 0]  # (m, R): mean_x.u_r
        PU = np.matmul(P, U.transpose(0, 2, 1)) if R > 1 else None  # (m, R, R): p_k.u_r
        yk = np.empty((n, m))
        yk[...] = rows[:, col["beta0"]]
        s2 = np.zeros((n, m))
        s_prev = []
        for r in range(R):
            s = lin[:, :, r] - off[:, r]
            for k in range(r):
                s -= s_prev[k] * PU[:, k, r]
            s_prev.append(s)
            yk += s * beta[:, r]
            if with_conf:
                s2 += s * s * inv_s2[:, r]
        sum_w = ws @ self._ones[:m]
        has = sum_w > 0.0
        safe = np.where(has, sum_w, 1.0)
        wy = ws * yk
        sum_wy = wy @ self._ones[:m]
        mean = np.where(has, sum_wy / safe, 0.0)
        if not with_conf:
            return mean, None, None
        trusted = sel @ (rows[:, col["err_ready"]] > 0.0)  # any active, ready RF per row
        sec = rows[:, S["sum_e_cv2"]][ar, n_use - 1]
        den = rows[:, S["sum_w"]][ar, n_use - 1] - rows[:, col["SSp"]]
        with np.errstate(divide="ignore", invalid="ignore"):
            gamma = np.where(den != 0.0, sec / np.where(den != 0.0, den, 1.0), 0.0)
        sigma2 = gamma[None, :] * (1.0 + w * s2)
        total = (ws * sigma2 + wy * yk) @ self._ones[:m] - sum_wy * mean
        conf = np.where(has, np.sqrt(np.abs(total)) / safe, NO_PREDICTION_CONF)
        conf = np.where(np.isfinite(conf), conf, NO_PREDICTION_CONF)
        mean = np.where(np.isfinite(mean), mean, 0.0)
        return mean, conf, trusted


def check_rows(X: Any, n_in: int, name: str = "X") -> tuple[np.ndarray, bool]:
    """X as a float (n, n_in) array and whether a single row (n_in,) was given; ValueError if
    the shape is wrong or any value is NaN/inf."""
    arr = np.asarray(X, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n_in:
        raise ValueError(f"{name} must have shape (n, {n_in}) or ({n_in},), got {np.shape(X)}")
    if not np.isfinite(arr).all():  # the method: np.all's Python layer costs as much again
        raise ValueError(f"{name} holds NaN or inf")
    return arr, single
