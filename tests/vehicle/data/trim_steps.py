"""Trim a step-response capture of ``shared/data/*-sitl/`` to what the replay test reads.

Keeps, for each offboard segment (``offboard started`` .. ``offboard stopped``), the ``cmd``
lines and the ``att``, ``pv`` and ``rate`` telemetry, as one gzip CSV with the columns
``t_s,src,seg,phase,a,b,c,d,e,f``:

- ``cmd``: a..d = roll, pitch, yaw rate (deg/s, FRD body), thrust (autopilot's meaning);
- ``att``: a..c = roll, pitch, yaw (deg);
- ``pv``: a..f = north, east, down (m), vn, ve, vd (m/s);
- ``rate``: a..c = p, q, r (rad/s); the duplicate callback of each sample is dropped.

Values are rounded to what the sensors resolve (1e-4). Usage:
``python tests/vehicle/data/trim_steps.py <capture.jsonl.gz> <out.csv.gz>``.
"""

from __future__ import annotations

import csv
import gzip
import json
import sys

FIELDS = {
    "cmd": ("roll_rate_dps", "pitch_rate_dps", "yaw_rate_dps", "thrust"),
    "att": ("roll_deg", "pitch_deg", "yaw_deg"),
    "pv": ("n_m", "e_m", "d_m", "vn_m_s", "ve_m_s", "vd_m_s"),
    "rate": ("p_rad_s", "q_rad_s", "r_rad_s"),
}


def trim(src_path: str, out_path: str) -> int:
    """Write the trimmed CSV; returns the number of rows written."""
    rows = [json.loads(line) for line in gzip.open(src_path, "rt")]
    seg = None
    last_rate: tuple[float, ...] | None = None
    out: list[list[object]] = []
    for r in rows:
        if r["kind"] == "event" and r["what"] == "offboard started":
            seg = r["seg"]
            continue
        if r["kind"] == "event" and r["what"] == "offboard stopped":
            seg = None
            continue
        if seg is None:
            continue
        src = "cmd" if r["kind"] == "cmd" else r.get("src")
        if src not in FIELDS:
            continue
        if src == "cmd" and r["seg"] != seg:
            continue
        values = tuple(float(r[k]) for k in FIELDS[src])
        if src == "rate":
            if values == last_rate:
                continue
            last_rate = values
        phase = r.get("phase", "") if src == "cmd" else ""
        out.append([f"{r['t']:.5f}", src, seg, phase, *(f"{v:.4f}" for v in values)])
    with gzip.open(out_path, "wt", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["t_s", "src", "seg", "phase", "a", "b", "c", "d", "e", "f"])
        writer.writerows(out)
    return len(out)


if __name__ == "__main__":
    print(trim(sys.argv[1], sys.argv[2]))
