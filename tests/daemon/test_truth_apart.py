"""The control path never reads the ground truth: two links fed the same estimate and different
truth streams (none at all, or a truth far from the estimate) give the control step the same
telemetry, and the engine-assisted control steps over them the same setpoints, bit for bit.

The link's own handlers are fed the messages (as MAVSDK's callback thread would), so what is
tested is the link edge itself: nothing of the truth reaches ``LinkTelemetry``, not even its
liveness (``message_age_s``).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from daemon.control import control_step
from daemon.statemachine import Mode, State
from intent.config import EngineConfig
from intent.engine import IntentEngine
from intent.selector import Selector
from vehicle.link import LinkConfig, VehicleLink
from vehicle.setpoints import SetpointConfig
from vehicle.state import euler_to_quaternion

ENGINE = EngineConfig()
SP = SetpointConfig()
ASSIST = Mode(State.OFFBOARD_ASSIST, offboard=True)
PERIOD_S = 0.02


class Clock:
    def __init__(self) -> None:
        self.now_s = 100.0

    def __call__(self) -> float:
        return self.now_s


def _link(clock: Clock) -> VehicleLink:
    link = VehicleLink(LinkConfig(truth_rate_hz=50.0), clock=clock)
    link.autopilot = "px4"
    return link


def _estimate(link: VehicleLink, t_s: float) -> None:
    yaw = 0.3 * math.sin(0.5 * t_s)
    link._on_autopilot_attitude(
        {
            "time_boot_ms": int(t_s * 1000),
            "roll": 0.02 * math.sin(t_s),
            "pitch": -0.05,
            "yaw": yaw,
            "rollspeed": 0.01,
            "pitchspeed": 0.0,
            "yawspeed": 0.15 * math.cos(0.5 * t_s),
        }
    )
    link._on_autopilot_local_position(
        {"x": 0.5 * t_s, "y": 0.1, "z": -3.0, "vx": 0.5, "vy": 0.0, "vz": 0.01}
    )


def _truth(link: VehicleLink, t_s: float, rng: np.random.Generator) -> None:
    """A truth nothing like the estimate: metres away, another heading, another speed."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    q = euler_to_quaternion(0.3, -0.2, float(rng.uniform(-3, 3)))
    msg = mav.hil_state_quaternion_encode(
        0,
        list(q),
        1.0,
        -1.0,
        2.0,
        473977420 + int(rng.integers(-900, 900)),
        85455940,
        480000,
        300,
        -250,
        100,
        0,
        0,
        0,
        0,
        0,
    )
    decoded = mav.parse_buffer(msg.pack(mav))[0]
    link._on_autopilot_truth("HIL_STATE_QUATERNION", decoded.to_dict())
    link._on_autopilot_origin({"latitude": 473977420, "longitude": 85455940, "altitude": 488000})


def test_setpoints_are_the_same_with_any_truth_or_none() -> None:
    clock = Clock()
    plain, with_truth = _link(clock), _link(clock)
    selector = Selector(ENGINE)
    engines = [IntentEngine(ENGINE, seed=4), IntentEngine(ENGINE, seed=4)]
    memories = [None, None]
    rng = np.random.default_rng(0)
    differed = 0
    for tick in range(300):
        t_s = tick * PERIOD_S
        clock.now_s += PERIOD_S
        for link in (plain, with_truth):
            _estimate(link, t_s)
        _truth(with_truth, t_s, rng)
        clock.now_s += 0.004  # the truth arrived after the estimate: liveness must not move
        stick = (0.5, 0.4 * math.sin(t_s), 0.0)
        tel = [plain.telemetry, with_truth.telemetry]
        assert tel[0] == tel[1]  # the same snapshot, field for field (its age too)
        outs = [
            control_step(ASSIST, stick, e.prepared, t.state, selector, SP, m, PERIOD_S)
            for e, t, m in zip(engines, tel, memories, strict=True)
        ]
        assert outs[0].setpoint == outs[1].setpoint
        assert outs[0].selection is not None
        for i, (engine, out) in enumerate(zip(engines, outs, strict=True)):
            memories[i] = out.memory
            engine.observe_and_prepare(out.raw, out.selection)
        truth = with_truth.truth
        assert plain.truth is None and truth is not None and truth.position_known
        differed += int(np.linalg.norm(truth.state.pos_ned_m - tel[1].state.pos_ned_m) > 1.0)
    assert differed == 300  # the truth was never near the estimate: a leak would have shown
