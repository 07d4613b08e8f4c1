"""Messages from the other MAVLink systems on the link (ground stations), through MAVLink-direct.

MAVSDK 4.1 gives each MAVLink system id its own ``System``, and a MAVLink-direct plugin only
hears the system it was made for: the link's plugin (on the autopilot) never sees a ground
station's MANUAL_CONTROL, which QGroundControl sends as system 255. MAVSDK makes a ``System``
for a new system id on its first HEARTBEAT (QGroundControl sends one a second, and an
autopilot that forwards a link forwards them too); messages of a system id that never sent a
heartbeat are dropped inside MAVSDK.

``OtherSystemsWatcher(mavsdk, own_system_id, message, handler)`` therefore subscribes
``message`` on every system MAVSDK discovers except the autopilot's, now and later, and hands
each to ``handler(system_id, component_id, fields, arrival_s)`` on the event loop (the sender is
judged there, by the caller: ``vehicle.manual_control.GroundStation``). ``arrival_s`` is taken
on MAVSDK's receive thread, before the hop to the loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Callable
from typing import Any

Handler = Callable[[int, int, dict | None, float], None]


def _fields(fields_json: str) -> dict | None:
    try:
        fields = json.loads(fields_json or "{}")
    except (ValueError, TypeError):
        return None
    return fields if isinstance(fields, dict) else None


class OtherSystemsWatcher:
    """Subscribes one message on every non-autopilot system MAVSDK knows of (see module doc)."""

    def __init__(
        self,
        mavsdk: Any,
        own_system_id: int,
        message: str,
        handler: Handler,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._mavsdk = mavsdk
        self._own = int(own_system_id)
        self._message = message
        self._handler = handler
        self._clock = clock
        self._plugins: dict[int, Any] = {}
        self.systems_seen: list[int] = []

    async def run(self) -> None:
        """Watch for systems until cancelled.

        MAVSDK's new-system notification is subscribed before the first look at the systems it
        already knows, and every notification triggers a new look: a ground station whose first
        heartbeat lands between the two is not missed (it was, once, against PX4 SITL).
        """
        loop = asyncio.get_running_loop()
        wake = asyncio.Event()

        async def listen() -> None:
            async for _ in self._mavsdk.on_new_system():
                wake.set()

        listener = asyncio.create_task(listen())
        await asyncio.sleep(0)  # the listener runs up to its first wait: subscribed
        try:
            while True:
                wake.clear()
                await self._subscribe_new(loop)
                await wake.wait()
        finally:
            listener.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await listener

    async def _subscribe_new(self, loop: asyncio.AbstractEventLoop) -> None:
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync

        for system in await self._mavsdk.get_systems():
            system_id = await system.get_system_id()
            if system_id == self._own or system_id in self._plugins:
                continue
            plugin = MavlinkDirectAsync(system)
            plugin._plugin.subscribe_message(self._message, self._callback(loop))
            self._plugins[system_id] = plugin
            self.systems_seen.append(system_id)

    def _callback(self, loop: asyncio.AbstractEventLoop) -> Callable[[Any, Any], None]:
        handler, clock = self._handler, self._clock

        def on_message(msg: Any, _user_data: Any = None) -> None:
            arrival_s = clock()
            args = (int(msg.system_id), int(msg.component_id), _fields(msg.fields_json), arrival_s)
            with contextlib.suppress(RuntimeError):  # the loop may have closed meanwhile
                loop.call_soon_threadsafe(handler, *args)

        return on_message

    def plugins(self) -> list[Any]:
        """The MAVLink-direct plugins made (the link destroys them with MAVSDK)."""
        return list(self._plugins.values())
