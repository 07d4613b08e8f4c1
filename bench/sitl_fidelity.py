"""Does the mock fly as the real autopilot does? ``teleopd sim`` on SITL and mock, alternating.

Each round boots a fresh SITL (``../shared/sitl/start-sitl``, parameters at their defaults),
flies ``teleopd sim --external URL --autopilot A --duration D`` against it, stops it, then flies
the same command against the mock (no ``--external``), with the same config: the embedded sim
config unless ``--config`` says otherwise, its flight-log folder moved into a temporary one.
Alternating keeps the two populations under the same load on a shared machine.

From each run's summary (``--json``) and flight log (offboard ticks with ``sp_kind`` pilot):
``path_rms_m``, ``speed_ratio``, ``yaw_rate_gain``, ``yaw_rate_delay_ms`` (the summary) and the
heading-frame ``forward_speed_sd_m_s`` and ``side_slip_rms_m_s`` (``sim.flight_metrics``).
A run whose telemetry stalled (the SITL process starved on a loaded machine, see
``telemetry_stalls``) is counted; the closing object compares the medians of all runs, and again
of the runs without a stall, against the PX4 fidelity work's targets: path RMS <= 1.5x the
mock's + 2 cm; speed ratio 0.95-1.05; forward-speed sd <= 1.3x and side-slip RMS <= 1.3x the
mock's; yaw-rate gain within 0.1 and delay within 60 ms of the mock's.

The path RMS is the course error on the simulator's ground truth, what the pilot sees
(``lab.flight_trace``: ``path_rms_m``, ``pilot_view``), beside the estimate's own error
(``estimate_pos_rms_m``, ``estimate_yaw_rms_deg``). ``--raw`` flies the raw stick (assistance
off), ``--mock-estimate-errors px4_ekf2`` gives the mock PX4's estimate errors, ``--sides sitl``
or ``mock`` flies one side only.

Run from the worktree: ``python -m bench.sitl_fidelity --autopilot px4 --instance 4 --rounds 2``.
Prints one JSON object per run and a last one with the medians, the verdicts and the load
averages (``os.getloadavg``) before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.sitl import SitlAutopilot, SitlError, SitlUnavailable

REPO = Path(__file__).resolve().parents[1]
#: seconds a ready PX4 is left before the flight (as the fidelity runs were measured)
PX4_SETTLE_S = 2.0

FIGURES = (
    "path_rms_m",
    "path_rms_estimate_m",
    "estimate_pos_rms_m",
    "estimate_yaw_rms_deg",
    "speed_ratio",
    "forward_speed_sd_m_s",
    "side_slip_rms_m_s",
    "yaw_rate_gain",
    "yaw_rate_delay_ms",
    "height_std_m",
    "jse",
)


def write_config(source: Path | None, log_dir: Path, out: Path) -> None:
    """The config with its flight-log folder replaced by ``log_dir``."""
    import yaml

    from daemon.config import SIM_CONFIG_PATH

    data = yaml.safe_load((source or SIM_CONFIG_PATH).read_text()) or {}
    data.setdefault("log", {})["dir"] = str(log_dir)
    out.write_text(yaml.safe_dump(data))


def log_figures(log_dir: Path) -> dict[str, float]:
    """Heading-frame forward-speed sd and side-slip RMS of the offboard pilot ticks."""
    from daemon.flightlog import read_flight_log
    from sim.flight_metrics import turning_figures

    logs = sorted(log_dir.glob("*.csv*"))
    if not logs:
        return {}
    _, rows = read_flight_log(logs[-1])
    rows = [r for r in rows if r["state"].startswith("OFFBOARD") and r["sp_kind"] == "pilot"]
    if not rows:
        return {}
    vel = np.array([[float(r["veh_vn_m_s"]), float(r["veh_ve_m_s"])] for r in rows])
    yaw = np.array([float(r["veh_yaw_rad"]) for r in rows])
    return {**turning_figures(vel, yaw), "telemetry_stalls": telemetry_stalls(rows)}


#: ticks (at 50 Hz: 0.3 s) of an unchanged state that count as a telemetry stall
STALL_TICKS = 15


def telemetry_stalls(rows: list[dict[str, str]]) -> int:
    """Stretches of at least ``STALL_TICKS`` ticks in which the logged state did not change.

    On an overloaded machine the SITL process itself stops for a while (its telemetry repeats)
    and then integrates the last setpoint over the whole gap: a flight with a stall measures the
    machine, not the autopilot, and the summary keeps it apart.
    """
    stalls = run = 0
    last = None
    for r in rows:
        key = (r["veh_roll_rad"], r["veh_vn_m_s"], r["veh_yaw_rad"])
        run = run + 1 if key == last else 0
        if run == STALL_TICKS:
            stalls += 1
        last = key
    return stalls


def fly(args: argparse.Namespace, external: bool, work: Path, tag: str) -> dict[str, Any]:
    """One ``teleopd sim`` run; its figures."""
    log_dir = work / f"logs-{tag}"
    cfg = work / f"{tag}.yaml"
    write_config(args.config, log_dir, cfg)
    cmd = [
        sys.executable,
        "-m",
        "daemon.cli",
        "sim",
        "--config",
        str(cfg),
        "--autopilot",
        args.autopilot,
        "--duration",
        str(args.duration),
        "--json",
        "--quiet",
    ]
    if args.raw:
        cmd.append("--raw")
    if not external and args.mock_estimate_errors != "none":
        cmd += ["--estimate-errors", args.mock_estimate_errors]
    sitl = SitlAutopilot(args.autopilot, args.instance) if external else None
    try:
        if sitl is not None:
            sitl.start().wait_ready()
            if sitl.kind == "px4":
                time.sleep(PX4_SETTLE_S)
            cmd += ["--external", sitl.client_url]
        load_before = os.getloadavg()[0]
        done = subprocess.run(
            cmd, cwd=REPO, capture_output=True, text=True, timeout=args.duration + 240.0
        )
    finally:
        if sitl is not None:
            sitl.stop()
    result: dict[str, Any] = {
        "run": tag,
        "against": "sitl" if external else "mock",
        "exit": done.returncode,
        "load_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
    }
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode != 0 or not lines:
        result["error"] = (done.stderr or done.stdout)[-600:]
        return result
    result.update(json.loads(lines[-1]))
    result.update({k: round(v, 4) for k, v in log_figures(log_dir).items()})
    if args.keep:
        for log in log_dir.glob("*.csv*"):
            dest = Path(args.keep) / f"{args.autopilot}-{tag}{''.join(log.suffixes)}"
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_bytes(log.read_bytes())
    return result


def _median(runs: list[dict[str, Any]], key: str) -> float | None:
    values = [r[key] for r in runs if isinstance(r.get(key), (int, float))]
    return statistics.median(values) if values else None


def verdict(sitl: list[dict[str, Any]], mock: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians per side and the PX4 fidelity work's targets, each with its numbers."""
    s = {k: _median(sitl, k) for k in FIGURES}
    m = {k: _median(mock, k) for k in FIGURES}

    def scaled(figures: dict[str, Any], key: str, factor: float, plus: float = 0.0) -> Any:
        return None if figures[key] is None else factor * figures[key] + plus

    def diff(key: str) -> Any:
        return None if s[key] is None or m[key] is None else s[key] - m[key]

    checks = {
        "path_rms": (s["path_rms_m"], scaled(m, "path_rms_m", 1.5, 0.02)),
        "speed_ratio": (s["speed_ratio"], (0.95, 1.05)),
        "forward_speed_sd": (s["forward_speed_sd_m_s"], scaled(m, "forward_speed_sd_m_s", 1.3)),
        "side_slip_rms": (s["side_slip_rms_m_s"], scaled(m, "side_slip_rms_m_s", 1.3)),
        "yaw_rate_gain": (diff("yaw_rate_gain"), 0.1),
        "yaw_rate_delay_ms": (diff("yaw_rate_delay_ms"), 60.0),
    }
    out: dict[str, Any] = {}
    for name, (value, bound) in checks.items():
        if value is None or bound is None:
            out[name] = {"value": None, "bound": None, "ok": False}
            continue
        if isinstance(bound, tuple):
            ok = bound[0] <= value <= bound[1]
        elif name.startswith("yaw"):
            ok = abs(value) <= bound
        else:
            ok = value <= bound
        out[name] = {"value": round(value, 4), "bound": bound, "ok": bool(ok)}
    return {"sitl_median": s, "mock_median": m, "targets": out}


