"""Trim a teleopd flight log (``teleopd sim --external`` against SITL) for the closed-loop replay.

Keeps the offboard ticks whose setpoint the pilot's action made (``sp_kind`` pilot), and of them
the columns ``sim.flight_replay.COLUMNS`` (tick time, the setpoint sent, the state it was made
from, the selected action), rounded to 1e-5; gzip CSV with a header line.

    python tests/vehicle/data/trim_flight.py <flight-log.csv.gz> <out.csv.gz>
"""

from __future__ import annotations

import csv
import gzip
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))

from daemon.flightlog import read_flight_log  # noqa: E402
from sim.flight_replay import COLUMNS  # noqa: E402


def main(source: str, out: str) -> int:
    _, rows = read_flight_log(source)
    kept = [r for r in rows if r["state"].startswith("OFFBOARD") and r["sp_kind"] == "pilot"]
    with gzip.open(out, "wt", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for r in kept:
            writer.writerow([f"{float(r[c]):.5f}" for c in COLUMNS])
    print(f"{out}: {len(kept)} ticks of {len(rows)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
