"""Open-loop replay of recorded stick input through every condition (``teleopd replay``).

``read_stick_log(path)`` reads a CSV (or gzip CSV, ``.gz``) with a ``t_s``
column and stick columns in [-1, 1]: the pilot logs of ``shared/data`` (``roll``,
``pitch``, ``yaw``) and the daemon's own flight log (``stick_speed``,
``stick_yaw``, ``stick_climb``) alike. ``replay_log`` resamples the chosen
column onto the engine's tick by linear interpolation (logs are often 5-10 Hz),
feeds it as the adapted (yaw) dimension (the other axes from ``stick_speed``
/ ``stick_climb`` when present, else 0), runs each condition open loop and
reports, in stick units::

    {"conditions": {name: {"jse": .., "rms_deviation": .., "max_deviation": ..,
                           "changed_fraction": ..}}, "column": .., "ticks": .., ...}

``jse`` uses one alpha, that of the ``raw`` condition's output;
``rms_deviation`` / ``max_deviation`` are against the resampled input;
``changed_fraction`` is the share of ticks where the selection differs from the
input by more than 10 % of the range (0.2 stick units).

With ``sweep`` (a grid as ``sim.experiment.DEFAULT_SWEEP``) the summary also holds
``"sweeps": {family: [{"params": .., "jse": .., "rms_deviation": ..}]}`` for the LPF, 1€
and alpha-beta settings. ``aggregate(summaries)`` averages several logs' summaries: per
condition and per sweep setting the mean JSE and mean RMS deviation, how many logs each
condition is smoother than raw on, and which sweep settings have both a lower mean JSE and
a lower mean RMS deviation than each condition (the union front's verdict).
"""

from __future__ import annotations

import csv
import io
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from intent.config import YAW, EngineConfig
from intent.context import VehicleContext
from intent.metrics import jse_alpha, steering_entropy
from sim.conditions import Condition, sweep_conditions

#: 10 % of the stick range [-1, 1]
CHANGED_THRESHOLD = 0.2
DEFAULT_COLUMNS = ("stick_yaw", "yaw")


def _gunzip_members(data: bytes) -> bytes:
    """Concatenated gzip members (the daemon writes one per block), up to a torn last one."""
    out = []
    while data:
        d = zlib.decompressobj(wbits=31)
        try:
            chunk = d.decompress(data)
        except zlib.error:
            break
        if not d.eof:
            break  # a torn final member is dropped whole: keep the complete ones before it
        out.append(chunk)
        data = d.unused_data
    return b"".join(out)


def read_stick_log(path: str | FsPath) -> dict[str, np.ndarray]:
    """All numeric columns of a CSV / CSV.gz log by name; ``t_s`` required and increasing."""
    path = FsPath(path)
    raw = path.read_bytes()
    if raw[:2] == b"\x1f\x8b":
        raw = _gunzip_members(raw)
    text = raw.decode("utf-8", errors="replace")
    while text.startswith("# "):  # a flight log part's note lines (daemon/flightlog.py)
        text = text.partition("\n")[2]
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ValueError(f"{path}: empty file") from None
    if "t_s" not in header:
        raise ValueError(f"{path}: no t_s column (columns: {', '.join(header)})")
    # a torn last row (a flight log cut by SIGKILL) has fewer fields: leave it out
    rows = [r for r in reader if len(r) == len(header) and not r[0].startswith("#")]
    columns: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        try:
            columns[name] = np.array([float(r[i]) if r[i] != "" else np.nan for r in rows])
        except (ValueError, IndexError):
            continue  # a non-numeric column (mode names, events) is not a stick
    t = columns["t_s"]
    if t.size < 2:
        raise ValueError(f"{path}: needs at least two samples, has {t.size}")
    if not np.all(np.diff(t) > 0):
        order = np.argsort(t, kind="stable")
        keep = np.r_[True, np.diff(t[order]) > 0]
        columns = {k: v[order][keep] for k, v in columns.items()}
    return columns


def pick_column(columns: dict[str, np.ndarray], column: str | None) -> str:
    """The stick column to replay: ``column``, else ``stick_yaw``, else ``yaw``."""
    names = [n for n in columns if n != "t_s"]
    if column is not None:
        if column not in columns or column == "t_s":
            raise ValueError(f"column={column!r} is not in the log: columns are {', '.join(names)}")
        return column
    for name in DEFAULT_COLUMNS:
        if name in columns:
            return name
    raise ValueError(
        f"no stick_yaw or yaw column: choose one with --column from {', '.join(names)}"
    )


