"""The flight report: one self-contained HTML page from a flight log (`teleopd report`).

``load_flight(path)`` reads every part of the flight that ``path`` belongs to
(``flight-<stamp>-NNN.csv.gz``, in part order; a torn final block is skipped, as
``read_flight_log`` does) into numeric columns. ``summarize(flight)`` gives the numbers the
page states (duration, time in each state, misses, restarts, watchdog trips, events with
their times, JSE of the stick and of the command per engaged segment); it is pure and is
what the unit tests check. ``render_html(flight, summary)`` draws the figures with
matplotlib (Agg) and embeds them as base64 PNG, so the page fetches nothing and runs no
script.

JSE (``intent.metrics.steering_entropy``) of a segment is computed on the yaw axis, for the
pilot's stick and for the command (the selected action in stick units), both with the
stick's own alpha: the command's entropy is measured on the pilot's error scale, so a lower
value means the assistance smoothed what was flown.
"""

from __future__ import annotations

import base64
import html
import io
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from daemon.flightlog import read_flight_rows

STATE_COLOURS = {
    "DISCONNECTED": "#bdbdbd",
    "CONNECTED": "#90caf9",
    "READY": "#a5d6a7",
    "OFFBOARD_ASSIST": "#66bb6a",
    "OFFBOARD_RAW": "#ffb74d",
    "FAILSAFE": "#e57373",
}
AXES = ("speed", "yaw", "climb")
SETPOINT_OF_AXIS = {
    "speed": ("sp_pitch_rate_rad_s", "setpoint pitch rate (rad/s)"),
    "yaw": ("sp_yaw_rate_rad_s", "setpoint yaw rate (rad/s)"),
    "climb": ("sp_thrust", "setpoint thrust"),
}
MIN_JSE_SEGMENT_S = 2.0  # shorter engaged segments have too few samples for an entropy
MAX_EVENT_ROWS = 400
# the page may load nothing but its own inline style and data: images (no script, no fetch)
_CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
_PART = re.compile(r"^(flight-.+)-(\d{3})\.csv\.gz$")
_NUMERIC = (
    "t_s",
    "tick",
    "wall_time_s",
    "lag_ms",
    "deadline_miss",
    "worker_restarts",
    "assist_on",
    "assisted",
    "infer_us",
    "stick_speed",
    "stick_yaw",
    "stick_climb",
    "sel_speed",
    "sel_yaw",
    "sel_climb",
    "sp_pitch_rate_rad_s",
    "sp_yaw_rate_rad_s",
    "sp_thrust",
    "veh_n_m",
    "veh_e_m",
    "veh_d_m",
    *(f"eng_belief_{b}_{a}" for a in AXES for b in ("mean", "lo", "hi")),
)


@dataclass
class Flight:
    """One flight's columns (floats, NaN where a row had no value) and its text columns."""

    paths: list[Path]
    columns: dict[str, np.ndarray]
    state: list[str]
    events: list[str]
    rows: int = 0

    def col(self, name: str) -> np.ndarray:
        """A numeric column (all NaN if the log has no such column)."""
        return self.columns.get(name, np.full(self.rows, np.nan))


@dataclass
class Segment:
    """One engaged (offboard) stretch of the flight."""

    start_s: float
    end_s: float
    assisted_fraction: float
    jse_stick: float | None
    jse_command: float | None

    @property
    def duration_s(self) -> float:
        """Length in seconds."""
        return self.end_s - self.start_s


@dataclass
class Summary:
    """The numbers the report states."""

    duration_s: float
    ticks: int
    start_unix_s: float
    parts: int
    time_in_state_s: dict[str, float]
    deadline_misses: int
    worker_restarts: int
    watchdog_trips: int
    tick_errors: int
    gcs_texts: int
    events: list[tuple[float, str]] = field(default_factory=list)
    segments: list[Segment] = field(default_factory=list)


def flight_parts(path: str | Path) -> list[Path]:
    """Every part of the flight ``path`` belongs to, in order (just ``path`` if it is not named
    like the daemon's logs)."""
    path = Path(path)
    match = _PART.match(path.name)
    if not match:
        return [path]
    parts = sorted(path.parent.glob(f"{match.group(1)}-[0-9][0-9][0-9].csv.gz"))
    return parts or [path]


