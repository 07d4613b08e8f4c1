"""Suite-wide settings: SDL runs headless so pygame's real joystick path works without a screen;
under pytest-xdist, the real-time tests (MAVSDK, the mock, the daemon on the wall clock) share
one worker, so they never overlap each other while the other worker runs the rest."""

import os
from pathlib import Path

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

TESTS = Path(__file__).resolve().parent
#: Tests that fly the daemon, MAVSDK or the mock on the wall clock: their timing assertions
#: (setpoint gaps, detection times) were measured one at a time, so they stay one at a time.
#: (The soak runs on a simulated clock and asserts no timing: it runs beside them, and so do the
#: wall-clock tests marked ``load_tolerant``, whose assertions do not depend on a quiet box: the
#: real-time worker's serial share is the suite's critical path.)
REALTIME = ("integration", "faults/test_scenarios.py", "faults/test_mavlink_fuzz.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        where = Path(item.path).resolve().relative_to(TESTS).as_posix()
        if item.get_closest_marker("load_tolerant"):
            continue
        if where.startswith(REALTIME) or item.get_closest_marker("integration"):
            item.add_marker(pytest.mark.xdist_group("realtime"))


def pytest_configure(config: pytest.Config) -> None:
    """Compile the LWPR kernels (or load them from numba's cache) once per run, in the session's
    main process before the xdist workers start: the workers, and the daemons the tests spawn,
    then load them from the same cache instead of compiling them each."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    from intent.lwpr_compiled import load_kernel

    load_kernel()