def resample(t_s: np.ndarray, values: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation onto a ``dt_s`` grid from the first to the last sample; NaN dropped."""
    ok = np.isfinite(values)
    t, v = t_s[ok], values[ok]
    if t.size < 2:
        raise ValueError("fewer than two finite samples in the replayed column")
    grid = np.arange(t[0], t[-1] + 1e-9, dt_s)
    return grid, np.clip(np.interp(grid, t, v), -1.0, 1.0)


#: the daemon's flight-log columns of the vehicle state (daemon/flightlog.py); rates optional
_FLIGHTLOG_STATE = ("veh_n_m", "veh_e_m", "veh_d_m", "veh_vn_m_s", "veh_ve_m_s", "veh_vd_m_s")
_FLIGHTLOG_RATES = ("veh_p_rad_s", "veh_q_rad_s", "veh_r_rad_s")
#: a pilot log's sibling ``<name>__state.csv`` (attitude in degrees, rates, NED velocity, altitude)
_STATE_FILE_COLUMNS = ("yaw_deg", "p_rads", "q_rads", "r_rads", "vn_ms", "ve_ms", "vd_ms", "alt_m")


def state_file_for(path: str | FsPath) -> FsPath:
    """The sibling vehicle-state file of a pilot log: ``X.csv`` -> ``X__state.csv``."""
    path = FsPath(path)
    name = path.name
    for suffix in (".csv.gz", ".csv"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return path.with_name(f"{name}__state.csv")


def _on_grid(t_s: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation onto ``grid`` (held at the ends); NaN samples dropped (0 if none)."""
    ok = np.isfinite(values)
    if ok.sum() < 1:
        return np.zeros(grid.size)
    return np.interp(grid, t_s[ok], values[ok])


def read_context(
    path: str | FsPath, columns: dict[str, np.ndarray], grid: np.ndarray
) -> list[VehicleContext] | None:
    """The vehicle's state on the replay's tick grid, or None when the log has none.

    From the daemon's own ``veh_*`` columns, else from a pilot log's sibling
    ``__state.csv`` (position north/east integrated from the velocity, down = -altitude)."""
    if all(c in columns for c in _FLIGHTLOG_STATE) and "veh_yaw_rad" in columns:
        t = columns["t_s"]
        pos = np.column_stack([_on_grid(t, columns[c], grid) for c in _FLIGHTLOG_STATE[:3]])
        vel = np.column_stack([_on_grid(t, columns[c], grid) for c in _FLIGHTLOG_STATE[3:]])
        yaw = _on_grid(t, np.unwrap(np.nan_to_num(columns["veh_yaw_rad"])), grid)
        rates = np.column_stack(
            [
                _on_grid(t, columns[c], grid) if c in columns else np.zeros(grid.size)
                for c in _FLIGHTLOG_RATES
            ]
        )
    else:
        state_path = state_file_for(path)
        if not state_path.is_file():
            return None
        state = read_stick_log(state_path)
        missing = [c for c in _STATE_FILE_COLUMNS if c not in state]
        if missing:
            raise ValueError(
                f"{state_path}: no {missing[0]} column (a vehicle-state file needs "
                f"{', '.join(_STATE_FILE_COLUMNS)})"
            )
        t = state["t_s"]
        vel = np.column_stack([_on_grid(t, state[c], grid) for c in ("vn_ms", "ve_ms", "vd_ms")])
        dt = np.diff(grid, prepend=grid[0])
        north_east = np.cumsum(vel[:, :2] * dt[:, None], axis=0)
        pos = np.column_stack([north_east, -_on_grid(t, state["alt_m"], grid)])
        yaw = _on_grid(t, np.unwrap(np.radians(np.nan_to_num(state["yaw_deg"]))), grid)
        rates = np.column_stack(
            [_on_grid(t, state[c], grid) for c in ("p_rads", "q_rads", "r_rads")]
        )
    yaw = np.angle(np.exp(1j * yaw))  # back into (-pi, pi]
    return [
        VehicleContext(tuple(p), tuple(v), float(y), tuple(r))
        for p, v, y, r in zip(pos.tolist(), vel.tolist(), yaw.tolist(), rates.tolist(), strict=True)
    ]


@dataclass
class Replay:
    """Per-tick input and outputs of one replayed log, and its summary."""

    column: str
    t_s: np.ndarray
    raw: np.ndarray  # resampled input (stick units)
    outputs: dict[str, np.ndarray]  # selected yaw stick per condition
    belief: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]  # lower, upper, mean
    summary: dict[str, Any]