def _numbers(values: Sequence[str]) -> np.ndarray:
    """A column of CSV fields as floats (empty fields: NaN)."""
    texts = [v or "nan" for v in values]
    try:
        return np.array(texts, dtype=float)
    except ValueError:  # a field that is no number (a hand-edited log): NaN for that one
        out = np.full(len(texts), np.nan)
        for i, v in enumerate(texts):
            try:
                out[i] = float(v)
            except ValueError:
                pass
        return out


def load_flight(path: str | Path) -> Flight:
    """Read all parts of a flight into columns (torn final blocks are skipped)."""
    paths = flight_parts(path)
    header: list[str] = []
    rows: list[list[str]] = []
    for part in paths:
        part_header, part_rows = read_flight_rows(part)
        header = header or part_header
        rows.extend(part_rows)
    width = len(header)
    rows = [r if len(r) == width else (r + [""] * width)[:width] for r in rows]
    by_name = dict(zip(header, zip(*rows, strict=True), strict=True)) if rows else {}
    columns = {name: _numbers(by_name[name]) for name in _NUMERIC if name in by_name}
    state = list(by_name.get("state", ()))
    events = list(by_name.get("events", [""] * len(rows)))
    return Flight(paths, columns, state, events, len(rows))


def _tick_durations_s(t: np.ndarray) -> np.ndarray:
    """How long each row's state lasted: until the next row (the last row: the median step)."""
    if t.size == 0:
        return t
    steps = np.diff(t)
    last = float(np.median(steps)) if steps.size else 0.0
    return np.append(steps, last)


