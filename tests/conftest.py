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
#: (The soak runs on a simulated clock and asserts no timing: it runs beside them.)
REALTIME = ("integration", "faults/test_scenarios.py", "faults/test_mavlink_fuzz.py")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        where = Path(item.path).resolve().relative_to(TESTS).as_posix()
        if where.startswith(REALTIME) or item.get_closest_marker("integration"):
            item.add_marker(pytest.mark.xdist_group("realtime"))
