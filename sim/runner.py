"""Closed-loop trials on a simulated clock, faster than real time.

Pilot -> condition -> setpoint -> quadrotor.

One tick at ``engine.rate_hz``:

1. the pilot model (``sim.pilot``) looks at the vehicle state (delayed inside
   the model) and holds the three stick axes; the sticks are already
   calibrated, so the daemon's deadzone/expo shaping is the identity here;
2. the condition (``sim.conditions``: raw, a filter, or the daemon's own
   ``IntentEngine``) turns the raw stick into the selected primitive; the engine also gets
   the vehicle's state at the tick (``intent.context.VehicleContext``), as the daemon's does;
3. ``vehicle.setpoints.arc_to_setpoint`` (the daemon's conversion) turns the
   primitive's action into a body-rate + thrust setpoint from the state;
4. ``vehicle.dynamics.Quadrotor`` (the mock autopilot's physics) flies it for
   one tick; the pilot and the setpoints then see its state through the autopilot's
   estimator errors (``TrialSetup.estimate``, ``vehicle.estimate``; none by default), and
   the distances are those of the estimated positions, as the daemon's flight log has them.

A trial ends when the vehicle's own progress along the path completes a lap
(or reaches the end of an open path), or at ``timeout_factor`` times the
nominal lap time. ``check_feasible`` refuses a path whose tightest turn needs
more yaw rate than the stick's range gives at the pilot's speed (a three-axis pilot's
speed law keeps inside the range by construction, so only its pace is checked).

Every axis is recorded: the pilot's held intention per axis, the commanded
forward speed (m/s), yaw rate (rad/s) and climb rate (m/s), the belief on every axis,
the 3-D distance to the path and the height error (height above the trial's altitude
against the path's height at the vehicle's progress).

API: ``TrialSetup`` (frozen), ``run_trial(setup, condition, seed) -> TrialResult``,
``TrialResult`` (per-tick arrays and lap/path metrics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from intent.config import YAW, EngineConfig
from intent.context import VehicleContext
from intent.metrics import lap_time_s
from sim.conditions import Condition, ConditionStepper
from sim.paths import Path
from sim.pilot import PilotModel, PilotProfile, pilot_axes
from vehicle.dynamics import Quadrotor, QuadrotorParams
from vehicle.estimate import EstimateErrorParams, EstimateErrors
from vehicle.setpoints import SetpointConfig, SetpointResult, fly_action

#: share of the full-stick yaw rate the tightest turn may need (headroom for corrections)
FEASIBLE_YAW_SHARE = 0.9


@dataclass(frozen=True)
class TrialSetup:
    """Everything a trial needs except the condition and the seed."""

    path: Path
    pilot: PilotProfile
    engine: EngineConfig = field(default_factory=EngineConfig)
    setpoint: SetpointConfig = field(default_factory=SetpointConfig)
    dynamics: QuadrotorParams = field(default_factory=QuadrotorParams)
    #: the autopilot estimator's errors on what the pilot and the setpoints see (none: truth)
    estimate: EstimateErrorParams = field(default_factory=EstimateErrorParams)
    altitude_m: float = 2.0
    timeout_factor: float = 3.0
    laps: int = 1  # laps of a closed path flown in one trial (a session's laps)
    #: the vehicle starts this far (m) to the right of the course's start (negative: left),
    #: turned this far (rad, positive right) from its tangent: a pilot who must first find
    #: the course (the pilot model's tests); 0, 0 starts on it, as every experiment does
    start_offset_m: float = 0.0
    start_heading_offset_rad: float = 0.0

    @property
    def dt_s(self) -> float:
        """Tick period."""
        return 1.0 / self.engine.rate_hz

    @property
    def max_ticks(self) -> int:
        """Ticks after which an unfinished trial stops."""
        nominal_s = self.laps * self.path.length_m / self.pilot.speed_m_s
        return int(math.ceil(self.timeout_factor * nominal_s / self.dt_s))


def check_feasible(setup: TrialSetup) -> None:
    """Raise ValueError, with the numbers, when the path cannot be flown in the stick's range."""
    if setup.laps != 1 and not setup.path.closed:
        raise ValueError(
            f"laps={setup.laps} needs a closed path: {setup.path.name!r} is open (laps: 1)"
        )
    if setup.laps < 1:
        raise ValueError(f"laps={setup.laps} is not allowed: expected a whole number >= 1")
    speed = setup.pilot.speed_m_s
    if speed > setup.engine.speed_max_m_s:
        raise ValueError(
            f"pilot.speed_m_s={speed:g} exceeds engine.speed_max_m_s={setup.engine.speed_max_m_s:g}"
        )
    if pilot_axes(setup.pilot, setup.path) == "all":
        return  # the speed law slows into every turn and climb to inside the range
    need = speed * setup.path.max_abs_curvature_1_m
    have = FEASIBLE_YAW_SHARE * setup.engine.yaw_rate_max_rad_s
    if need > have:
        radius = 1.0 / setup.path.max_abs_curvature_1_m
        raise ValueError(
            f"path {setup.path.name!r} cannot be flown: its tightest turn (radius {radius:.2f} m) "
            f"needs {need:.2f} rad/s at pilot.speed_m_s={speed:g}, but engine.yaw_rate_max_rad_s="
            f"{setup.engine.yaw_rate_max_rad_s:g} leaves {have:.2f} rad/s "
            f"({FEASIBLE_YAW_SHARE:.0%}); lower the speed or raise the yaw-rate range"
        )


