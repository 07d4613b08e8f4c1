"""A participant's trial order: randomised from the study seed, counterbalanced across
participants.

``balanced_latin_square(n)`` is the Williams design: every condition appears once in every
position, and (for even n; odd n uses the square and its mirror, 2n rows) every condition
follows every other equally often. The study seed maps the conditions onto the square's symbols
(the same for every participant, so the balance holds across them), and the participant index
picks the row. ``trial_plan(...)`` lays out practice trials (cycling through the participant's
order) then the counted trials, interleaved in rounds (round r: Latin row index + r) or blocked.

Trial i of every condition gets the same seed (pilot and engine), so the report compares
conditions pair by pair (``sim.stats``). Pure and deterministic.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

PRACTICE = "practice"
COUNTED = "trial"


@dataclass(frozen=True)
class PlannedTrial:
    """One trial of the plan: its number (1-based, practice included), kind, condition, the
    repetition of that condition (0-based, counted trials only) and its seed."""

    number: int
    kind: str
    condition: str
    repetition: int
    seed: int

    def as_dict(self) -> dict[str, Any]:
        """Plain data for order.json."""
        return asdict(self)


def balanced_latin_square(n: int) -> list[list[int]]:
    """Rows of a balanced (Williams) Latin square over symbols 0..n-1."""
    if n < 1:
        raise ValueError(f"a Latin square needs n >= 1 symbols, got {n}")
    first = [0]
    low, high = 1, n - 1
    for k in range(1, n):
        if k % 2 == 1:
            first.append(low)
            low += 1
        else:
            first.append(high)
            high -= 1
    rows = [[(s + r) % n for s in first] for r in range(n)]
    if n % 2 == 1 and n > 1:
        rows += [list(reversed(row)) for row in rows]
    return rows


def condition_rows(
    conditions: tuple[str, ...], seed: int, counterbalance: str, participant_index: int, rounds: int
) -> list[list[str]]:
    """The condition order of each round for one participant."""
    rng = np.random.default_rng(seed)
    symbols = [conditions[i] for i in rng.permutation(len(conditions))]
    if counterbalance == "latin":
        square = balanced_latin_square(len(conditions))
        return [
            [symbols[s] for s in square[(participant_index + r) % len(square)]]
            for r in range(rounds)
        ]
    if counterbalance == "shuffle":
        own = np.random.default_rng([seed, participant_index])
        return [[symbols[i] for i in own.permutation(len(symbols))] for _ in range(rounds)]
    raise ValueError(
        f"order.counterbalance={counterbalance!r} is not allowed: expected latin or shuffle"
    )


def trial_plan(study: Any, participant_index: int) -> list[PlannedTrial]:
    """Every trial of one participant, in flying order."""
    if participant_index < 0:
        raise ValueError(f"participant index {participant_index} is not allowed: expected >= 0")
    rounds = study.per_condition if study.blocking == "interleaved" else 1
    rows = condition_rows(
        study.conditions, study.seed, study.counterbalance, participant_index, rounds
    )
    plan: list[PlannedTrial] = []
    for k in range(study.practice):
        name = rows[0][k % len(rows[0])]
        plan.append(PlannedTrial(len(plan) + 1, PRACTICE, name, -1, study.seed + 100_000 + k))
    if study.blocking == "interleaved":
        sequence = [(name, r) for r, row in enumerate(rows) for name in row]
    else:
        sequence = [(name, r) for name in rows[0] for r in range(study.per_condition)]
    for name, repetition in sequence:
        plan.append(PlannedTrial(len(plan) + 1, COUNTED, name, repetition, study.seed + repetition))
    return plan
