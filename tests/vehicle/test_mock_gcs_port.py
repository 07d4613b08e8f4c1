"""The mock's ground-station port: what a ground station sends there reaches the companion link
whole and unchanged, and only once the companion has sent a heartbeat (as PX4 forwards)."""

from __future__ import annotations

import socket
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tests.support.mock_autopilot import running_mock


def manual_control(mav: mavlink.MAVLink, x: int) -> bytes:
    return mavlink.MAVLink_manual_control_message(1, x, 0, 500, 0, 0, 0, 0).pack(mav)


def received_manual_controls(sock: socket.socket, seconds: float, until_any: bool = False) -> list:
    """MANUAL_CONTROLs arriving within ``seconds`` (or up to the first ones, ``until_any``)."""
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    out, end = [], time.monotonic() + seconds
    while time.monotonic() < end and not (until_any and out):
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        out += [m for m in parser.parse_buffer(data) or () if m.get_type() == "MANUAL_CONTROL"]
    return out


def test_forwarded_to_the_companion_only_after_its_heartbeat_and_unchanged():
    with (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as companion,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as gcs,
    ):
        _forwarded_after_heartbeat(companion, gcs)


def _forwarded_after_heartbeat(companion: socket.socket, gcs: socket.socket) -> None:
    companion.bind(("127.0.0.1", 0))
    companion.settimeout(0.05)
    port = companion.getsockname()[1]
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    with running_mock("px4", url=f"udpout://127.0.0.1:{port}", gcs_port=0) as mock:
        assert mock.gcs_port and mock.gcs_forwarded == 0
        for _ in range(5):
            gcs.sendto(manual_control(mav, 111), ("127.0.0.1", mock.gcs_port))
        assert received_manual_controls(companion, 0.3) == []  # nobody introduced itself yet
        me = mavlink.MAVLink(None, srcSystem=1, srcComponent=191)
        companion.sendto(
            mavlink.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(me),
            ("127.0.0.1", mock.local_port),
        )
        end = time.monotonic() + 10.0  # the mock has heard the companion (no timing asserted)
        while not mock.peer_heartbeats and time.monotonic() < end:
            time.sleep(0.01)
        gcs.sendto(manual_control(mav, 222), ("127.0.0.1", mock.gcs_port))
        got = received_manual_controls(companion, 10.0, until_any=True)
        assert [(m.get_srcSystem(), m.get_srcComponent(), m.x) for m in got] == [(255, 190, 222)]
        # the mock's thread counts the datagram after sending it: wait for the count (no timing
        # asserted), it arrived before the count could be read
        end = time.monotonic() + 5.0
        while mock.gcs_forwarded < 1 and time.monotonic() < end:
            time.sleep(0.01)
        assert mock.gcs_forwarded == 1
