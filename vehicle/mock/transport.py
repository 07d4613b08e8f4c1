"""Byte transports for the mock autopilot:
UDP (out or in) and a TCP server, behind one small interface.

`parse_url` reads ``udpout://host:port``, ``udpin://host:port``, ``tcpin://host:port``
(the ``scheme:host:port`` spelling of pymavlink is accepted too). `open_endpoint`
returns an endpoint with ``sockets()`` (for select), ``read()`` (received chunks),
``write(data)``, ``peer`` and ``close()``; nothing here knows about MAVLink.
"""

from __future__ import annotations

import errno
import socket
from dataclasses import dataclass

SCHEMES = ("udpout", "udpin", "tcpin")


@dataclass(frozen=True)
class Url:
    """A parsed endpoint address."""

    scheme: str
    host: str
    port: int


def parse_url(url: str) -> Url:
    """Parse a mock endpoint URL; ValueError names the allowed schemes."""
    text = url.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, sep, rest = text.partition(":")
    if scheme not in SCHEMES or not sep:
        raise ValueError(
            f"url must start with one of {SCHEMES} (e.g. udpout://127.0.0.1:14540), got {url!r}"
        )
    host, sep, port_text = rest.rpartition(":")
    if not sep or not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise ValueError(f"url needs host:port with port 0..65535, got {url!r}")
    return Url(scheme, host or "0.0.0.0", int(port_text))


class UdpEndpoint:
    """UDP: `udpout` sends to a fixed peer from an ephemeral port;
    `udpin` listens and answers the last sender.
    """

    def __init__(self, url: Url) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        if url.scheme == "udpout":
            self._sock.bind(
                ("127.0.0.1" if url.host in ("127.0.0.1", "localhost") else "0.0.0.0", 0)
            )
            self.peer: tuple[str, int] | None = (url.host, url.port)
        else:
            self._sock.bind((url.host, url.port))
            self.peer = None
        self._sock.setblocking(False)
        self.local_port: int = self._sock.getsockname()[1]

    def sockets(self) -> list[socket.socket]:
        """Sockets to wait on."""
        return [self._sock]

    def read(self) -> list[bytes]:
        """Every datagram waiting now (non-blocking)."""
        chunks: list[bytes] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return chunks
            except ConnectionRefusedError:
                # ICMP port unreachable from an earlier send: the client is not up yet.
                continue
            if self.peer is None or self.peer != addr:
                self.peer = addr
            chunks.append(data)

    def write(self, data: bytes) -> None:
        """Send one datagram to the peer;
        silently dropped if there is no peer yet (as on a real radio).
        """
        if self.peer is None:
            return
        try:
            self._sock.sendto(data, self.peer)
        except OSError as exc:  # no listener yet, buffer full: UDP loses it
            if exc.errno not in (
                errno.ECONNREFUSED,
                errno.EAGAIN,
                errno.ENOBUFS,
                errno.EWOULDBLOCK,
            ):
                raise

    def close(self) -> None:
        """Release the socket."""
        self._sock.close()


class TcpServerEndpoint:
    """TCP server (as ArduCopter SITL on 5760):
    one client at a time, a newer client replaces the old.
    """

    def __init__(self, url: Url) -> None:
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind((url.host, url.port))
        self._listener.listen(2)
        self._listener.setblocking(False)
        self.local_port: int = self._listener.getsockname()[1]
        self._client: socket.socket | None = None
        self.peer: tuple[str, int] | None = None

    def sockets(self) -> list[socket.socket]:
        """Sockets to wait on."""
        return [self._listener] + ([self._client] if self._client is not None else [])

    def _accept(self) -> None:
        while True:
            try:
                client, addr = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            self._drop_client()
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client.setblocking(False)
            self._client, self.peer = client, addr

    def _drop_client(self) -> None:
        if self._client is not None:
            self._client.close()
        self._client, self.peer = None, None

    def read(self) -> list[bytes]:
        """Accept a waiting client, then return the bytes it sent (non-blocking)."""
        self._accept()
        chunks: list[bytes] = []
        while self._client is not None:
            try:
                data = self._client.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self._drop_client()
                break
            if not data:
                self._drop_client()
                break
            chunks.append(data)
        return chunks

    def write(self, data: bytes) -> None:
        """Send to the client;
        a stalled or gone client is dropped rather than blocking the simulation.
        """
        if self._client is None:
            return
        try:
            sent = self._client.send(data)
            if sent < len(data):
                self._client.setblocking(True)
                self._client.settimeout(0.2)
                try:
                    self._client.sendall(data[sent:])
                finally:
                    self._client.setblocking(False)
        except OSError:
            self._drop_client()

    def close(self) -> None:
        """Close the client and the listener."""
        self._drop_client()
        self._listener.close()


def open_endpoint(url: str) -> UdpEndpoint | TcpServerEndpoint:
    """Open the endpoint a URL describes."""
    parsed = parse_url(url)
    if parsed.scheme == "tcpin":
        return TcpServerEndpoint(parsed)
    return UdpEndpoint(parsed)
