"""The sd_notify protocol spoken directly over $NOTIFY_SOCKET (READY=1, WATCHDOG=1, STATUS=,
STOPPING=1).

Outside systemd (no socket given) every call is a silent no-op, so the daemon runs
unchanged on a laptop. The socket path is passed in by the caller (the CLI reads the
environment once); abstract sockets (leading ``@``) are supported. ``watchdog_usec``
comes from $WATCHDOG_USEC when systemd sets ``WatchdogSec``.
"""

from __future__ import annotations

import socket
import threading


class SdNotifier:
    """Sends notifications to systemd; thread-safe, never blocks, never raises on a send failure."""

    def __init__(self, socket_path: str | None, watchdog_usec: int | None = None) -> None:
        self.address: str | bytes | None = None
        self.watchdog_usec = watchdog_usec
        self.sent: list[str] = []
        self._lock = threading.Lock()
        self._sock: socket.socket | None = None
        if socket_path:
            self.address = (
                b"\0" + socket_path[1:].encode() if socket_path.startswith("@") else socket_path
            )
            # non-blocking: a notify socket that is not drained must never block the control loop
            self._sock = socket.socket(
                socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC | socket.SOCK_NONBLOCK
            )

    @classmethod
    def from_environ(cls, environ: dict[str, str]) -> SdNotifier:
        """Build from an environment mapping ($NOTIFY_SOCKET, $WATCHDOG_USEC)."""
        usec = environ.get("WATCHDOG_USEC", "")
        return cls(environ.get("NOTIFY_SOCKET") or None, int(usec) if usec.isdigit() else None)

    @property
    def enabled(self) -> bool:
        """Whether a notify socket is configured."""
        return self._sock is not None

    def notify(self, *fields: str) -> bool:
        """Send ``KEY=VALUE`` lines in one datagram; returns whether it was sent."""
        if self._sock is None:
            return False
        message = "\n".join(fields)
        with self._lock:
            try:
                self._sock.sendto(message.encode(), self.address)
            except OSError:
                return False
            if len(self.sent) < 1000:
                self.sent.append(message)
        return True

    def ready(self, status: str = "") -> bool:
        """READY=1 (and a status line)."""
        return self.notify("READY=1", *([f"STATUS={status}"] if status else []))

    def watchdog(self) -> bool:
        """WATCHDOG=1: the service is healthy (sent only from healthy ticks)."""
        return self.notify("WATCHDOG=1")

    def status(self, text: str) -> bool:
        """STATUS=... free-form status line."""
        return self.notify(f"STATUS={text}")

    def stopping(self) -> bool:
        """STOPPING=1 at the start of shutdown."""
        return self.notify("STOPPING=1")

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
