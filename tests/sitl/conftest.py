"""The real-autopilot tier: PX4 and ArduCopter SITL from ``../shared/sitl`` (``bench.sitl``).

Run it with ``make test-sitl`` (``pytest -m sitl tests/sitl``); ``make test`` leaves it out.
Each xdist worker flies its own SITL instances: instance = ``$TELEOPD_SITL_INSTANCE_BASE``
(default 0, so developers sharing a machine can move off each other's ports) + the worker's
index. The tests of one autopilot share one xdist group, so one worker boots PX4 while the
other boots ArduCopter (whose EKF needs ~40 s to take GPS), and each autopilot is booted once
per session and flown by every test of its group (ArduCopter; after each test it is landed and
disarmed again or, if it will not, restarted) or booted afresh for each (PX4, ~5 s), so every
test starts from the ground.

No folder (a clone elsewhere) or ``start-sitl`` exit status 3 (not an x86_64 Linux): skip, with
the reason. The folder is there but an autopilot does not start or answer: the test fails.
"""

from __future__ import annotations

import asyncio
import os
import time
from collections.abc import Iterator

import pytest

from bench.sitl import KINDS, SitlAutopilot, SitlError, SitlUnavailable, find_sitl_dir

INSTANCE_BASE_ENV = "TELEOPD_SITL_INSTANCE_BASE"
#: autopilots booted afresh for every test: PX4 boots in ~5 s, and a flight that went wrong
#: (a vehicle on its side after a bad landing is never "armable" again) cannot spill over
FRESH_PER_TEST = frozenset({"px4"})
#: how long a landing (or the disarm after it) may take before the autopilot is restarted
LAND_TIMEOUT_S = 40.0


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """One xdist group per autopilot (its boot is paid once, by one worker)."""
    for item in items:
        if item.get_closest_marker("sitl") is None:
            continue
        callspec = getattr(item, "callspec", None)
        kind = callspec.params.get("kind") if callspec is not None else None
        if kind in KINDS:
            item.add_marker(pytest.mark.xdist_group(f"sitl-{kind}"))


def instance_number(environ: dict[str, str] | None = None) -> int:
    """This worker's SITL instance: the base from the environment plus the xdist worker index."""
    env = os.environ if environ is None else environ
    raw = env.get(INSTANCE_BASE_ENV, "0")
    try:
        base = int(raw)
    except ValueError:
        base = -1
    if base < 0:
        raise pytest.UsageError(
            f"${INSTANCE_BASE_ENV}={raw!r} is not allowed; expected an integer >= 0"
        )
    worker = env.get("PYTEST_XDIST_WORKER", "gw0")
    return base + int(worker.removeprefix("gw") or 0)


class AutopilotPool:
    """The SITL autopilots of this worker, started on first use and stopped at the session's end."""

    def __init__(self) -> None:
        self.instance = instance_number()
        self.running: dict[str, SitlAutopilot] = {}
        self.unavailable: str | None = None

    def get(self, kind: str) -> SitlAutopilot:
        """The running autopilot of ``kind`` (started and heard from first); skips if none can run
        here, fails if one should run and does not."""
        if self.unavailable is not None:
            pytest.skip(self.unavailable)
        ap = self.running.get(kind)
        if ap is not None and ap.running:
            ap.wait_heartbeat()
            return ap
        try:
            ap = SitlAutopilot(kind, self.instance, find_sitl_dir()).start()
        except SitlUnavailable as exc:
            self.unavailable = str(exc)
            pytest.skip(self.unavailable)
        self.running[kind] = ap
        ap.wait_heartbeat()  # SitlError (a failure) if it does not answer
        return ap

    def prestart(self, kind: str) -> None:
        """Start the autopilot of ``kind`` now, without waiting for it (``get`` then does)."""
        if self.unavailable is None and kind not in self.running:
            try:
                self.running[kind] = SitlAutopilot(kind, self.instance, find_sitl_dir()).start()
            except (SitlUnavailable, SitlError):
                pass  # the next get says why

    def restart(self, kind: str) -> None:
        """Stop the autopilot of ``kind``; the next ``get`` boots a fresh one."""
        ap = self.running.pop(kind, None)
        if ap is not None:
            ap.stop()

    def stop_all(self) -> None:
        for kind in list(self.running):
            self.restart(kind)


@pytest.fixture(scope="session")
def sitl_pool() -> Iterator[AutopilotPool]:
    pool = AutopilotPool()
    try:
        yield pool
    finally:
        pool.stop_all()


@pytest.fixture(params=KINDS)
def kind(request: pytest.FixtureRequest) -> str:
    """The autopilot flavour under test: each test flies both."""
    return request.param


@pytest.fixture
def autopilot(sitl_pool: AutopilotPool, kind: str) -> Iterator[SitlAutopilot]:
    """A running SITL autopilot on the ground, fresh from its boot (PX4, ~5 s) or landed and
    disarmed after the test before (ArduCopter, whose boot takes ~40 s to GPS)."""
    ap = sitl_pool.get(kind)
    yield ap
    if kind in FRESH_PER_TEST or not ap.running or not land_and_disarm(ap):
        sitl_pool.restart(kind)
        if kind in FRESH_PER_TEST:
            sitl_pool.prestart(kind)  # it boots while the next test is set up


def land_and_disarm(ap: SitlAutopilot) -> bool:
    """Whether the autopilot is (or, commanded to land through a link of its own, becomes)
    disarmed within LAND_TIMEOUT_S."""
    if wait_disarmed(ap, 2.0):
        return True
    try:
        asyncio.run(_land(ap))
    except Exception:
        return False
    return wait_disarmed(ap, LAND_TIMEOUT_S)


async def _land(ap: SitlAutopilot) -> None:
    from vehicle.link import LinkConfig, VehicleLink

    async with VehicleLink(LinkConfig(url=ap.client_url, connect_timeout_s=10.0)) as link:
        await link.land()
        await link.wait_for(lambda t: not t.armed, LAND_TIMEOUT_S, "disarmed after landing")


def wait_disarmed(ap: SitlAutopilot, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if not ap.armed:
            return True
        time.sleep(0.1)
    return not ap.armed
