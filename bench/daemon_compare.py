"""`teleopd bench daemon --compare STEPS`: what each step of issue 24 bought, the earlier path
("old", ``--legacy STEPS``) and the present one ("new") flown alternately in one process, the
order swapped every round (the machine's speed drifts within minutes; alternating spreads the
drift over both sides). Medians of each side, the per-part CPU split (``--profile``) of each,
and every flight, with the load average after it.
"""

from __future__ import annotations

import sys

from bench.daemon_flight import LEGACY_STEPS, FlightOptions, _bench


def parse_steps(flag: str, text: str) -> frozenset[str]:
    """The steps named in ``text`` (comma-separated, 'all', or empty); ValueError naming the
    flag and the allowed names for anything else."""
    names = {n.strip() for n in text.split(",") if n.strip()}
    if names == {"all"}:
        return frozenset(LEGACY_STEPS)
    unknown = names - set(LEGACY_STEPS)
    if unknown:
        raise ValueError(
            f"{flag}: {', '.join(sorted(unknown))} is not allowed; expected 'all' or names "
            "among " + ", ".join(LEGACY_STEPS)
        )
    return frozenset(names)


_COMPARED = (
    "cpu_fraction",
    "cpu_fraction_control",
    "cpu_fraction_worker",
    "deadline_miss_fraction",
)


def compare_steps(
    cfg, duration_s: float, options: FlightOptions, steps: frozenset[str], rounds: int
) -> dict:
    """Alternate flights with the ``steps`` legacy ("old") and without ("new"), ``rounds`` each,
    the order swapped every round; both sides' flights, medians and per-part medians."""
    import asyncio
    import dataclasses
    import os

    import numpy as np

    flights: dict[str, list[dict]] = {"old": [], "new": []}
    for r in range(rounds):
        order = ("old", "new") if r % 2 == 0 else ("new", "old")
        for side in order:
            legacy = options.legacy | steps if side == "old" else options.legacy - steps
            flight = asyncio.run(
                _bench(cfg, duration_s, dataclasses.replace(options, legacy=legacy))
            )
            flight["loadavg_1min_after"] = round(os.getloadavg()[0], 2)
            flights[side].append(flight)
            print(
                f"bench daemon --compare: round {r + 1}/{rounds} {side}: "
                f"cpu {flight['cpu_fraction']:.4f} (control {flight['cpu_fraction_control']:.4f}"
                f", worker {flight['cpu_fraction_worker']:.4f}), load {os.getloadavg()[0]:.1f}",
                file=sys.stderr,
            )

    def median(side: str, get) -> float:
        return round(float(np.median([get(f) for f in flights[side]])), 5)

    summary = {}
    for side in ("old", "new"):
        parts = flights[side][0]["profile"]["parts_cpu_fraction"]
        summary[side] = {
            **{k: median(side, lambda f, k=k: f[k]) for k in _COMPARED},
            "stick_to_setpoint_p99_ms": median(side, lambda f: f["stick_to_setpoint_ms"]["p99"]),
            "parts_cpu_fraction": {
                p: median(side, lambda f, p=p: f["profile"]["parts_cpu_fraction"][p]) for p in parts
            },
        }
    saved = {k: round(summary["old"][k] - summary["new"][k], 5) for k in _COMPARED[:3]}
    return {
        "compare": sorted(steps),
        "rounds": rounds,
        "median": summary,
        "saved_cpu_fraction": saved,
        "flights": flights,
    }
