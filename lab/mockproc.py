"""The mock autopilot in its own (spawned) process, for `teleopd sim` and `bench daemon`.

In-process, the mock's 250 Hz physics thread would share the daemon's GIL and show up as
tick jitter that a real autopilot would never cause. ``MockProcess(autopilot)`` starts
``vehicle.mock.MockAutopilot`` in a child process on a free loopback endpoint, offers its
MAVSDK ``client_url`` (with ``gcs=True`` also a ground-station UDP port, ``gcs_port``, whose
messages it forwards to the companion link; ``estimate_errors``: the mock's estimate, ``none``
or ``px4_ekf2``, ``vehicle.estimate``), a ``setpoints()`` snapshot of what it received
(with receive times on the system-wide monotonic clock) and ``stop()``.
"""

from __future__ import annotations

import multiprocessing as mp
import socket
from typing import Any

STARTUP_TIMEOUT_S = 30.0


def _url(autopilot: str) -> str:
    if autopilot == "px4":
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            return f"udpout://127.0.0.1:{s.getsockname()[1]}"
    return "tcpin://127.0.0.1:0"


def _serve(
    conn: Any, autopilot: str, url: str, gcs: bool = False, estimate_errors: str = "none"
) -> None:
    """Child process: run the mock and answer "snapshot" / "stop" requests."""
    from vehicle.mock import MockAutopilot, MockConfig

    config = MockConfig(
        autopilot=autopilot,
        url=url,
        ekf_ready_s=0.5,
        gcs_port=0 if gcs else None,
        estimate_errors=estimate_errors,
    )
    mock = MockAutopilot(config).start()
    conn.send(("ready", mock.client_url, mock.gcs_port))
    try:
        while True:
            try:
                request = conn.recv()
            except (EOFError, OSError):
                return
            if request == "snapshot":
                conn.send(mock.setpoints_received.snapshot())
            elif request == "stop":
                return
    finally:
        mock.stop()


class MockProcess:
    """A running mock autopilot in a child process."""

    def __init__(
        self, autopilot: str = "px4", gcs: bool = False, estimate_errors: str = "none"
    ) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_serve,
            args=(child, autopilot, _url(autopilot), gcs, estimate_errors),
            name="teleopd-mock",
            daemon=True,
        )
        self._proc.start()
        child.close()
        if not self._conn.poll(STARTUP_TIMEOUT_S):
            self.stop()
            raise RuntimeError(f"mock autopilot did not start within {STARTUP_TIMEOUT_S:g} s")
        #: with ``gcs``: the UDP port a ground station sends to (the mock forwards it)
        _, self.client_url, self.gcs_port = self._conn.recv()

    @property
    def pid(self) -> int | None:
        """The mock process's id (the load rig may raise its priority)."""
        return self._proc.pid

    def setpoints(self) -> list:
        """Every setpoint the mock received so far (``vehicle.mock.record.ReceivedSetpoint``)."""
        self._conn.send("snapshot")
        return self._conn.recv()

    def stop(self) -> None:
        """Stop the mock process."""
        try:
            self._conn.send("stop")
        except (OSError, ValueError):
            pass
        self._proc.join(timeout=3.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout=1.0)
        self._conn.close()
