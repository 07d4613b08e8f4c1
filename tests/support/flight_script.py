"""What a scripted pilot does beside a real flight in the integration tests: wait for a
condition of the running service, and press a button on the SDL virtual joystick."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from tests.support.virtual_joystick import VirtualJoystick


async def until(
    pred: Callable[[], object], timeout_s: float = 30.0, what: str = "condition"
) -> None:
    """Poll ``pred`` every 10 ms; fail the test if it is not true within ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while not pred():
        assert time.monotonic() < end, f"{what} not reached in {timeout_s} s"
        await asyncio.sleep(0.01)


async def hold(stick: VirtualJoystick, button: int, seconds: float = 0.65) -> None:
    """Hold ``button`` down for ``seconds`` (the daemon's long press), then let go."""
    stick.set_button(button, True)
    await asyncio.sleep(seconds)
    stick.set_button(button, False)