@dataclass(frozen=True, eq=False)
class TrialResult:
    """Per-tick record of one closed-loop trial (arrays of length n_ticks)."""

    condition: str
    seed: int
    dt_s: float
    stick: np.ndarray  # (n, 3) raw stick from the pilot
    intended_yaw: np.ndarray  # (n,) the pilot's noise-free held intention
    selected: np.ndarray  # (n, 3) selected primitive, stick units
    cmd_yaw_rate_rad_s: np.ndarray  # (n,) yaw rate of the setpoint sent
    pos_ned_m: np.ndarray  # (n, 3) position after the tick
    progress_m: np.ndarray  # (n,) arc length flown along the path
    distance_m: np.ndarray  # (n,) distance to the path
    belief_mean: np.ndarray  # (n,) yaw belief mean (stick units; selected for non-engine)
    belief_lower: np.ndarray
    belief_upper: np.ndarray
    belief_mode: np.ndarray  # (n,) yaw value of highest belief in the prepared set
    events: dict[str, int]
    path_length_m: float
    # every axis (speed, yaw, climb); None where a caller built a yaw-only record
    intended_stick: np.ndarray | None = None  # (n, 3) held intentions
    cmd_axes: np.ndarray | None = None  # (n, 3) forward speed m/s, yaw rate rad/s, climb m/s
    belief_axes: np.ndarray | None = None  # (n, 3, 3) [tick, axis, (mean, lower, upper)]
    distance_3d_m: np.ndarray | None = None  # (n,) 3-D distance to the path
    height_error_m: np.ndarray | None = None  # (n,) height minus the path's height
    laps: int = 1  # laps the trial flies (``TrialSetup.laps``)

    @property
    def lap_s(self) -> float:
        """Time to complete the lap, or every lap of a multi-lap trial (inf on a timeout)."""
        return lap_time_s(self.progress_m, self.dt_s, self.laps * self.path_length_m - 1e-6)

    @property
    def lap_index(self) -> np.ndarray:
        """(n,) the lap (0 for the first) each tick flies, from the progress along the path."""
        lap = np.floor(self.progress_m / self.path_length_m).astype(int)
        return np.clip(lap, 0, self.laps - 1)

    @property
    def completed(self) -> bool:
        """Whether the lap was completed before the timeout."""
        return math.isfinite(self.lap_s)

    @property
    def n_ticks(self) -> int:
        """Number of ticks flown."""
        return int(self.stick.shape[0])


def _belief_mode(prepared, dim: int) -> float:
    """The available value of highest belief on dimension ``dim`` of a prepared set."""
    i = prepared.dims.index(dim)
    return float(prepared.values[i][int(np.argmax(prepared.log_belief[i]))])