def replay_log(
    path: str | FsPath,
    conditions: list[Condition],
    engine: EngineConfig,
    *,
    column: str | None = None,
    seed: int = 0,
    max_seconds: float | None = None,
    progress: Callable[[str], None] | None = None,
    sweep: Mapping[str, tuple[float, ...]] | None = None,
    use_context: bool = True,
) -> Replay:
    """Replay one log through ``conditions`` (``raw`` is added as the JSE baseline if missing)
    and, with ``sweep``, through every filter setting of that grid. With ``use_context`` the
    engine gets the vehicle's state per tick where the log has it (``read_context``)."""
    columns = read_stick_log(path)
    name = pick_column(columns, column)
    dt_s = 1.0 / engine.rate_hz
    t, yaw = resample(columns["t_s"], columns[name], dt_s)
    if max_seconds is not None:
        keep = t <= t[0] + max_seconds
        t, yaw = t[keep], yaw[keep]
    actions = np.zeros((t.size, 3))
    actions[:, YAW] = yaw
    for dim, other in ((0, "stick_speed"), (2, "stick_climb")):
        if other in columns and other != name:
            actions[:, dim] = resample(columns["t_s"], columns[other], dt_s)[1][: t.size]
    contexts = read_context(path, columns, t) if use_context else None
    if not any(c.name == "raw" for c in conditions):
        from sim.conditions import BUILTIN_CONDITIONS

        conditions = [BUILTIN_CONDITIONS["raw"], *conditions]
    outputs: dict[str, np.ndarray] = {}
    belief: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for cond in conditions:
        if progress is not None:
            progress(cond.name)
        out, beliefs = _run(cond, engine, seed, actions, contexts)
        outputs[cond.name] = out
        if beliefs is not None:
            belief[cond.name] = beliefs
    alpha = jse_alpha(outputs["raw"], dt_s)
    summary: dict[str, Any] = {
        "log": str(path),
        "context": contexts is not None,
        "column": name,
        "ticks": int(t.size),
        "duration_s": float(t[-1] - t[0]),
        "rate_hz": engine.rate_hz,
        "alpha": alpha,
        "jse_input": steering_entropy(yaw, dt_s, alpha),
        "conditions": {},
    }
    for cname, out in outputs.items():
        dev = out - yaw
        summary["conditions"][cname] = {
            "jse": steering_entropy(out, dt_s, alpha),
            "rms_deviation": float(np.sqrt(np.mean(dev * dev))),
            "max_deviation": float(np.max(np.abs(dev))),
            "changed_fraction": float(np.mean(np.abs(dev) > CHANGED_THRESHOLD)),
        }
    if sweep is not None:
        if progress is not None:
            progress("sweep")
        summary["sweeps"] = {}
        for fam, conds in sweep_conditions(sweep).items():
            rows = []
            for cond in conds:
                out = _run(cond, engine, seed, actions, contexts)[0]
                dev = out - yaw
                rows.append(
                    {
                        "params": dict(cond.params),
                        "jse": steering_entropy(out, dt_s, alpha),
                        "rms_deviation": float(np.sqrt(np.mean(dev * dev))),
                    }
                )
            summary["sweeps"][fam] = rows
    return Replay(name, t, yaw, outputs, belief, summary)


def _run(
    cond: Condition,
    engine: EngineConfig,
    seed: int,
    actions: np.ndarray,
    contexts: list[VehicleContext] | None = None,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray] | None]:
    """One condition open loop over ``actions`` (n, 3), with the vehicle's state per tick
    when known: its yaw output and, for an engine, the belief's (lower, upper, mean)."""
    n = actions.shape[0]
    stepper = cond.start(engine, seed)
    out = np.empty(n)
    lo, hi, mean = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        selection, record = stepper.step(actions[k], None if contexts is None else contexts[k])
        out[k] = selection.stick[YAW]
        if record is not None:
            lo[k] = record.belief_lower[YAW]
            hi[k] = record.belief_upper[YAW]
            mean[k] = record.belief_mean[YAW]
    return out, ((lo, hi, mean) if stepper.engine is not None else None)


def aggregate(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Means over several logs' summaries, smoother-than-raw counts and the sweeps' verdict.

    Only conditions (and sweep settings) present in every summary are averaged.
    """
    names = [n for n in summaries[0]["conditions"] if all(n in s["conditions"] for s in summaries)]
    out: dict[str, Any] = {"logs": len(summaries), "conditions": {}}
    for n in names:
        jse = [s["conditions"][n]["jse"] for s in summaries]
        raw = [s["conditions"]["raw"]["jse"] for s in summaries]
        dev = [s["conditions"][n]["rms_deviation"] for s in summaries]
        out["conditions"][n] = {
            "mean_jse": float(np.mean(jse)),
            "mean_rms_deviation": float(np.mean(dev)),
            "jse_below_raw": int(sum(a < b for a, b in zip(jse, raw, strict=True))),
        }
    if all("sweeps" in s for s in summaries):
        points = []
        for fam, rows in summaries[0]["sweeps"].items():
            for i, row in enumerate(rows):
                points.append(
                    {
                        "filter": fam,
                        "params": row["params"],
                        "mean_jse": float(np.mean([s["sweeps"][fam][i]["jse"] for s in summaries])),
                        "mean_rms_deviation": float(
                            np.mean([s["sweeps"][fam][i]["rms_deviation"] for s in summaries])
                        ),
                    }
                )
        out["sweeps"] = points
        for c in out["conditions"].values():
            c["dominated_by"] = [
                p
                for p in points
                if p["mean_jse"] < c["mean_jse"]
                and p["mean_rms_deviation"] < c["mean_rms_deviation"]
            ]
    return out