def clean(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The runs that flew and whose telemetry never stalled (``telemetry_stalls``)."""
    return [r for r in runs if "error" not in r and not r.get("telemetry_stalls")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--autopilot", choices=("px4", "ardupilot"), default="px4")
    parser.add_argument("--instance", type=int, default=4, help="SITL instance number")
    parser.add_argument("--rounds", type=int, default=2, help="SITL + mock pairs")
    parser.add_argument("--duration", type=float, default=60.0, help="offboard seconds per run")
    parser.add_argument("--config", type=Path, default=None, help="default: the embedded sim")
    parser.add_argument("--keep", default=None, help="copy the flight logs into this folder")
    parser.add_argument("--raw", action="store_true", help="fly the raw stick (assistance off)")
    parser.add_argument(
        "--mock-estimate-errors",
        choices=("none", "px4_ekf2"),
        default="none",
        help="the mock's estimate: the truth, or PX4 EKF2's errors over it",
    )
    parser.add_argument(
        "--sides",
        choices=("both", "sitl", "mock"),
        default="both",
        help="fly the SITL and the mock alternately (both), or one side only",
    )
    args = parser.parse_args(argv)
    load = os.getloadavg()
    sitl: list[dict[str, Any]] = []
    mock: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="sitl-fidelity-") as tmp:
        sides = {"both": (True, False), "sitl": (True,), "mock": (False,)}[args.sides]
        for i in range(args.rounds):
            for external in sides:
                tag = f"{'sitl' if external else 'mock'}{i}"
                try:
                    r = fly(args, external, Path(tmp), tag)
                except (SitlUnavailable, SitlError) as exc:
                    print(f"sitl_fidelity: {exc}", file=sys.stderr)
                    return 1
                (sitl if external else mock).append(r)
                print(json.dumps(r), flush=True)
    result = {
        "autopilot": args.autopilot,
        "rounds": args.rounds,
        "duration_s": args.duration,
        "raw": args.raw,
        "mock_estimate_errors": args.mock_estimate_errors,
        "loadavg_before": [round(x, 2) for x in load],
        "loadavg_after": [round(x, 2) for x in os.getloadavg()],
        **verdict([r for r in sitl if "error" not in r], [r for r in mock if "error" not in r]),
        "without_stalled_runs": verdict(clean(sitl), clean(mock)),
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