def _start_pilot_and_vehicle(
    setup: TrialSetup, cfg: EngineConfig, seed: int
) -> tuple[PilotModel, Quadrotor, EstimateErrors]:
    """The pilot and the vehicle of a fresh trial: the vehicle at the path's start (moved by the
    setup's start offsets), already moving at the pilot's speed along it, as the paper's
    trials start, with its estimate errors seeded by ``seed``."""
    path = setup.path
    start_ne, start_yaw = path.start_pose()
    right = np.array([-math.sin(start_yaw), math.cos(start_yaw)])  # NED: 90 degrees clockwise
    start_ne = start_ne + setup.start_offset_m * right
    start_yaw += setup.start_heading_offset_rad
    pilot = PilotModel(
        setup.pilot,
        seed,
        path=path,
        dt_s=setup.dt_s,
        speed_max_m_s=cfg.speed_max_m_s,
        yaw_rate_max_rad_s=cfg.yaw_rate_max_rad_s,
        hold_altitude_m=setup.altitude_m,
        climb_rate_max_m_s=setup.setpoint.max_climb_rate_m_s,
    )
    quad = Quadrotor(setup.dynamics)
    start_speed = pilot.start_speed_m_s
    quad.reset(
        pos_ned_m=(start_ne[0], start_ne[1], -(setup.altitude_m + float(path.height_at(0.0)))),
        yaw_rad=start_yaw,
        vel_ned_m_s=(start_speed * math.cos(start_yaw), start_speed * math.sin(start_yaw), 0.0),
    )
    return pilot, quad, EstimateErrors(setup.estimate, seed=seed)


class _TrialTrace:
    """The per-tick arrays of one trial, filled tick by tick and cut to the ticks flown."""

    def __init__(self, n: int, setup: TrialSetup, adapted_dims: tuple[int, ...]) -> None:
        self.setup = setup
        self.adapted_dims = adapted_dims
        self.stick = np.zeros((n, 3))
        self.intended = np.zeros(n)
        self.selected = np.zeros((n, 3))
        self.cmd_yaw = np.zeros(n)
        self.pos = np.zeros((n, 3))
        self.progress = np.zeros(n)
        self.belief = np.zeros((n, 4))
        self.intended_axes = np.zeros((n, 3))
        self.cmd_axes = np.zeros((n, 3))
        self.belief_axes = np.zeros((n, 3, 3))
        self.height_error = np.zeros(n)
        self.events: dict[str, int] = {}

    def record(
        self, k: int, u: np.ndarray, pilot: PilotModel, selection: Any, record: Any,
        result: SetpointResult, state: Any, s_true: float,
    ) -> None:  # fmt: skip
        """Tick ``k``: the sticks, what was selected and commanded, where the vehicle is."""
        setup = self.setup
        for event in result.events:
            self.events[event] = self.events.get(event, 0) + 1
        speed_limit, climb_scale = setup.setpoint.max_speed_m_s, setup.setpoint.max_climb_rate_m_s
        self.stick[k] = u
        self.intended[k] = pilot.intended_yaw_stick
        self.intended_axes[k] = pilot.intended_stick
        self.cmd_axes[k] = (
            min(max(float(selection.action[0]), -speed_limit), speed_limit),
            result.setpoint.yaw_rate_rad_s,
            min(max(float(selection.action[2]), -1.0), 1.0) * climb_scale,
        )
        height_m = -float(state.pos_ned_m[2]) - setup.altitude_m
        self.height_error[k] = height_m - setup.path.height_at(s_true)
        self.selected[k] = selection.stick
        self.cmd_yaw[k] = result.setpoint.yaw_rate_rad_s
        self.pos[k] = state.pos_ned_m
        self.progress[k] = s_true
        self._belief(k, selection, record)

    def _belief(self, k: int, selection: Any, record: Any) -> None:
        """The engine's belief at tick ``k`` (the selected stick where nothing is adapted)."""
        if record is None:
            self.belief[k] = selection.stick[YAW]
            self.belief_axes[k] = np.asarray(selection.stick, dtype=float)[:, None]
            return
        self.belief[k] = (
            record.belief_mean[YAW],
            record.belief_lower[YAW],
            record.belief_upper[YAW],
            _belief_mode(record.prepared, YAW),
        )
        self.belief_axes[k] = np.column_stack(
            [record.belief_mean, record.belief_lower, record.belief_upper]
        )
        for dim in range(3):
            if dim not in self.adapted_dims:
                self.belief_axes[k, dim] = selection.stick[dim]

    def result(self, ticks: int, condition: Condition, seed: int) -> TrialResult:
        """The trial's result over the ``ticks`` flown."""
        setup, sl = self.setup, slice(0, ticks)
        path, pos = setup.path, self.pos[sl]
        return TrialResult(
            condition=condition.name,
            seed=seed,
            dt_s=setup.dt_s,
            stick=self.stick[sl],
            intended_yaw=self.intended[sl],
            selected=self.selected[sl],
            cmd_yaw_rate_rad_s=self.cmd_yaw[sl],
            pos_ned_m=pos,
            progress_m=self.progress[sl],
            distance_m=np.asarray(path.distance_to(pos[:, :2])),
            belief_mean=self.belief[sl, 0],
            belief_lower=self.belief[sl, 1],
            belief_upper=self.belief[sl, 2],
            belief_mode=self.belief[sl, 3],
            events=self.events,
            path_length_m=path.length_m,
            intended_stick=self.intended_axes[sl],
            cmd_axes=self.cmd_axes[sl],
            belief_axes=self.belief_axes[sl],
            distance_3d_m=np.asarray(path.distance_3d_to(_north_east_height(pos, setup))),
            height_error_m=self.height_error[sl],
            laps=setup.laps,
        )


