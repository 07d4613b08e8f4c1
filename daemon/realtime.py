"""Real-time priority for the control loop: ask the kernel once, and say plainly when it refuses.

``control.realtime_priority`` > 0 asks for SCHED_FIFO at that priority for the calling
thread (the control loop; threads and processes it starts afterwards inherit it) and, once
granted, one step below it for the threads the process already runs (``raise_other_threads``):
MAVSDK's own threads, started at connect, put the loop's setpoints on the wire, and left at
SCHED_OTHER they made a real-time loop wait for normal-priority load (the 2026-12-12 timing
row: ticks on time, setpoints up to 0.5 s late; README). The
kernel refuses an unprivileged process unless RLIMIT_RTPRIO allows the priority (systemd:
``LimitRTPRIO=``) or it holds CAP_SYS_NICE; a container or cgroup without a real-time budget
refuses even root. A refusal is not an error: the daemon flies on under SCHED_OTHER, but
its timing under load is then the scheduler's (README, timing table), so the caller logs
``RealtimeResult.warning`` once and reports ``summary`` in STATUS and the flight log.
"""

from __future__ import annotations

import os
import resource
import threading
from dataclasses import dataclass

CAP_SYS_NICE = 23


@dataclass(frozen=True)
class RealtimeResult:
    """What the kernel granted for ``requested`` (0 = not asked)."""

    requested: int
    granted: bool
    reason: str = ""  # why it was refused, in words
    rtprio_limit: int = -1  # RLIMIT_RTPRIO soft limit at the time (-1 unlimited)

    @property
    def refused(self) -> bool:
        """Asked for and not granted."""
        return self.requested > 0 and not self.granted

    @property
    def summary(self) -> str:
        """One token for STATUS and the flight log: off, SCHED_FIFO N, or refused (why)."""
        if self.requested <= 0:
            return "off"
        if self.granted:
            return f"SCHED_FIFO {self.requested}"
        return f"refused ({self.reason})"

    @property
    def warning(self) -> str:
        """The one warning to log when refused: what happened and how to fix it."""
        return (
            f"control.realtime_priority={self.requested}: the kernel refused SCHED_FIFO "
            f"({self.reason}); the control loop runs SCHED_OTHER and its timing under load is "
            "not protected. Fix: run it under the systemd unit (systemd/teleopd.service sets "
            f"LimitRTPRIO=20), or raise the limit (`prlimit --rtprio={self.requested} teleopd ...` "
            "or `@teleopd - rtprio 20` in /etc/security/limits.conf), or grant CAP_SYS_NICE "
            "(`setcap cap_sys_nice+ep` on the interpreter); in a container also give it a "
            "real-time budget (e.g. `docker run --cap-add SYS_NICE --ulimit rtprio=20`). "
            "Set control.realtime_priority: 0 to fly without it and silence this warning."
        )


def _has_cap_sys_nice() -> bool:
    """Whether CAP_SYS_NICE is in this process's effective set (Linux /proc)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("CapEff:"):
                    return bool(int(line.split()[1], 16) >> CAP_SYS_NICE & 1)
    except OSError:
        pass
    return os.geteuid() == 0


def _rtprio_limit() -> int:
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    return -1 if soft == resource.RLIM_INFINITY else int(soft)


def refusal_reason(priority: int, rtprio_limit: int, has_cap_sys_nice: bool, error: str) -> str:
    """Why SCHED_FIFO ``priority`` was refused, from what the process holds."""
    if has_cap_sys_nice:
        return f"{error}, although CAP_SYS_NICE is held: no real-time budget in this cgroup?"
    if 0 <= rtprio_limit < priority:
        return f"no CAP_SYS_NICE and RLIMIT_RTPRIO (LimitRTPRIO) is {rtprio_limit} < {priority}"
    return f"{error}, no CAP_SYS_NICE"


def request_realtime(priority: int) -> RealtimeResult:
    """Ask for SCHED_FIFO ``priority`` for the calling thread (0: leave the scheduler alone)."""
    if priority <= 0:
        return RealtimeResult(requested=0, granted=False)
    limit = _rtprio_limit()
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except AttributeError:
        return RealtimeResult(priority, False, "no SCHED_FIFO on this platform", limit)
    except OSError as exc:
        error = os.strerror(exc.errno) if exc.errno else str(exc)
        reason = refusal_reason(priority, limit, _has_cap_sys_nice(), error)
        return RealtimeResult(priority, False, reason, limit)
    return RealtimeResult(priority, True, "", limit)


#: how far below the loop's SCHED_FIFO priority the inference worker's process runs: under
#: MAVSDK's threads (one below the loop) as well
WORKER_STEPS_BELOW_LOOP = 2


def below_the_loop(steps: int = WORKER_STEPS_BELOW_LOOP) -> int:
    """For a process spawned from the real-time loop (the inference worker): every thread at
    SCHED_FIFO ``steps`` below the priority it inherited (at least 1); returns how many threads
    it changed (none when it inherited SCHED_OTHER; Linux /proc; 0 elsewhere).

    The worker is spawned from a thread of the loop and inherits the loop's priority, and so do
    the threads its imports start (numpy's BLAS pool). Kept there, its jobs and a cold cache's
    minute-long compile would compete with the loop itself; at SCHED_OTHER, normal-priority
    load would starve it and the loop would fly raw. ``steps`` below, it still beats ordinary
    load but gives way to the loop and to MAVSDK's threads, which carry the setpoints out.
    """
    try:
        if os.sched_getscheduler(0) != os.SCHED_FIFO:
            return 0
        target = max(1, os.sched_getparam(0).sched_priority - steps)
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except (AttributeError, OSError):
        return 0
    changed = 0
    for tid in tids:
        try:
            if (
                os.sched_getscheduler(tid) == os.SCHED_FIFO
                and os.sched_getparam(tid).sched_priority == target
            ):
                continue
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(target))
            changed += 1
        except OSError:  # the thread ended meanwhile, or the kernel refused
            continue
    return changed


def raise_other_threads(priority: int) -> int:
    """SCHED_FIFO ``priority`` - 1 (at least 1) for every other thread of this process that is
    still SCHED_OTHER; returns how many were raised (Linux /proc; 0 elsewhere)."""
    me = threading.get_native_id()
    raised = 0
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return 0
    param = os.sched_param(max(1, priority - 1))
    for tid in tids:
        if tid == me:
            continue
        try:
            if os.sched_getscheduler(tid) != os.SCHED_OTHER:
                continue
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            raised += 1
        except OSError:  # the thread ended meanwhile, or the kernel refused
            continue
    return raised
