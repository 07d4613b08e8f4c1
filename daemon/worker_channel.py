"""The wire between the control loop and a worker process: length-prefixed pickles on the raw
socket of a ``multiprocessing`` pipe.

``multiprocessing.Connection`` costs the loop about 60 µs a tick on its own: ``poll()`` builds
a selector and makes a ``poll`` system call, ``recv()`` reads the header and the body in two
calls, and that every tick, answer or not. ``FramedChannel`` writes each message as one frame
(4-byte length, then the pickle) in one ``write``, and on the loop's side reads the socket
without blocking: a tick with nothing to read costs one ``read`` that fails at once, a tick
with an answer one ``read`` for the frames there are. The messages themselves stay plain
Python tuples (``daemon.worker``'s ``job_to_wire`` / ``_answer_to_wire``), so a field is added
to a message there, in one place, and crosses without any change here.

The worker keeps the blocking side (``receive_one``); the pipe's ``Connection`` objects still
own the sockets (they are what ``spawn`` hands to the child) and close them.
"""

from __future__ import annotations

import os
import pickle
import struct
from typing import Any

_LENGTH = struct.Struct("<I")
_READ_BYTES = 1 << 16


class ChannelFull(OSError):
    """The peer has not read for so long that the socket buffer is full (a stuck worker)."""


class FramedChannel:
    """Frames of pickled Python values on one end of a socket pair."""

    def __init__(self, fd: int, blocking: bool) -> None:
        self.fd = fd
        self.blocking = blocking
        os.set_blocking(fd, blocking)
        self._buffer = bytearray()

    def send(self, value: Any) -> None:
        """Write ``value`` as one frame. Non-blocking side: ``ChannelFull`` if the socket
        cannot take the whole frame now (the part written is then finished blocking-free
        by nobody, so the channel is spent: the caller replaces the worker)."""
        payload = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
        frame = _LENGTH.pack(len(payload)) + payload
        view = memoryview(frame)
        while view:
            try:
                written = os.write(self.fd, view)
            except BlockingIOError as exc:
                raise ChannelFull(f"worker channel full ({len(view)} bytes unsent)") from exc
            view = view[written:]

    def receive(self) -> list[Any]:
        """Every complete frame that has arrived, without blocking (the loop's side).
        EOFError once the peer has closed its end."""
        while True:
            try:
                data = os.read(self.fd, _READ_BYTES)
            except BlockingIOError:
                break
            if not data:
                raise EOFError("worker channel closed")
            self._buffer += data
            if len(data) < _READ_BYTES:
                break
        return self._frames()

    def receive_one(self) -> Any:
        """Block until one whole frame has arrived and return its value (the worker's side).
        EOFError once the peer has closed its end."""
        while True:
            frames = self._frames(limit=1)
            if frames:
                return frames[0]
            data = os.read(self.fd, _READ_BYTES)
            if not data:
                raise EOFError("worker channel closed")
            self._buffer += data

    def _frames(self, limit: int = -1) -> list[Any]:
        out: list[Any] = []
        buf = self._buffer
        start = 0
        while len(out) != limit and len(buf) - start >= _LENGTH.size:
            (length,) = _LENGTH.unpack_from(buf, start)
            end = start + _LENGTH.size + length
            if len(buf) < end:
                break
            out.append(pickle.loads(buf[start + _LENGTH.size : end]))
            start = end
        if start:
            del buf[:start]
        return out
