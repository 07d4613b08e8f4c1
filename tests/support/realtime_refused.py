"""Child process of tests/daemon/test_realtime.py: fly the real Service with
``control.realtime_priority: 10`` where the kernel refuses it, print what happened as JSON.

Run it only through ``run_without_realtime`` (below), which takes the privilege away first:
RLIMIT_RTPRIO 0 and, for root, CAP_SYS_NICE out of the bounding set, so the exec'd child
holds neither (the kernel's own refusal, nothing mocked).
"""

from __future__ import annotations

import asyncio
import ctypes
import json
import logging
import os
import resource
import subprocess
import sys
from pathlib import Path

PR_CAPBSET_DROP = 24
CAP_SYS_NICE = 23
REPO = Path(__file__).resolve().parents[2]


def _drop_realtime_privilege() -> None:
    """preexec_fn: no real-time rlimit, and no CAP_SYS_NICE after the exec."""
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_CAPBSET_DROP, CAP_SYS_NICE, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP, CAP_SYS_NICE)")


def run_without_realtime(timeout_s: float = 120.0) -> dict:
    """Run this module as a child without the real-time privilege; its JSON result."""
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", PYTHONPATH=str(REPO))
    proc = subprocess.run(
        [sys.executable, "-m", "tests.support.realtime_refused"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        preexec_fn=_drop_realtime_privilege,
    )
    if proc.returncode != 0:
        raise AssertionError(f"child failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


class _Warnings(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


async def _fly() -> dict:
    from bench.faults import _NotifySink
    from daemon.flightlog import read_flight_log_notes
    from daemon.sdnotify import SdNotifier
    from lab.faultrig import Rig

    warnings = _Warnings()
    logging.getLogger("teleopd").addHandler(warnings)
    logging.getLogger("teleopd").setLevel(logging.WARNING)
    sink = _NotifySink()
    notifier = SdNotifier(sink.path)
    try:
        async with Rig({"control": {"realtime_priority": 10}}, notifier=notifier) as rig:
            ticks_engaged = rig.service.stats.ticks
            await asyncio.sleep(1.0)
            states = sorted({r["state"] for r in rig.rows[-40:]})
            rig.service.flightlog.flush()
            await asyncio.sleep(0.3)
            notes = read_flight_log_notes(rig.service.flightlog.paths[0])
            return {
                "realtime": rig.service.realtime.summary,
                "refused": rig.service.realtime.refused,
                "scheduler": os.sched_getscheduler(0),
                "warnings": [m for m in warnings.messages if "realtime_priority" in m],
                "status": [m for _, m in sink.messages if "STATUS=" in m],
                "log_notes": notes,
                "states_last_40_ticks": states,
                "ticks_after_engage": rig.service.stats.ticks - ticks_engaged,
                "stats_realtime": rig.service.stats.realtime,
            }
    finally:
        notifier.close()
        sink.close()


if __name__ == "__main__":
    logging.basicConfig(level=logging.ERROR)
    print(json.dumps(asyncio.run(_fly())))
