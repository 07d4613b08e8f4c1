"""``teleopd bench daemon --wire-tap``: when each setpoint left the daemon, seen on the wire.

``stick_to_setpoint_ms`` ends when the mock *reads* the setpoint, so on a loaded box it
includes the mock process waiting for a CPU. The wire tap splits it: a separate process at
SCHED_FIFO 20 with an AF_PACKET socket on the loopback interface (root or CAP_NET_RAW)
records the arrival time of every SET_ATTITUDE_TARGET the daemon's port sends, so
``stick_to_wire_ms`` (tick start -> on the wire: the daemon and MAVSDK) and
``wire_to_mock_ms`` (on the wire -> the mock read it: the receiver's scheduling) can be
reported apart. The tap ends by itself after ``max_s``, dies with the bench
(PR_SET_PDEATHSIG) and prints ``[[t_mono_s, roll, pitch, yaw, thrust], ...]`` on SIGTERM.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from typing import Any

from bench.load import _normal_priority_child

TAP_CODE = r"""
import json, os, signal, socket, struct, sys, time
from pymavlink.dialects.v20 import common as mavlink
end = time.monotonic() + float(sys.argv[1])
src_port = int(sys.argv[2])
with __import__("contextlib").suppress(OSError):
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
ETH_P_IP = 0x0800
s = socket.socket(socket.AF_PACKET, socket.SOCK_DGRAM, socket.htons(ETH_P_IP))
s.bind(("lo", 0))
s.settimeout(0.2)
stop = []
signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
parser = mavlink.MAVLink(None)
parser.robust_parsing = True
seen = []
print("ready", flush=True)
while time.monotonic() < end and not stop:
    try:
        pkt, addr = s.recvfrom(65535)
    except (socket.timeout, InterruptedError):
        continue
    t = time.monotonic()
    if addr[2] == socket.PACKET_OUTGOING or len(pkt) < 28 or pkt[9] != 17:
        continue
    ihl = (pkt[0] & 15) * 4
    sport = struct.unpack_from("!H", pkt, ihl)[0]
    if sport != src_port:
        continue
    for m in parser.parse_buffer(pkt[ihl + 8:]) or ():
        if m.get_type() == "SET_ATTITUDE_TARGET":
            seen.append([t, m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate, m.thrust])
print(json.dumps(seen), flush=True)
"""


class WireTap:
    """The tap process for the setpoints sent from UDP port ``src_port``; see the module doc."""

    def __init__(self, src_port: int, max_s: float) -> None:
        self.src_port = int(src_port)
        self.max_s = float(max_s)
        self.error: str | None = None
        self.sends: list[list[float]] = []
        self._proc: subprocess.Popen | None = None

    def start(self) -> WireTap:
        """Start the tap and wait until it listens (``error`` says why if it cannot)."""
        self._proc = subprocess.Popen(
            [sys.executable, "-c", TAP_CODE, f"{self.max_s:g}", str(self.src_port)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=_normal_priority_child,
        )
        first = self._proc.stdout.readline().strip() if self._proc.stdout else ""
        if first != "ready":
            self._proc.wait(timeout=5.0)
            err = self._proc.stderr.read() if self._proc.stderr else ""
            self.error = (err.strip().splitlines() or ["wire tap did not start"])[-1]
            self._proc = None
        return self

    def stop(self) -> None:
        """Stop the tap and collect what it saw."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        proc.terminate()
        try:
            out, _ = proc.communicate(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        with contextlib.suppress(ValueError, IndexError):
            self.sends = json.loads(out.strip().splitlines()[-1])

    def split_latency(self, sent: list, received: list, key: Any) -> dict[str, list[float]]:
        """For each daemon setpoint (tick start, values): ms to the wire, and wire -> mock read."""
        by_key: dict[tuple, list[float]] = {}
        for t, *values in self.sends:
            by_key.setdefault(key(values), []).append(t)
        recv_by_key: dict[tuple, list[float]] = {}
        for r in received:
            values = (r.roll_rate_rad_s, r.pitch_rate_rad_s, r.yaw_rate_rad_s, r.thrust)
            recv_by_key.setdefault(key(values), []).append(r.recv_time_s)
        to_wire, wire_to_mock = [], []
        for t_s, values in sent:
            k = key(values)
            wire = next((t for t in by_key.get(k, ()) if t >= t_s - 1e-4), None)
            if wire is None or wire - t_s > 1.0:
                continue
            to_wire.append((wire - t_s) * 1e3)
            read = next((t for t in recv_by_key.get(k, ()) if t >= wire - 1e-4), None)
            if read is not None and read - wire < 1.0:
                wire_to_mock.append((read - wire) * 1e3)
        return {"stick_to_wire_ms": to_wire, "wire_to_mock_ms": wire_to_mock}
