"""`teleopd run` as a real process against the mock: sd_notify READY/WATCHDOG/STOPPING, SIGTERM ->
exit 0, log complete."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from daemon.config import SIM_CONFIG_PATH
from daemon.flightlog import read_flight_log
from tests.support.mock_autopilot import running_mock

pytestmark = [pytest.mark.integration]
REPO = Path(__file__).resolve().parents[2]


@contextlib.contextmanager
def running_daemon(
    tmp_path: Path,
    own_process_group: bool = False,
    faults: dict | None = None,
    **sections: dict,
) -> Iterator[tuple[subprocess.Popen, socket.socket]]:
    """`teleopd run` on the sim config against a PX4 mock, with $NOTIFY_SOCKET bound to a socket
    of ours (yielded beside the process); ``sections`` override config sections;
    ``own_process_group`` starts it as a terminal's foreground job would be (its own group, the
    mock outside it); ``faults``: a lab fault plan, so the lab's runner of the same command
    (``lab.faultrun``) starts instead. Killed at exit."""
    sock_path = tmp_path / "notify.sock"
    server = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    server.bind(str(sock_path))
    server.settimeout(30.0)
    with running_mock("px4") as mock:
        cfg = yaml.safe_load(SIM_CONFIG_PATH.read_text())
        cfg["link"]["url"] = mock.client_url
        cfg["log"]["dir"] = str(tmp_path / "logs")
        cfg["worker"]["mode"] = "thread"
        cfg.update(sections)
        path = tmp_path / "teleopd.yaml"
        path.write_text(yaml.safe_dump(cfg))
        env = dict(os.environ, NOTIFY_SOCKET=str(sock_path), WATCHDOG_USEC="2000000")
        command = ["-m", "daemon.cli", "run"]
        if faults is not None:
            command = ["-m", "lab.faultrun", "--faults", json.dumps(faults)]
        with subprocess.Popen(
            [sys.executable, *command, "--config", str(path)],
            cwd=REPO,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=own_process_group,
        ) as proc:
            try:
                yield proc, server
            finally:
                if proc.poll() is None:
                    proc.kill()
    server.close()


def test_run_notifies_systemd_and_stops_cleanly_on_sigterm(tmp_path):
    with running_daemon(tmp_path) as (proc, server):
        messages = []
        while not any("READY=1" in m for m in messages):
            messages.append(server.recv(4096).decode())
        while sum(m == "WATCHDOG=1" for m in messages) < 3:
            messages.append(server.recv(4096).decode())
        proc.send_signal(signal.SIGTERM)
        t_signal = time.monotonic()
        code = proc.wait(timeout=10)
        elapsed = time.monotonic() - t_signal
        server.settimeout(0.5)
        try:
            while True:
                messages.append(server.recv(4096).decode())
        except TimeoutError:
            pass
        err = proc.stderr.read()
    assert code == 0, err
    assert elapsed < 2.0
    assert any(m.startswith("STATUS=") or "\nSTATUS=" in m for m in messages)
    assert "STOPPING=1" in messages
    ticks = int(err.split("stopped after ")[1].split(" ticks")[0])
    [log] = (tmp_path / "logs").glob("flight-*.csv.gz")
    _, rows = read_flight_log(log)
    assert [int(r["tick"]) for r in rows] == list(range(ticks))  # every tick up to the signal
    assert rows[-1]["state"] in ("CONNECTED", "DISCONNECTED")


def test_second_sigint_exits_130_even_while_the_event_loop_is_stuck(tmp_path):
    """The forced exit is for a daemon that does not stop: it must not depend on the event loop,
    which a blocking call (here the loop-stall fault hook, 30 s) keeps from running."""
    stall = {"loop_stall_at_tick": 25, "loop_stall_ms": 30000.0}
    with running_daemon(tmp_path, faults=stall) as (proc, server):
        watchdogs = 0
        while watchdogs < 3:  # fed every 0.1 s from healthy ticks: the loop runs
            watchdogs += server.recv(4096).decode() == "WATCHDOG=1"
        server.settimeout(1.0)
        with pytest.raises(TimeoutError):  # then the stall starts and the feeding stops
            while True:
                server.recv(4096)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.2)
        assert proc.poll() is None  # one SIGINT asks the stuck loop to stop...
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=10)  # ...the second ends it, 20 s before the stall would
        err = proc.stderr.read()
    assert code == 130, err


def test_ctrl_c_to_the_process_group_stops_the_service_without_a_worker_traceback(tmp_path):
    """A terminal's Ctrl-C sends SIGINT to the whole foreground group, the inference worker
    process included: the service stops cleanly (exit 0) and the worker prints nothing."""
    with running_daemon(tmp_path, own_process_group=True, worker={"mode": "process"}) as (
        proc,
        server,
    ):
        messages = []
        while not any("READY=1" in m for m in messages):
            messages.append(server.recv(4096).decode())
        deadline = time.monotonic() + 30.0
        while not _children(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _children(proc.pid), "no inference worker process was spawned"
        time.sleep(1.0)  # the worker is past its imports and serving
        os.killpg(proc.pid, signal.SIGINT)
        code = proc.wait(timeout=10)
        err = proc.stderr.read()
    assert code == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "stopped after " in err


def _children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (of every one of its threads)."""
    tasks = Path(f"/proc/{pid}/task")
    with contextlib.suppress(FileNotFoundError):
        return [int(c) for t in tasks.iterdir() for c in (t / "children").read_text().split()]
    return []