def _segments(flight: Flight, period_s: float) -> list[Segment]:
    from intent.metrics import stick_and_command_jse

    t = flight.col("t_s")
    engaged = np.array([s.startswith("OFFBOARD") for s in flight.state], dtype=bool)
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], engaged.view(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        seg_t = t[start:stop]
        assisted = flight.col("assisted")[start:stop]
        jse_stick = jse_command = None
        if seg_t[-1] - seg_t[0] >= MIN_JSE_SEGMENT_S:
            stick = np.nan_to_num(flight.col("stick_yaw")[start:stop])
            command = flight.col("sel_yaw")[start:stop]
            command = np.where(np.isfinite(command), command, stick)
            jse_stick, jse_command = stick_and_command_jse(stick, command, period_s)
        out.append(
            Segment(
                float(seg_t[0]),
                float(seg_t[-1]),
                float(np.nanmean(assisted)) if assisted.size else 0.0,
                jse_stick,
                jse_command,
            )
        )
    return out


def summarize(flight: Flight, period_s: float | None = None) -> Summary:
    """The report's numbers (``period_s``: the tick period; default: the median row step)."""
    t = flight.col("t_s")
    durations = _tick_durations_s(t)
    if period_s is None:
        period_s = float(np.median(np.diff(t))) if t.size > 1 else 0.02
    in_state: dict[str, float] = {}
    for state, dt in zip(flight.state, durations, strict=True):
        in_state[state] = in_state.get(state, 0.0) + float(dt)
    events: list[tuple[float, str]] = []
    counts = {"watchdog_tripped": 0, "tick_error": 0, "gcs": 0}
    for t_s, text in zip(t, flight.events, strict=True):
        for ev in filter(None, text.split("|")):
            events.append((float(t_s), ev))
            if ev == "watchdog_tripped":
                counts["watchdog_tripped"] += 1
            elif ev.startswith("tick_error:"):
                counts["tick_error"] += 1
            elif ev.startswith("gcs:"):
                counts["gcs"] += 1
    restarts = flight.col("worker_restarts")
    restarts = restarts[np.isfinite(restarts)]
    return Summary(
        duration_s=float(t[-1] - t[0] + durations[-1]) if t.size else 0.0,
        ticks=flight.rows,
        start_unix_s=float(flight.col("wall_time_s")[0]) if flight.rows else 0.0,
        parts=len(flight.paths),
        time_in_state_s=in_state,
        deadline_misses=int(np.nansum(flight.col("deadline_miss"))),
        worker_restarts=int(restarts.max() - restarts.min()) if restarts.size else 0,
        watchdog_trips=counts["watchdog_tripped"],
        tick_errors=counts["tick_error"],
        gcs_texts=counts["gcs"],
        events=events,
        segments=_segments(flight, period_s) if flight.rows else [],
    )


# ------------------------------------------------------------------ figures
PLOT_BINS = 1500  # a figure is ~1000 px wide: more points than this per line are not seen


def _decimate(t: np.ndarray, *series: np.ndarray) -> tuple[np.ndarray, ...]:
    """Thin a long flight for plotting, keeping each bin's extremes of the first series (spikes
    stay visible); the other series are taken at the same samples."""
    n = t.size
    if n <= 4 * PLOT_BINS:
        return (t, *series)
    k = n // PLOT_BINS
    m = (n // k) * k
    y = series[0][:m].reshape(-1, k)
    finite = np.isfinite(y)
    lo = np.where(finite, y, np.inf).argmin(axis=1)
    hi = np.where(finite, y, -np.inf).argmax(axis=1)
    base = np.arange(y.shape[0]) * k
    keep = np.unique(np.concatenate((base + lo, base + hi, np.arange(m, n))))
    return (t[keep], *(s[keep] for s in series))


def _png(fig: Any) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode()


def _state_spans(ax: Any, t: np.ndarray, states: Sequence[str]) -> None:
    """Shade the background by state: one image strip of ``2 * PLOT_BINS`` columns (a flight
    whose state flaps would otherwise need thousands of patches)."""
    from matplotlib.colors import to_rgba

    if t.size < 2:
        return
    columns = np.linspace(t[0], t[-1], 2 * PLOT_BINS)
    rows = np.clip(np.searchsorted(t, columns, side="right") - 1, 0, t.size - 1)
    names = sorted(set(states))
    palette = np.array([to_rgba(STATE_COLOURS.get(n, "#eeeeee"), 0.25) for n in names])
    index = {n: i for i, n in enumerate(names)}
    codes = np.array([index[s] for s in states])
    strip = palette[codes[rows]][np.newaxis, :, :]
    ax.imshow(
        strip,
        extent=(t[0], t[-1], 0, 1),
        transform=ax.get_xaxis_transform(),
        aspect="auto",
        interpolation="nearest",
        zorder=0,
    )
    ax.set_xlim(t[0], t[-1])


def _figures(flight: Flight) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = flight.col("t_s")
    out = []
    fig, axes = plt.subplots(3, 1, figsize=(12, 9), sharex=True)
    for ax, axis in zip(axes, AXES, strict=True):
        _state_spans(ax, t, flight.state)
        name, label = SETPOINT_OF_AXIS[axis]
        td, stick, sel, lo, hi, sp = _decimate(
            t,
            flight.col(f"stick_{axis}"),
            flight.col(f"sel_{axis}"),
            flight.col(f"eng_belief_lo_{axis}"),
            flight.col(f"eng_belief_hi_{axis}"),
            flight.col(name),
        )
        ax.fill_between(td, lo, hi, color="#7e57c2", alpha=0.2, lw=0, label="belief band")
        ax.plot(td, stick, lw=0.8, color="#212121", label="stick")
        ax.plot(td, sel, lw=0.8, color="#1e88e5", label="selected action")
        ax.set_ylabel(f"{axis} (stick units)")
        ax.set_ylim(-1.1, 1.1)
        twin = ax.twinx()
        twin.plot(td, sp, lw=0.6, color="#e53935", alpha=0.8, label=label)
        twin.set_ylabel(label, color="#e53935")
        handles = ax.get_legend_handles_labels()
        extra = twin.get_legend_handles_labels()
        ax.legend(handles[0] + extra[0], handles[1] + extra[1], loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time since start (s)")
    fig.tight_layout()
    out.append(("Stick, selected action and setpoint per axis (background: state)", _png(fig)))

    fig, (ax_lag, ax_inf) = plt.subplots(2, 1, figsize=(12, 5), sharex=True)
    _state_spans(ax_lag, t, flight.state)
    ax_lag.plot(*_decimate(t, flight.col("lag_ms")), lw=0.6, color="#424242")
    ax_lag.set_ylabel("tick lag (ms)")
    miss = flight.col("deadline_miss") > 0
    ax_lag.plot(t[miss], flight.col("lag_ms")[miss], "x", color="#e53935", ms=3, label="miss")
    if miss.any():
        ax_lag.legend(loc="upper right", fontsize=8)
    _state_spans(ax_inf, t, flight.state)
    ax_inf.plot(*_decimate(t, flight.col("infer_us") / 1000.0), lw=0.6, color="#5e35b1")
    ax_inf.set_ylabel("inference (ms)")
    ax_inf.set_xlabel("time since start (s)")
    fig.tight_layout()
    out.append(("Tick lag (misses marked) and inference time", _png(fig)))

    fig, ax = plt.subplots(figsize=(7, 7))
    north, east = flight.col("veh_n_m"), flight.col("veh_e_m")
    stride = max(1, flight.rows // (8 * PLOT_BINS))  # a plan view needs no 50 Hz detail
    states = np.array(flight.state[::stride])
    for state, colour in STATE_COLOURS.items():
        sel = states == state
        if sel.any():
            e, n = east[::stride][sel], north[::stride][sel]
            ax.plot(e, n, ".", ms=1.5, color=colour, label=state)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8, markerscale=6)
    fig.tight_layout()
    out.append(("Trajectory from the vehicle's position (plan view, by state)", _png(fig)))
    return out


# ------------------------------------------------------------------ page
def _table(head: Sequence[str] | None, rows: Sequence[Sequence[Any]]) -> str:
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    if head is None:
        return f"<table><tbody>{body}</tbody></table>"
    cells = "".join(f"<th>{html.escape(str(h))}</th>" for h in head)
    return f"<table><thead><tr>{cells}</tr></thead><tbody>{body}</tbody></table>"


def _fmt(value: float | None, digits: int = 3) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def render_html(flight: Flight, summary: Summary) -> str:
    """The whole page: summary, tables and embedded figures; no external resource, no script."""
    import time

    start = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(summary.start_unix_s))
    facts = [
        ("flight log", ", ".join(p.name for p in flight.paths)),
        ("start", start),
        (
            "duration",
            f"{summary.duration_s:.1f} s ({summary.ticks} ticks, {summary.parts} part(s))",
        ),
        ("deadline misses", summary.deadline_misses),
        ("worker restarts", summary.worker_restarts),
        ("stall watchdog trips", summary.watchdog_trips),
        ("tick errors", summary.tick_errors),
        ("ground-station texts", summary.gcs_texts),
    ]
    states = [
        (s, f"{d:.1f}", f"{100 * d / summary.duration_s:.1f} %" if summary.duration_s else "")
        for s, d in sorted(summary.time_in_state_s.items(), key=lambda kv: -kv[1])
    ]
    segments = [
        (
            i + 1,
            f"{g.start_s:.1f}",
            f"{g.duration_s:.1f}",
            f"{100 * g.assisted_fraction:.0f} %",
            _fmt(g.jse_stick),
            _fmt(g.jse_command),
        )
        for i, g in enumerate(summary.segments)
    ]
    events = [(f"{t:.2f}", ev) for t, ev in summary.events[:MAX_EVENT_ROWS]]
    more = len(summary.events) - len(events)
    figures = "".join(
        f'<figure><img alt="{html.escape(title)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(title)}</figcaption></figure>"
        for title, data in _figures(flight)
    )
    legend = "".join(
        f'<span class="chip" style="background:{c}">{html.escape(s)}</span>'
        for s, c in STATE_COLOURS.items()
    )
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_CSP}">
<title>teleopd flight report: {html.escape(flight.paths[0].name)}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #212121; max-width: 1200px; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 2px 8px; text-align: left; font-size: 90%; }}
figure {{ margin: 1em 0; }} img {{ max-width: 100%; }}
.chip {{ padding: 1px 6px; margin-right: 4px; border-radius: 3px; font-size: 85%; }}
</style></head><body>
<h1>teleopd flight report</h1>
{_table(None, facts)}
<h2>Time in each state</h2>
{_table(("state", "seconds", "share"), states)}
<p>States: {legend}</p>
<h2>Engaged segments</h2>
<p>Joystick steering entropy (JSE) on the yaw axis, of the pilot's stick and of the command
(the selected action), both on the stick's own error scale; segments shorter than
{MIN_JSE_SEGMENT_S:g} s have no JSE.</p>
{_table(("#", "start (s)", "length (s)", "assisted", "JSE stick", "JSE command"), segments)}
<h2>Figures</h2>
{figures}
<h2>Events</h2>
{_table(("t (s)", "event"), events)}
{f"<p>... and {more} more events (see the log's events column).</p>" if more > 0 else ""}
</body></html>
"""


def write_report(flight_log: str | Path, output: str | Path) -> Summary:
    """Read a flight (all its parts), write the page to ``output``; returns the summary."""
    flight = load_flight(flight_log)
    if flight.rows == 0:
        raise ValueError(f"{flight_log}: no rows (an empty or unreadable flight log)")
    summary = summarize(flight)
    Path(output).write_text(render_html(flight, summary), encoding="utf-8")
    return summary
