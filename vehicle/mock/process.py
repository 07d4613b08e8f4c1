"""MockProcess: the mock autopilot in its own process, as a real autopilot is.

No interpreter lock is shared with the link.

A thread-hosted `MockAutopilot` shares the interpreter lock with the code under test, which
adds scheduling tails of up to the interpreter's switch interval (5 ms) to what a benchmark
measures. This runs the same mock in a spawned child and forwards calls over a pipe::

    with MockProcess(MockConfig(autopilot="px4", url="udpout://127.0.0.1:14540")) as mock:
        link = VehicleLink(LinkConfig(url=mock.client_url)) ...
        mock.call("freeze", 3.0)                   # any MockAutopilot control
        mock.get("flight_mode")                    # any MockAutopilot read-out (picklable)
        mock.setpoints_received()                  # list[ReceivedSetpoint]
"""

from __future__ import annotations

import multiprocessing
from typing import Any

from vehicle.mock.config import MockConfig

_CONTROLS = frozenset(
    {
        "freeze",
        "reboot",
        "set_drop",
        "set_latency",
        "set_refuse_offboard",
        "rc_switch",
        "set_param",
        "param",
    }
)
_READOUTS = frozenset(
    {
        "flight_mode",
        "armed",
        "in_air",
        "landed_state",
        "state",
        "status_texts",
        "received_texts",
        "peer_heartbeats",
        "boot_count",
        "cpu_time_s",
        "overruns",
        "client_url",
        "running",
        "gcs_port",
        "gcs_forwarded",
    }
)


def _child_main(config: MockConfig, conn) -> None:
    """Child process: run the mock and answer requests until told to stop."""
    from vehicle.mock.runner import MockAutopilot

    mock = MockAutopilot(config)
    try:
        mock.start()
    except Exception as exc:  # report the failure to the parent instead of dying silently
        conn.send(("error", repr(exc)))
        return
    conn.send(("ok", (mock.client_url, mock.core.hover_thrust, mock.gcs_port)))
    while True:
        try:
            op, name, args = conn.recv()
        except EOFError:
            break
        try:
            if op == "stop":
                break
            if op == "call":
                result = getattr(mock, name)(*args)
            elif op == "get":
                result = getattr(mock, name)
            elif op == "record":
                result = mock.setpoints_received.snapshot()
            elif op == "clear":
                result = mock.setpoints_received.clear()
            else:
                raise ValueError(f"unknown request {op!r}")
            conn.send(("ok", result))
        except Exception as exc:
            conn.send(("error", repr(exc)))
    mock.stop()
    conn.send(("ok", repr(mock.error) if mock.error else ""))


class MockProcess:
    """A `MockAutopilot` in a spawned child process; controls and read-outs are forwarded."""

    def __init__(self, config: MockConfig) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.config = config
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_child_main, args=(config, child), daemon=True, name="mock-autopilot"
        )
        self.client_url = ""
        self.hover_thrust = 0.0
        #: with ``config.gcs_port`` set: the UDP port a ground station sends to (forwarded)
        self.gcs_port: int | None = None

    def start(self, timeout_s: float = 30.0) -> MockProcess:
        """Spawn the child and wait until its mock runs (RuntimeError with the child's reason)."""
        self._proc.start()
        if not self._conn.poll(timeout_s):
            self._proc.terminate()
            raise RuntimeError(f"mock autopilot did not start within {timeout_s:g} s")
        status, value = self._conn.recv()
        if status != "ok":
            raise RuntimeError(f"mock process failed to start: {value}")
        self.client_url, self.hover_thrust, self.gcs_port = value
        return self

    @property
    def pid(self) -> int | None:
        """The mock process's id (a benchmark's load rig may raise its priority)."""
        return self._proc.pid

    def _request(self, op: str, name: str = "", args: tuple = (), timeout_s: float = 10.0) -> Any:
        self._conn.send((op, name, args))
        if not self._conn.poll(timeout_s):
            raise RuntimeError(f"mock process did not answer {op} {name}")
        status, value = self._conn.recv()
        if status != "ok":
            raise RuntimeError(f"mock process: {op} {name} failed: {value}")
        return value

    def call(self, name: str, *args: Any) -> Any:
        """Run one of MockAutopilot's controls in the child (freeze, reboot, set_drop, ...)."""
        if name not in _CONTROLS:
            raise ValueError(f"control must be one of {sorted(_CONTROLS)}, got {name!r}")
        return self._request("call", name, args)

    def get(self, name: str) -> Any:
        """Read one of MockAutopilot's read-outs in the child (flight_mode, armed, state, ...)."""
        if name not in _READOUTS:
            raise ValueError(f"read-out must be one of {sorted(_READOUTS)}, got {name!r}")
        return self._request("get", name)

    def setpoints_received(self) -> list:
        """A snapshot of the child's setpoint record."""
        return self._request("record")

    def clear_setpoints(self) -> None:
        """Forget the setpoints received so far."""
        self._request("clear")

    def stop(self, timeout_s: float = 5.0) -> str:
        """Stop the mock and the child; returns the mock thread's error (empty if none)."""
        error = ""
        if self._proc.is_alive():
            try:
                error = self._request("stop", timeout_s=timeout_s)
            except (RuntimeError, OSError, EOFError):
                pass
            self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(timeout_s)
        return error

    def __enter__(self) -> MockProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
