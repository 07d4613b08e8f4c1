"""A simulated ground station: a pilot's stick sent as MANUAL_CONTROL over UDP through a radio.

What QGroundControl does with a joystick, for ``teleopd sim --stick mavlink`` and the tests: it
samples the hand (``hand(now_s) -> ((speed, yaw, climb), buttons)``) at the control rate,
sends the latest sample as MANUAL_CONTROL at the radio's ``rate_hz`` (QGC's joystick rate,
25 Hz by default) to the autopilot's ground-station link (``GroundLink``: UDP, or TCP for
ArduCopter SITL's serial 0), each message delayed, lost,
duplicated or reordered by ``sim.radio.RadioChannel``, and a HEARTBEAT (MAV_TYPE_GCS) once a
second through the same radio (MAVSDK on the companion hears a system only after its first
heartbeat). Axes in QGC's conventions (``vehicle.manual_control.qgc_axes``), from system
``system_id`` / component ``component_id`` (255 / 190 by default, as QGC), addressed to
``vehicle_system_id``.

``sends`` records (send time, (x, y, z, r, buttons)) of every MANUAL_CONTROL for the
stick-to-setpoint benchmark; ``channel`` holds the radio's counters and ``blackout``.

Hands: ``PilotHand(simulated, cfg)`` (the simulated pilot of ``lab.simpilot``, whose
button presses become the configured bits held for the configured hold time) and
``UsbHand(cfg)`` (a real stick on this computer, sent as QGC would: calibrated, unshaped).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from daemon.config import JoystickConfig
from sim.radio import RadioChannel, RadioModel
from vehicle.manual_control import qgc_axes

log = logging.getLogger("teleopd")
Hand = Callable[[float], tuple[tuple[float, float, float], int]]
HEARTBEAT_PERIOD_S = 1.0
BUTTON_MARGIN_S = 0.3  # a pilot holds a button a little longer than needed


def parse_ground_url(url: str | int) -> tuple[str, str, tuple[str, int]]:
    """(url, scheme, (host, port)) of ``udp://HOST:PORT``, ``tcp://HOST:PORT`` or a bare port
    (UDP on 127.0.0.1); ValueError naming the URL and the allowed forms otherwise."""
    text = f"udp://127.0.0.1:{url}" if isinstance(url, int) else str(url)
    scheme, _, rest = text.partition("://")
    host, _, port = rest.rpartition(":")
    if scheme not in ("udp", "tcp") or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(
            f"ground-station URL {text!r} is not allowed; expected udp://HOST:PORT or "
            f"tcp://HOST:PORT"
        )
    return text, scheme, (host, int(port))


class GroundLink:
    """Where the simulated ground station's datagrams go: ``udp://host:port`` (PX4's ground-station
    port, the mock's) or ``tcp://host:port`` (ArduCopter SITL's serial 0, which waits for a
    client before it boots: open this before the companion connects). A bare port is UDP on
    127.0.0.1. Whatever a TCP peer sends back is read and dropped, so its buffer never fills."""

    def __init__(self, url: str | int, connect_timeout_s: float = 30.0) -> None:
        self.url, self.scheme, self.address = parse_ground_url(url)
        if self.scheme == "udp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.setblocking(False)
        else:
            self.sock = socket.create_connection(self.address, timeout=connect_timeout_s)
            self.sock.setblocking(False)

    def send(self, packet: bytes) -> bool:
        """Put one message on the link; False if it could not go (UDP: nobody there yet)."""
        try:
            if self.scheme == "udp":
                self.sock.sendto(packet, self.address)
            else:
                self._drain()
                self.sock.send(packet)
        except OSError:
            return False
        return True

    def _drain(self) -> None:
        while True:
            try:
                if not self.sock.recv(65536):
                    return
            except (BlockingIOError, InterruptedError):
                return

    def close(self) -> None:
        """Release the socket."""
        self.sock.close()


class SimulatedGroundStation:
    """Sends ``hand``'s stick as MANUAL_CONTROL through ``radio`` to ``link`` (a ``GroundLink``,
    its URL, or a UDP port on 127.0.0.1; module doc)."""

    def __init__(
        self,
        link: GroundLink | str | int,
        vehicle_system_id: int,
        radio: RadioModel,
        hand: Hand,
        *,
        hand_rate_hz: float = 50.0,
        seed: int = 0,
        system_id: int = 255,
        component_id: int = 190,
        z_range: str = "zero_to_1000",
    ) -> None:
        self.link = link if isinstance(link, GroundLink) else GroundLink(link)
        self.vehicle_system_id = int(vehicle_system_id)
        self.radio = radio
        self.hand = hand
        self.hand_period_s = 1.0 / hand_rate_hz
        self.channel = RadioChannel(radio, seed)
        self.z_range = z_range
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.sends: list[tuple[float, tuple[int, int, int, int, int]]] = []
        self.hand_errors = 0
        self.datagrams = 0
        #: fault seam: (x, y, z, r, buttons) -> what is put on the wire instead
        self.corrupt: Callable[[tuple[int, ...]], tuple[int, ...]] | None = None

    def _transmit(self, packet: bytes, send_s: float) -> None:
        loop = asyncio.get_running_loop()
        offset = loop.time() - time.monotonic()
        for arrival_s in self.channel.deliveries(send_s):
            loop.call_at(arrival_s + offset, self._sendto, packet)

    def _sendto(self, packet: bytes) -> None:
        if self.link.send(packet):
            self.datagrams += 1

    def manual_control(self, stick: tuple[float, float, float], buttons: int) -> bytes:
        """One MANUAL_CONTROL as QGroundControl packs it (buttons2 for buttons 16-31)."""
        x, y, z, r = qgc_axes(*stick, z_range=self.z_range)
        values = (x, y, z, r, int(buttons))
        if self.corrupt is not None:
            values = tuple(self.corrupt(values))
        x, y, z, r, buttons = values
        self._last_values = (x, y, z, r, buttons)
        msg = mavlink.MAVLink_manual_control_message(
            self.vehicle_system_id, x, y, z, r, buttons & 0xFFFF, (buttons >> 16) & 0xFFFF, 0
        )
        return msg.pack(self._mav)

    def heartbeat(self) -> bytes:
        """A ground station's HEARTBEAT."""
        msg = mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
        )
        return msg.pack(self._mav)

    def start_thread(self) -> None:
        """Run in a thread of its own (its own event loop), as a ground station is its own
        computer: a stall of the daemon's loop must not silence the radio too."""
        started = threading.Event()

        def main() -> None:
            loop = asyncio.new_event_loop()
            self._thread_loop = loop
            self._thread_task = loop.create_task(self.run())
            started.set()
            with contextlib.suppress(asyncio.CancelledError):
                loop.run_until_complete(self._thread_task)
            loop.close()

        self._thread = threading.Thread(target=main, name="simulated-ground-station", daemon=True)
        self._thread.start()
        started.wait(5.0)

    def stop_thread(self) -> None:
        """End ``start_thread``'s thread."""
        thread = getattr(self, "_thread", None)
        if thread is None:
            return
        with contextlib.suppress(RuntimeError):
            self._thread_loop.call_soon_threadsafe(self._thread_task.cancel)
        thread.join(5.0)

    async def run(self) -> None:
        """Sample the hand at its rate, send at the radio's, until cancelled."""
        now = time.monotonic()
        next_hand, next_send, next_heartbeat = now, now, now
        stick, buttons = (0.0, 0.0, 0.0), 0
        try:
            while True:
                now = time.monotonic()
                if now >= next_heartbeat:
                    self._transmit(self.heartbeat(), now)
                    next_heartbeat += HEARTBEAT_PERIOD_S
                if now >= next_hand:
                    try:
                        stick, buttons = self.hand(now)
                    except Exception as exc:  # a ground station keeps sending: the last stick
                        self.hand_errors += 1
                        if self.hand_errors <= 3:
                            log.warning("simulated ground station: hand failed: %r", exc)
                    next_hand += self.hand_period_s
                    if next_hand < now:
                        next_hand = now + self.hand_period_s
                if now >= next_send:
                    packet = self.manual_control(stick, buttons)
                    self.sends.append((now, self._last_values))
                    self._transmit(packet, now)
                    next_send += self.radio.period_s
                    if next_send < now:
                        next_send = now + self.radio.period_s
                await asyncio.sleep(max(0.0, min(next_hand, next_send) - time.monotonic()))
        finally:
            self.link.close()


