"""`teleopd joysticks`: listing and calibration against an SDL virtual joystick."""

from __future__ import annotations

import json
import threading
import time

import pytest

from daemon.cli import main
from daemon.commands.joysticks import calibrate
from daemon.config import build_section
from daemon.joystick import JoystickReader
from tests.support.virtual_joystick import VirtualJoystick


def test_list_shows_the_virtual_stick(capsys):
    with VirtualJoystick(naxes=4, nbuttons=6, name="listed stick"):
        assert main(["joysticks", "--json"]) == 0
        sticks = json.loads(capsys.readouterr().out)
    [stick] = [s for s in sticks if s["name"] == "listed stick"]
    assert stick["axes"] == 4 and stick["buttons"] == 6 and len(stick["guid"]) == 32


def test_calibrate_writes_a_file_the_reader_uses(tmp_path):
    out = tmp_path / "cal.json"
    with VirtualJoystick(naxes=2, nbuttons=2, name="cal stick") as stick:
        movers = []

        def on_phase(phase):
            if phase == "sweep":  # the pilot sweeps both axes to their limits

                def sweep():
                    for value in (-0.9, 0.8, 0.0):
                        stick.set_axes({0: value, 1: -value})
                        time.sleep(0.2)

                movers.append(threading.Thread(target=sweep))
                movers[-1].start()
            else:  # lets go: the sticks rest slightly off true centre
                movers[-1].join()
                stick.set_axes({0: 0.1, 1: -0.05})

        code = calibrate("cal stick", str(out), 1.0, 0.4, 100.0, on_phase=on_phase)
        assert code == 0
        data = json.loads(out.read_text())
        axis0 = data["axes"]["0"]
        assert axis0["min"] == pytest.approx(-0.9, abs=1e-3)
        assert axis0["max"] == pytest.approx(0.8, abs=1e-3)
        assert axis0["centre"] == pytest.approx(0.1, abs=1e-3)
        reader = JoystickReader(
            build_section(
                "joystick",
                {
                    "device": "cal stick",
                    "calibration_file": str(out),
                    "yaw": {"axis": 0, "deadzone": 0.0},
                },
            )
        )
        assert reader.poll(0.0).stick[1] == pytest.approx(0.0, abs=1e-3)  # resting reads centred
        stick.set_axis(0, 0.8)
        assert reader.poll(0.1).stick[1] == pytest.approx(1.0, abs=1e-3)


def test_calibrate_unknown_stick_fails(tmp_path):
    assert (
        main(
            [
                "joysticks",
                "--calibrate",
                "--device",
                "no such stick",
                "--output",
                str(tmp_path / "x.json"),
                "--seconds",
                "0.1",
                "--centre-seconds",
                "0.1",
            ]
        )
        == 1
    )
