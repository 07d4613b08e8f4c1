"""FaultPlan: the faults the lab injects into a running service, handed to it as an object.

A field config cannot name a fault: `teleopd run` and `teleopd check-config` refuse a
``faults:`` section. The lab's runners (``lab.faultrig.Rig``, ``lab.faultrun``, the fault
scenarios of ``bench.faults``) build a plan and give it to the service, which has two seams and
knows nothing of what is behind them:

- ``Service(..., faults=plan)`` calls ``plan.on_tick(tick)`` at the start of every tick (the
  loop stall: a blocking call inside the event loop);
- ``InferenceWorker(..., faults=plan)`` hands the plan to each worker backend, which calls
  ``plan.before_prepare(tick, in_process)`` before the engine's ``observe_and_prepare`` (a
  delay per tick window, an injected exception, a hard exit of the worker process), and asks
  ``plan.armed_after(tick)`` for the plan a replacement worker gets (a crash or exit whose tick
  was reached has fired, once).

A plan crosses into the worker process by pickling, so it is a plain frozen dataclass. Every
field is off by default; ``FaultPlan.from_mapping`` checks a mapping against ``FAULT_KEYS``
(the same ``daemon.config.Key`` table and messages as a config section).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from daemon.config import ConfigError
from spec import Spec, SpecError, bad_value, unknown_key

FAULT_KEYS: dict[str, Spec] = {
    "worker_delay_ms": Spec(
        "float",
        0.0,
        60000.0,
        default=0.0,
        doc="the worker sleeps this long per prepare in the delay window",
    ),
    "worker_delay_from_tick": Spec(
        "int", 0, 10**9, default=0, doc="first tick of the delay window"
    ),
    "worker_delay_ticks": Spec(
        "int", 0, 10**9, default=0, doc="length of the delay window in ticks (0 = off)"
    ),
    "worker_crash_at_tick": Spec(
        "int", -1, 10**9, default=-1, doc="the worker raises at this tick (-1 = never)"
    ),
    "worker_exit_at_tick": Spec(
        "int",
        -1,
        10**9,
        default=-1,
        doc="the worker process dies hard (os._exit) at this tick (-1 = never)",
    ),
    "loop_stall_at_tick": Spec(
        "int", -1, 10**9, default=-1, doc="the event loop blocks at this tick (-1 = never)"
    ),
    "loop_stall_ms": Spec(
        "float", 0.0, 60000.0, default=0.0, doc="how long the injected loop stall blocks"
    ),
}


def _checked(path: str, spec: Spec, value: Any) -> Any:
    """``spec.check`` with the config loader's error type (the one error format)."""
    try:
        return spec.check(path, value)
    except SpecError as exc:
        raise ConfigError(str(exc)) from None


@dataclass(frozen=True)
class FaultPlan:
    """Fault-injection seams for the lab's fault suite (all off by default)."""

    worker_delay_ms: float = 0.0
    worker_delay_from_tick: int = 0
    worker_delay_ticks: int = 0
    worker_crash_at_tick: int = -1
    worker_exit_at_tick: int = -1
    loop_stall_at_tick: int = -1
    loop_stall_ms: float = 0.0

    def __post_init__(self) -> None:
        for name, spec in FAULT_KEYS.items():
            _checked(f"faults.{name}", spec, getattr(self, name))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, path: str = "faults") -> FaultPlan:
        """A plan from a mapping of ``FAULT_KEYS`` (absent keys off); ConfigError names the key."""
        data = data or {}
        if not isinstance(data, Mapping):
            raise bad_value(path, data, "a mapping", ConfigError)
        unknown = sorted(str(k) for k in data if k not in FAULT_KEYS)
        if unknown:
            raise unknown_key(f"{path}.{unknown[0]}", FAULT_KEYS, ConfigError)
        return cls(**{k: _checked(f"{path}.{k}", FAULT_KEYS[k], v) for k, v in data.items()})

    def worker_delay_s(self, tick: int) -> float:
        """Injected worker delay for ``tick`` in seconds (0 outside the window)."""
        start = self.worker_delay_from_tick
        if self.worker_delay_ticks > 0 and start <= tick < start + self.worker_delay_ticks:
            return self.worker_delay_ms / 1000.0
        return 0.0

    # ------------------------------------------------------------ the service's seams
    def on_tick(self, tick: int) -> None:
        """The loop stall: block the event loop at ``loop_stall_at_tick``."""
        if tick == self.loop_stall_at_tick and self.loop_stall_ms > 0:
            time.sleep(self.loop_stall_ms / 1000.0)

    def before_prepare(self, tick: int, in_process: bool) -> None:
        """Inside the worker, before the engine: the delay window, then the hard exit (a worker
        process only) and the crash, each at the first job at or after its tick (a busy worker
        skips ticks)."""
        delay_s = self.worker_delay_s(tick)
        if delay_s > 0:
            time.sleep(delay_s)
        if 0 <= self.worker_exit_at_tick <= tick and in_process:
            os._exit(17)
        if 0 <= self.worker_crash_at_tick <= tick:
            raise RuntimeError(f"injected worker crash at tick {tick}")

    def armed_after(self, reached_tick: int) -> FaultPlan:
        """The plan for a replacement worker: a crash or exit whose tick was reached has fired."""
        plan = self
        if 0 <= plan.worker_crash_at_tick <= reached_tick:
            plan = dataclasses.replace(plan, worker_crash_at_tick=-1)
        if 0 <= plan.worker_exit_at_tick <= reached_tick:
            plan = dataclasses.replace(plan, worker_exit_at_tick=-1)
        return plan