class PilotHand:
    """The simulated pilot's hand on a ground-station stick: its stick, and its button presses as
    the configured bits held for the hold time (plus a margin)."""

    def __init__(self, simulated: Any, cfg: JoystickConfig) -> None:
        self.simulated = simulated
        self.cfg = cfg
        self._held_until: dict[int, float] = {}

    def __call__(self, now_s: float) -> tuple[tuple[float, float, float], int]:
        """(stick, buttons) at ``now_s``."""
        sample = self.simulated.poll(now_s)
        for event in sample.events:
            bit, hold = {
                "engage": (self.cfg.engage_button, self.cfg.engage_hold_s),
                "assist_toggle": (self.cfg.assist_button, 0.0),
                "arm": (self.cfg.arm_button, self.cfg.arm_hold_s),
            }.get(event, (-1, 0.0))
            if bit >= 0:
                self._held_until[bit] = now_s + hold + BUTTON_MARGIN_S
        buttons = 0
        for bit, until in list(self._held_until.items()):
            if now_s < until:
                buttons |= 1 << bit
            else:
                del self._held_until[bit]
        return sample.stick, buttons


class UsbHand:
    """A real stick on this computer sent as a ground station would: calibrated and inverted as
    configured, no deadzone or expo (the daemon's reader applies those), buttons as bits."""

    def __init__(self, cfg: JoystickConfig, centre_tolerance: float = 0.05) -> None:
        from daemon.joystick import JoystickReader

        unshaped = {
            name: dataclasses.replace(getattr(cfg, name), deadzone=0.0, expo=0.0)
            for name in ("speed", "yaw", "climb")
        }
        self.reader = JoystickReader(
            dataclasses.replace(cfg, source="usb", **unshaped), centre_tolerance
        )

    @property
    def connected(self) -> bool:
        """Whether the stick is plugged in."""
        return self.reader.connected

    def __call__(self, now_s: float) -> tuple[tuple[float, float, float], int]:
        """(stick, buttons) now; an unplugged stick sends centred, no buttons."""
        sample = self.reader.poll(now_s)
        if not sample.connected:
            return (0.0, 0.0, 0.0), 0
        return sample.stick, self.reader.pressed_buttons()
