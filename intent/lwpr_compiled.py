"""The LWPR bank's backends: the compiled kernel (numba, default) or the numpy reference.

``make_bank(cfg, n_models, track_input_stats, backend)`` gives a :class:`intent.lwpr_bank.Bank`
(numpy) or a :class:`CompiledBank` (the same arrays, every sample step and prediction in
:mod:`intent.lwpr_kernel`). Both hold identical state, so ``to_dict``/``from_dict``, copies and
the golden fixture are shared; the two agree to rounding (no fastmath, the same summation order;
``tests/intent/test_lwpr_backends.py``).

``backend="numba"`` falls back to numpy, with one ``RuntimeWarning`` per process, when numba is
missing or the kernels fail to compile or load (``kernel_status()`` says which and why): never a
crash. Whether the kernels were compiled now or loaded from numba's cache is the deployment's
concern (``teleopd warmup``, the daemon), not this module's.
"""

from __future__ import annotations

import time
import warnings
from types import ModuleType
from typing import Any

import numpy as np

from intent.lwpr_bank import Bank, LWPRConfig

BACKENDS = ("numba", "numpy")
DEFAULT_BACKEND = "numba"

_kernel: ModuleType | None = None
_status: dict[str, Any] = {}


def check_backend(name: Any) -> str:
    """``name`` if it is a backend name, else ValueError naming the allowed values."""
    if name not in BACKENDS:
        raise ValueError(f"backend={name!r} is not allowed: expected one of {', '.join(BACKENDS)}")
    return name


def load_kernel() -> ModuleType | None:
    """The compiled kernel module (importing it compiles or loads every signature), or None
    when numba is missing or compilation fails; tried once per process (``kernel_status``)."""
    global _kernel
    if _status:
        return _kernel
    t0 = time.perf_counter()
    try:
        from intent import lwpr_kernel

        _check_layout(lwpr_kernel)
    except Exception as exc:  # ImportError, a numba compile or cache error: numpy instead
        _status.update(available=False, error=f"{type(exc).__name__}: {exc}")
        warnings.warn(
            f"the numba LWPR kernel is unavailable ({_status['error']}); "
            "the LWPR models use the numpy backend (same results, about 10x slower)",
            RuntimeWarning,
            stacklevel=2,
        )
        return None
    _status.update(available=True, error=None, load_s=time.perf_counter() - t0)
    _kernel = lwpr_kernel
    return _kernel


def kernel_status() -> dict[str, Any]:
    """Whether the kernel loaded (``available``), why not (``error``) and how long importing it
    took (``load_s``: compile on a cold cache, load on a warm one); loads it if not yet tried."""
    load_kernel()
    return dict(_status)


def resolve_backend(name: str) -> str:
    """The backend that will run for the requested ``name``: "numba" only if it loads."""
    check_backend(name)
    if name == "numba" and load_kernel() is None:
        return "numpy"
    return name


def _check_layout(kernel: ModuleType) -> None:
    from intent.lwpr_bank import Layout

    names = tuple(name for name, _ in Layout.FIELDS)
    if names != kernel.FIELD_NAMES:
        raise RuntimeError("intent.lwpr_bank.Layout.FIELDS and the kernel's field order differ")


def make_bank(cfg: LWPRConfig, n_models: int, track_input_stats: bool, backend: str) -> Bank:
    """A bank of ``n_models`` sub-models on the resolved ``backend``."""
    if resolve_backend(backend) == "numba":
        return CompiledBank(cfg, n_models, track_input_stats)
    return Bank(cfg, n_models, track_input_stats)


