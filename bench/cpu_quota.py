"""A CPU quota for the benchmark's daemon: a cgroup of its own, as a companion computer's
systemd unit gives it (``CPUQuota=``), for `teleopd bench daemon --cpu-quota F`.

``CpuQuota(fraction)`` makes a child cgroup with ``fraction`` of one core per 10 ms period (the
unit's ``CPUQuotaPeriodSec``: throttled, the daemon waits at most the rest of 10 ms)
and moves the calling process (the control process with all its threads) into it; the
inference worker, spawned later, inherits it. The mock autopilot is started before and stays
outside (a real autopilot is its own computer). Either cgroup interface:

- v2 (``/sys/fs/cgroup`` or its ``unified`` mount) with the ``cpu`` controller enabled for
  children: ``cpu.max`` = "quota period";
- v1 (``/sys/fs/cgroup/cpu``): ``cpu.cfs_quota_us`` and ``cpu.cfs_period_us``, and where the
  kernel groups real-time time too, ``cpu.rt_runtime_us`` at the same share of its period (a
  ``--realtime-priority`` loop is refused in a group without one). cgroup v2 does not limit
  real-time threads at all (the kernel's cgroup-v2 documentation): there a SCHED_FIFO
  daemon is bounded only by the kernel's global real-time throttling.

``close()`` moves the process back and removes the group. Without either (not root, no cpu
controller), ``QuotaUnavailable`` says why in one line. ``throttling()`` reads the group's
``cpu.stat``: how often and how long the kernel held the group back.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

PERIOD_US = 10_000  # as systemd/teleopd.service's CPUQuotaPeriodSec=10ms
_V2_ROOTS = (Path("/sys/fs/cgroup"), Path("/sys/fs/cgroup/unified"))
_V1_CPU = Path("/sys/fs/cgroup/cpu")


class QuotaUnavailable(RuntimeError):
    """No cgroup CPU controller this process may use: the reason, in one line."""


def _own_v2_dir(root: Path) -> Path:
    """This process's cgroup v2 directory under ``root``."""
    for line in Path("/proc/self/cgroup").read_text().splitlines():
        hierarchy, _, rest = line.partition(":")
        controllers, _, path = rest.partition(":")
        if hierarchy == "0" and controllers == "":
            return root / path.lstrip("/")
    return root


def _v2_parent() -> Path | None:
    """A cgroup v2 directory whose children may get a ``cpu.max`` (cpu delegated to them)."""
    for root in _V2_ROOTS:
        here = _own_v2_dir(root)
        subtree = here / "cgroup.subtree_control"
        if subtree.exists() and "cpu" in subtree.read_text().split():
            return here
    return None


def _v1_parent() -> Path | None:
    if (_V1_CPU / "cpu.cfs_quota_us").exists():
        return _V1_CPU
    return None


def unavailable_reason() -> str | None:
    """Why no quota can be set here (in one line), or None: checked by making and removing an
    empty group, before anything flies."""
    probe = CpuQuota(0.5)
    try:
        probe.enter(move=False)
    except QuotaUnavailable as exc:
        return str(exc)
    finally:
        probe.close()
    return None


