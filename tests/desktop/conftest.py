"""The desk's X server, one for the tier: without Xvfb, xdotool, ImageMagick's import or
xwininfo every desktop test skips with one line naming what is missing."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.desktop.desk import XServer, missing_tools


@pytest.fixture(scope="session")
def xserver() -> Iterator[XServer]:
    """A running Xvfb (stopped after the tier)."""
    missing = missing_tools()
    if missing:
        pytest.skip(f"no {', '.join(missing)} here (Debian: xvfb xdotool imagemagick x11-utils)")
    x = XServer()
    yield x
    x.close()