class CompiledBank(Bank):
    """A :class:`intent.lwpr_bank.Bank` whose learning and prediction run in the compiled kernel, on
    the same arrays (rows, counts, validity), plus its own scratch buffers."""

    compiled = True

    def __init__(self, cfg: LWPRConfig, n_models: int, track_input_stats: bool = True):
        super().__init__(cfg, n_models, track_input_stats)
        kernel = load_kernel()
        if kernel is None:
            raise RuntimeError("the numba LWPR kernel is unavailable (see kernel_status())")
        self._kern = kernel
        n = cfg.n_in
        p = cfg.p
        L = self.layout
        self._offsets = np.array([L.slices[name].start for name, _ in L.FIELDS], dtype=np.int64)
        prm = np.zeros(kernel.N_FLOAT_PARAMS)
        prm[kernel.K_INIT_S2] = p["init_S2"]
        prm[kernel.K_INIT_LAMBDA] = p["init_lambda"]
        prm[kernel.K_W_GEN] = p["w_gen"]
        prm[kernel.K_W_PRUNE] = p["w_prune"]
        prm[kernel.K_METRIC_START] = p["metric_start"]
        prm[kernel.K_ADD_THRESHOLD] = p["add_threshold"]
        prm[kernel.K_PEN2] = 2.0 * p["penalty"] / n
        prm[kernel.K_TAU] = p["tau_lambda"]
        prm[kernel.K_LAM_STEP] = p["final_lambda"] * (1.0 - p["tau_lambda"])
        prm[kernel.K_META_RATE] = p["meta_rate"]
        prm[kernel.K_NORM_OUT] = p["norm_out"]
        self._prm = prm
        flg = np.zeros(kernel.N_FLAGS, dtype=np.int64)
        flg[kernel.G_N_IN] = n
        flg[kernel.G_GAUSSIAN] = self._gaussian
        flg[kernel.G_META] = self._meta
        flg[kernel.G_DIAG_ONLY] = self._diag_only
        flg[kernel.G_UPDATE_D] = self._update_D
        flg[kernel.G_DIAG_D] = self._diag_D
        flg[kernel.G_TRACK] = track_input_stats
        flg[kernel.G_N_REG_NEW] = self._n_reg_new
        self._flg = flg
        self._fresh_rows = np.ascontiguousarray(np.stack(self._fresh))
        self._norm_in = np.ascontiguousarray(cfg.norm_in, dtype=np.float64)
        self._work = kernel.scratch(n, self.capacity)
        self._no_rows = np.zeros((0, n))

    def copy(self) -> CompiledBank:
        """A deep copy with its own scratch buffers (copies may run in other threads)."""
        other = super().copy()
        other._work = self._kern.scratch(self.cfg.n_in, self.capacity)
        return other

    def __getstate__(self) -> dict[str, Any]:
        """Picklable (for the worker process): the kernel module is looked up again on load."""
        state = dict(self.__dict__)
        del state["_kern"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        kernel = load_kernel()
        if kernel is None:
            raise RuntimeError("the numba LWPR kernel is unavailable (see kernel_status())")
        self._kern = kernel

    def _args(self) -> tuple:
        return (
            self.rows, self.n_rfs, self._valid, self.capacity_hits, self.n_pruned, self.n_data,
            self.mean_x, self.var_x, self._offsets, self._prm, self._flg, self._fresh_rows,
            self._norm_in, *self._work,
        )  # fmt: skip

    def learn_raw(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Learn raw rows X (S, N) with raw targets Y (S, B) in order; the update values (S, B)
        in output units."""
        values = np.empty((X.shape[0], self.n_models))
        self._kern.bank_learn(*self._args(), _writable(X), _writable(Y), values)
        return values

    def predict_raw(self, b: int, X: np.ndarray, cutoff: float, with_conf: bool):
        """Sub-model b's mean, confidence and trusted flags (n,) at raw rows X, output units."""
        n = X.shape[0]
        mean = np.empty(n)
        conf = np.empty(n)
        trusted = np.zeros(n, dtype=bool)
        self._kern.bank_predict(
            *self._args(), int(b), _writable(X), float(cutoff), bool(with_conf), mean, conf, trusted
        )
        return mean, (conf if with_conf else None), (trusted if with_conf else None)

    def queue_tick(
        self,
        retired: np.ndarray,
        k: int,
        front: int,
        X: np.ndarray | None,
        Y: np.ndarray | None,
        C: np.ndarray | None,
        cutoff: float,
        rotate: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One queue tick in one kernel call (see ``intent.lwpr_kernel.queue_tick``): raw X
        (G, S, N) and Y (G, S) learned by every model of their group (None: nothing to learn),
        the front models predict raw candidates C (G, n, N) (None: no prediction), then, with
        ``rotate``, the front models are retired. Returns mean, conf, trusted (G, n) and the
        front models' RF counts (G,) before the rotation."""
        G = retired.shape[0]
        n_in = self.cfg.n_in
        if X is None:
            X = np.zeros((G, 0, n_in))
            Y = np.zeros((G, 0))
        if C is None:
            C = np.zeros((0, 0, n_in))
        shape = C.shape[:2]
        mean = np.empty(shape)
        conf = np.empty(shape)
        trusted = np.zeros(shape, dtype=bool)
        front_n_rfs = np.zeros(G, dtype=np.int64)
        self._kern.queue_tick(
            *self._args(), retired, int(k), int(front), _writable(X), _writable(Y), _writable(C),
            float(cutoff), mean, conf, trusted, front_n_rfs, bool(rotate),
        )  # fmt: skip
        return mean, conf, trusted, front_n_rfs


def _writable(a: np.ndarray) -> np.ndarray:
    """``a`` as the C-contiguous, writeable float64 array the kernel signatures name (copied
    only when it is not one already; a read-only array is a different numba type)."""
    if a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable:
        return a
    return np.array(a, dtype=np.float64, order="C")