class CpuQuota:
    """This process in a cgroup with ``fraction`` of one core (0.01..64)."""

    def __init__(self, fraction: float) -> None:
        if not (isinstance(fraction, (int, float)) and 0.01 <= fraction <= 64):
            raise ValueError(
                f"--cpu-quota {fraction!r} is not allowed: expected a fraction of one core "
                "in [0.01, 64]"
            )
        self.fraction = float(fraction)
        self.quota_us = int(round(self.fraction * PERIOD_US))
        self.group: Path | None = None
        self.interface = ""
        self._home: Path | None = None
        self.rt_runtime_us: int | None = None  # v1: the group's real-time budget per period

    def enter(self, move: bool = True) -> CpuQuota:
        """Create the group, set the quota, move this process in (unless ``move`` is False).
        QuotaUnavailable if any of it cannot be done."""
        name = f"teleopd-bench-{os.getpid()}"
        v2 = _v2_parent()
        v1 = None if v2 is not None else _v1_parent()
        if v2 is None and v1 is None:
            raise QuotaUnavailable(
                "no cgroup CPU controller: neither cgroup v2 with the cpu controller delegated "
                f"(cgroup.subtree_control) nor the v1 cpu hierarchy at {_V1_CPU}"
            )
        parent = v2 if v2 is not None else v1
        assert parent is not None
        group = parent / name
        try:
            group.mkdir()
        except OSError as exc:
            raise QuotaUnavailable(f"cannot create the cgroup {group}: {exc.strerror}") from exc
        self.group = group
        try:
            if v2 is not None:
                self.interface = "cgroup2 cpu.max"
                (group / "cpu.max").write_text(f"{self.quota_us} {PERIOD_US}\n")
            else:
                self.interface = "cgroup1 cpu.cfs_quota_us"
                (group / "cpu.cfs_period_us").write_text(f"{PERIOD_US}\n")
                (group / "cpu.cfs_quota_us").write_text(f"{self.quota_us}\n")
                self._allow_realtime_v1(parent, group)
            self._home = parent
            if move:
                (group / "cgroup.procs").write_text(f"{os.getpid()}\n")
        except OSError as exc:
            self.close()
            raise QuotaUnavailable(f"cannot set a CPU quota in {group}: {exc.strerror}") from exc
        return self

    def _allow_realtime_v1(self, parent: Path, group: Path) -> None:
        """v1 with real-time group scheduling: the group's SCHED_FIFO threads get the same
        share of the real-time period (``cpu.rt_runtime_us``; 0 would refuse a real-time loop
        in the group), at most what the parent has."""
        runtime, period = group / "cpu.rt_runtime_us", parent / "cpu.rt_period_us"
        if not runtime.exists() or not period.exists():
            return
        rt_period_us = int(period.read_text())
        parent_us = int((parent / "cpu.rt_runtime_us").read_text())
        wanted = int(self.fraction * rt_period_us)
        self.rt_runtime_us = min(wanted, parent_us) if parent_us >= 0 else wanted
        runtime.write_text(f"{self.rt_runtime_us}\n")

    def throttling(self) -> dict[str, float]:
        """The group's ``cpu.stat`` so far: periods, throttled periods, throttled seconds."""
        if self.group is None:
            return {}
        stat: dict[str, int] = {}
        with contextlib.suppress(OSError):
            for line in (self.group / "cpu.stat").read_text().splitlines():
                key, _, value = line.partition(" ")
                with contextlib.suppress(ValueError):
                    stat[key] = int(value)
        throttled_s = (
            stat["throttled_usec"] * 1e-6
            if "throttled_usec" in stat
            else stat.get("throttled_time", 0) * 1e-9
        )
        return {
            "periods": stat.get("nr_periods", 0),
            "throttled_periods": stat.get("nr_throttled", 0),
            "throttled_s": round(throttled_s, 4),
        }

    def report(self) -> dict:
        """What the flight ran under, for the JSON."""
        return {
            "fraction": self.fraction,
            "quota_us": self.quota_us,
            "period_us": PERIOD_US,
            "interface": self.interface,
            "rt_runtime_us": self.rt_runtime_us,
            "group": str(self.group) if self.group else None,
            **self.throttling(),
        }

    def close(self) -> None:
        """Move every process of the group back and remove the group."""
        group, self.group = self.group, None
        if group is None:
            return
        home = self._home or group.parent
        with contextlib.suppress(OSError):
            for pid in (group / "cgroup.procs").read_text().split():
                with contextlib.suppress(OSError):
                    (home / "cgroup.procs").write_text(f"{pid}\n")
        with contextlib.suppress(OSError):
            group.rmdir()
