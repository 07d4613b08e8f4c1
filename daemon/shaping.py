"""Pure stick shaping: calibration, inversion, PX4 deadzone rescale and PX4 expo, per axis.

Order per axis: calibrate (centre and range to [-1, 1]) -> invert -> deadzone -> expo ->
clamp. A non-finite input reads as centred (0) and is reported, so nothing non-finite
ever leaves this module. Calibration files are JSON written by `teleopd joysticks
--calibrate`:
``{"name": ..., "guid": ..., "axes": {"<index>": {"min": .., "centre": .., "max": ..}}}``
in SDL's normalised units [-1, 1].
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path


def deadzone(x: float, dz: float) -> float:
    """PX4's deadzone: 0 inside ``dz``, then rescaled linearly so that +-1 still maps to +-1."""
    if abs(x) <= dz:
        return 0.0
    return math.copysign((abs(x) - dz) / (1.0 - dz), x)


def expo(x: float, e: float) -> float:
    """PX4's expo ``(1-e) x + e x^3`` on a value clamped to [-1, 1]."""
    x = min(1.0, max(-1.0, x))
    return (1.0 - e) * x + e * x * x * x


@dataclass(frozen=True)
class AxisCalibration:
    """Measured extremes and centre of one raw axis, in SDL's normalised units."""

    min: float = -1.0
    centre: float = 0.0
    max: float = 1.0

    def apply(self, raw: float) -> float:
        """Map the raw reading to [-1, 1] with the centre at 0 (each side scaled separately)."""
        span = (self.max - self.centre) if raw >= self.centre else (self.centre - self.min)
        if span <= 1e-6:
            return 0.0
        return min(1.0, max(-1.0, (raw - self.centre) / span))


IDENTITY = AxisCalibration()


@dataclass(frozen=True)
class AxisShaping:
    """Everything needed to turn one raw axis reading into stick units."""

    calibration: AxisCalibration = IDENTITY
    invert: bool = False
    deadzone: float = 0.0
    expo: float = 0.0

    def apply(self, raw: float) -> tuple[float, bool]:
        """Shape one raw value; returns (value in [-1, 1], whether the input was non-finite)."""
        if not math.isfinite(raw):
            return 0.0, True
        x = self.calibration.apply(raw)
        if self.invert:
            x = -x
        return expo(deadzone(x, self.deadzone), self.expo), False


def load_calibration(path: str | Path) -> dict[int, AxisCalibration]:
    """Read a calibration file; raises ValueError naming the file and the bad entry."""
    try:
        data = json.loads(Path(path).read_text())
        axes = data["axes"]
        out = {}
        for key, entry in axes.items():
            cal = AxisCalibration(float(entry["min"]), float(entry["centre"]), float(entry["max"]))
            if not (
                all(math.isfinite(v) for v in (cal.min, cal.centre, cal.max))
                and cal.min < cal.centre < cal.max
            ):
                raise ValueError(f"axis {key}: need finite min < centre < max, got {entry}")
            out[int(key)] = cal
        return out
    except (OSError, KeyError, TypeError, AttributeError, json.JSONDecodeError, ValueError) as exc:
        raise ValueError(f"calibration file {path}: {exc}") from None


def save_calibration(
    path: str | Path, name: str, guid: str, axes: dict[int, AxisCalibration]
) -> None:
    """Write a calibration file in the format ``load_calibration`` reads."""
    data = {
        "name": name,
        "guid": guid,
        "axes": {
            str(i): {"min": c.min, "centre": c.centre, "max": c.max}
            for i, c in sorted(axes.items())
        },
    }
    Path(path).write_text(json.dumps(data, indent=2) + "\n")