def run_trial(
    setup: TrialSetup, condition: Condition, seed: int, stepper: ConditionStepper | None = None
) -> TrialResult:
    """Fly one trial of ``condition`` with pilot and engine seeded by ``seed``.

    ``stepper`` carries a condition's state in from an earlier trial (a session,
    ``sim.parallel.Task.session_trials``); without it the condition starts fresh, seeded by
    ``seed``. The vehicle and the pilot start fresh either way. Each tick is the service's
    pure step: the condition selects an action (``stepper.step``), ``fly_action`` turns it
    into the setpoint the service's ``control_step`` would send, the vehicle flies it."""
    check_feasible(setup)
    dt_s, path = setup.dt_s, setup.path
    cfg = condition.engine_config(setup.engine)
    pilot, quad, estimate = _start_pilot_and_vehicle(setup, cfg, seed)
    if stepper is None:
        stepper = condition.start(setup.engine, seed)
    elif stepper.condition != condition:
        raise ValueError(
            f"stepper of condition {stepper.condition.name!r} cannot fly {condition.name!r}"
        )
    trace = _TrialTrace(setup.max_ticks, setup, cfg.adapted_dims)
    s_true = 0.0
    state = quad.state
    memory = None  # the setpoint loops' integrals and hover-thrust estimate, tick to tick
    ticks = setup.max_ticks
    for k in range(setup.max_ticks):
        u = pilot.stick(state, k * dt_s)
        selection, record = stepper.step(u, VehicleContext.from_state(state))
        result = fly_action(selection.action, state, setup.setpoint, memory, dt_s)
        memory = result.memory
        quad.advance(result.setpoint, dt_s)
        truth = quad.state
        estimate.advance(truth.yaw_rad, dt_s)
        state = estimate.apply(truth)
        s_true = path.project(state.pos_ned_m[:2], s_true)
        trace.record(k, u, pilot, selection, record, result, state, s_true)
        if not math.isfinite(float(state.pos_ned_m.sum()) + state.yaw_rad):
            raise RuntimeError(
                f"non-finite vehicle state at tick {k} ({condition.name}, seed {seed})"
            )
        if s_true >= setup.laps * path.length_m - 1e-6:
            ticks = k + 1
            break
    return trace.result(ticks, condition, seed)


def _north_east_height(pos_ned_m: np.ndarray, setup: TrialSetup) -> np.ndarray:
    """NED positions (n, 3) as (north, east, height above the trial's altitude)."""
    return np.column_stack([pos_ned_m[:, :2], -pos_ned_m[:, 2] - setup.altitude_m])
