"""A telemetry radio between the ground station and the vehicle, for the simulated ground stick.

Pure and deterministic given a seed: ``RadioChannel(model, seed).deliveries(send_s)`` says when
(if ever) a message sent at ``send_s`` arrives, in order of sending:

- ``latency_s`` one way, plus ``jitter_s`` drawn uniformly in [0, jitter_s] per message;
- loss in bursts (a two-state Gilbert-Elliott channel: in the bad state every message is lost;
  ``loss`` is the long-run fraction lost, ``burst_len`` the mean run of lost messages);
- ``duplicate``: the probability a delivered message arrives twice (a retransmission);
- ``reorder``: the probability a message is held back one more send period, so that it arrives
  after the next one (jitter larger than the period reorders too);
- ``blackout(start_s, end_s)``: every message sent in the window is lost (the fault rig's radio
  loss burst).

Presets (``RADIO_PRESETS``): ``sik``, a SiK-class 57600 baud telemetry radio as QGroundControl
uses it at its default 25 Hz joystick rate (30 ms latency, 40 ms jitter, 5 % loss in bursts of
about 2, rare duplicates and reordering), and ``wifi``, a Wi-Fi bridge (4 ms latency, 6 ms
jitter, 0.5 % loss), also at 25 Hz. ``ideal`` delivers everything at once (tests).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from spec import Spec, validate_fields

#: the allowed value of each of a radio's numbers (the error names the radio and the field)
_RANGES: dict[str, Spec] = {
    "rate_hz": Spec("float", 1.0, 200.0),
    "latency_s": Spec("float", 0.0, 5.0),
    "jitter_s": Spec("float", 0.0, 5.0),
    "loss": Spec("float", 0.0, 0.95),
    "burst_len": Spec("float", 1.0, 1000.0),
    "duplicate": Spec("float", 0.0, 1.0),
    "reorder": Spec("float", 0.0, 1.0),
}


@dataclass(frozen=True)
class RadioModel:
    """What the radio does to the ground station's messages (see the module doc)."""

    name: str
    rate_hz: float
    latency_s: float
    jitter_s: float
    loss: float
    burst_len: float = 1.0
    duplicate: float = 0.0
    reorder: float = 0.0

    def __post_init__(self) -> None:
        validate_fields(self, _RANGES, f"radio {self.name}.")

    @property
    def period_s(self) -> float:
        """The ground station's send period."""
        return 1.0 / self.rate_hz


RADIO_PRESETS: dict[str, RadioModel] = {
    "sik": RadioModel(
        "sik", 25.0, 0.030, 0.040, 0.05, burst_len=2.0, duplicate=0.002, reorder=0.005
    ),
    "wifi": RadioModel(
        "wifi", 25.0, 0.004, 0.006, 0.005, burst_len=1.5, duplicate=0.001, reorder=0.001
    ),
    "ideal": RadioModel("ideal", 25.0, 0.0, 0.0, 0.0),
}


def radio_preset(name: str, **changes: float) -> RadioModel:
    """A preset by name, with fields changed (``rate_hz=50``...); ValueError names the choices."""
    if name not in RADIO_PRESETS:
        raise ValueError(
            f"radio {name!r} is not allowed; expected one of {', '.join(sorted(RADIO_PRESETS))}"
        )
    return dataclasses.replace(RADIO_PRESETS[name], **changes) if changes else RADIO_PRESETS[name]


class RadioChannel:
    """One direction of the radio, seeded (see the module doc)."""

    def __init__(self, model: RadioModel, seed: int = 0) -> None:
        self.model = model
        self._rng = np.random.default_rng(seed)
        self._bad = False
        self._blackouts: list[tuple[float, float]] = []
        self.sent = 0
        self.lost = 0
        self.duplicated = 0
        self.reordered = 0

    def blackout(self, start_s: float, end_s: float) -> None:
        """Lose everything sent in [start_s, end_s)."""
        self._blackouts.append((float(start_s), float(end_s)))

    def _step_burst_state(self) -> bool:
        """Advance the Gilbert-Elliott state; True if this message is lost."""
        m = self.model
        if m.loss <= 0.0:
            return False
        leave_bad = 1.0 / m.burst_len
        enter_bad = min(1.0, m.loss * leave_bad / (1.0 - m.loss))
        u = self._rng.random()
        self._bad = (u >= leave_bad) if self._bad else (u < enter_bad)
        return self._bad

    def deliveries(self, send_s: float) -> list[float]:
        """Arrival times of a message sent at ``send_s`` (empty: lost; two: duplicated)."""
        m = self.model
        self.sent += 1
        burst_lost = self._step_burst_state()
        blacked_out = any(a <= send_s < b for a, b in self._blackouts)
        jitter, reorder_u, dup_u = self._rng.random(3)
        if burst_lost or blacked_out:
            self.lost += 1
            return []
        arrival = send_s + m.latency_s + jitter * m.jitter_s
        if reorder_u < m.reorder:
            arrival += m.period_s
            self.reordered += 1
        out = [arrival]
        if dup_u < m.duplicate:
            out.append(arrival + 0.001)
            self.duplicated += 1
        return out
