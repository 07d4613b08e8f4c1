"""Human-like pilot models that fly a reference path by closing the loop on the vehicle.

Each element is a standard piece of the human-operator literature, so the model
is defensible on its own (nothing here was tuned to make any condition win):

- Steering law: pure pursuit on a preview point (Coulter 1992, CMU-RI-TR-92-01;
  the preview-point reading of human steering, Salvucci & Gray 2004, Perception
  33:1233). Look-ahead = ``preview_s`` x speed, at least ``min_lookahead_m``;
  the commanded curvature ``2 sin(eta) / L`` is turned into a yaw-rate stick
  through the pilot's knowledge of the stick's full-scale rate.
- A pilot who has lost the course turns hard back toward it. Pure pursuit's yaw rate,
  ``2 v sin(eta) / D``, falls as the distance ``D`` to the preview point grows, so a lost
  pursuer drifts away in a wide slow curve. Beyond the look-ahead ``L`` from the course the
  pilot steers instead on the heading error ``eta`` to the same preview point,
  ``sat(k eta)`` with ``k = min(2 g v / L, (π/4) / tau_e)``: pure pursuit's own
  small-angle gain at ``D = L``, held constant instead of falling as ``1 / D``, but no
  higher than the crossover model's gain for this heading loop (a K/s plant, so the pilot
  is a gain and crossover is at ``k``; McRuer & Jex 1967) at a phase margin of 45 degrees
  against the pilot's effective delay ``tau_e`` = reaction delay + neuromuscular lag + half
  the refractory interval (the mean intermittent hold): a slow pilot turning harder would
  weave bang-bang all the way back. Saturated at the stick's full-scale yaw rate; the two
  are blended by a smoothstep of the distance to the course over ``[L, 2 L]``
  (no jump). Within ``L`` the law is the pure pursuit alone, bit for bit. The speed stick
  is unchanged when lost: at the pilot's pace the full-stick turn is already tighter than
  the course's tightest (``check_feasible``), so slowing down would buy no tighter turn.
- Reaction delay ``reaction_delay_s`` (~0.2 s) and a first-order neuromuscular
  lag ``neuromuscular_lag_s`` (~0.1 s): the crossover and precision models of
  McRuer & Jex 1967 (IEEE Trans. HFE-8:231) and McRuer 1980 (Automatica 16:237).
- Intermittent control: the intended command is revised only after a
  refractory interval ``refractory_s`` (0.15 .. 0.5 s) and only when the
  error exceeds ``revise_threshold`` (event-triggered), held in between
  (Craik 1947, Br. J. Psychol. 38:56; Gawthrop, Loram, Lakie & Gollee 2011,
  Biol. Cybern. 104:31; Loram & Lakie 2002, J. Physiol. 545:1041). Each revision
  is over- or under-done by a log-normal gain error ``correction_gain_sd``.
- Motor noise whose std grows with the command, ``noise_floor + sdn_gain |u|``,
  band-limited to ``noise_bandwidth_hz`` (Harris & Wolpert 1998, Nature 394:780).
- Physiological tremor, a narrow-band oscillation at ``tremor_hz`` (8-12 Hz) of
  rms ``tremor_rms`` (Elble & Koller 1990, "Tremor"; McAuley & Marsden 2000,
  Brain 123:1545), larger when fatigued (Lippold 1981, J. Physiol. 318:29).
- Stick quantization to ``stick_resolution`` (a joystick's ADC steps).

Speed and height. ``axes: yaw`` is the original pilot: altitude held with a
proportional climb stick, a constant speed stick, intent on yaw only. ``axes: all`` flies
all three sticks with intent, each through the same pieces as yaw (the perception delay,
an intermittent revision of its own held intention, its own band-limited signal-dependent
noise and tremor, the shared neuromuscular lag and quantization):

- Speed intent from the path ahead by the two-thirds power law of human movement
  (Lacquaniti, Terzuolo & Viviani 1983, Acta Psychol. 54:115; Viviani & Flash 1995,
  J. Exp. Psychol. HPP 21:32): ``v = K |kappa|^(-speed_law_exponent)`` with exponent 1/3,
  ``kappa`` the tightest curvature within the preview distance ahead (slowing *into* a
  turn), capped by the envelope: the engine's full-stick speed and the speed at which that
  turn (or the climb ahead) needs ``FEASIBLE_SHARE`` of the yaw-rate (climb-rate) range.
  ``K`` is the one value for which the lap at that speed profile takes ``length /
  speed_m_s``: ``speed_m_s`` stays the pilot's pace, the law only distributes it.
- Height intent by the vertical twin of the pure-pursuit law: the climb rate that reaches
  the path's height at the preview point in ``preview_s``, ``(h(s + L) - h) / preview_s``.
- Per-axis noise: the yaw axis's ``noise_floor``, ``sdn_gain`` and ``tremor_rms`` times
  ``speed_noise_scale`` (0.67) or ``climb_noise_scale`` (0.16), the medians over the 22
  real pilot logs (``shared/data/pilot-logs``) of each axis's short-term unpredictability
  against the steering axis: the 90th percentile of the JSE's 150 ms Taylor prediction
  error of pitch (forward speed) and of throttle (climb, on the [-1, 1] scale) over that of
  roll (quartiles 0.53-1.06 and 0.07-0.36). The extra axes draw from their own random
  stream, so the yaw axis's draws are the same with or without them.

``axes: auto`` (the default) is ``all`` on a 3-D course (a path with a height profile) and
``yaw`` on the 2-D paths, whose trials therefore stay exactly as before (a 2-D path keeps
its height, and its speed stick stays constant); ``axes: all`` on a 2-D path gives a pilot
who slows into its corners. Profiles ``expert``, ``novice``, ``fatigued`` and, for the
populations, ``shaky``, ``hurried``, ``cautious``, ``lapsing``; every field can
be set from YAML (``PilotProfile.from_mapping``). Seeded and deterministic; pure numpy.

API: ``PilotModel(profile, seed, path=..., speed_max_m_s=..., yaw_rate_max_rad_s=...)``,
``.reset()``, ``.stick(observation, t_s) -> np.ndarray (3,)`` in stick units
(speed, yaw, climb), where ``observation`` has ``pos_ned_m`` (3,), ``yaw_rad`` and
``vel_ned_m_s`` (3,) (a ``vehicle.state.VehicleState``). After each call
``.intended_yaw_stick`` is the noise-free held intention (``.intended_stick`` (3,) of every
axis) and ``.progress_m`` the arc length flown.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from intent.params import Spec, validate
from sim.paths import Path

PILOT_PARAMS: dict[str, Spec] = {
    "speed_m_s": Spec(float, 0.05, 20.0, doc="speed the pilot flies at"),
    "reaction_delay_s": Spec(float, 0.0, 1.0),
    "neuromuscular_lag_s": Spec(float, 0.0, 1.0),
    "preview_s": Spec(float, 0.05, 5.0, doc="look-ahead time"),
    "min_lookahead_m": Spec(float, 0.02, 10.0),
    "steering_gain": Spec(float, 0.1, 5.0, doc="gain on the pure-pursuit yaw rate"),
    "lead_s": Spec(float, 0.0, 2.0, doc="lead time constant T_L of the pilot's equalisation"),
    "refractory_s": Spec(float, 0.0, 2.0, doc="minimum time between revisions"),
    "revise_threshold": Spec(float, 0.0, 1.0, doc="error (stick units) that triggers a revision"),
    "max_hold_s": Spec(float, 0.0, 5.0, doc="a revision is forced after this long"),
    "correction_gain_sd": Spec(float, 0.0, 1.0, doc="log-normal sd of each revision's gain"),
    "noise_floor": Spec(float, 0.0, 0.5, doc="motor noise std at zero command"),
    "sdn_gain": Spec(float, 0.0, 1.0, doc="motor noise std per unit command"),
    "noise_bandwidth_hz": Spec(float, 0.05, 25.0),
    "tremor_rms": Spec(float, 0.0, 0.2),
    "tremor_hz": Spec(float, 1.0, 20.0),
    "stick_resolution": Spec(float, 0.0, 0.2, doc="quantization step (0 = none)"),
    "altitude_gain_1_m": Spec(float, 0.0, 10.0, doc="climb stick per metre of height error"),
    # the three-axis pilot (see the module docstring)
    "axes": Spec("choice", choices=("auto", "yaw", "all"), doc="axes that carry intent"),
    "speed_law_exponent": Spec(float, 0.0, 1.0, doc="beta of v = K kappa^-beta (1/3)"),
    "speed_noise_scale": Spec(float, 0.0, 5.0, doc="speed-axis noise / yaw-axis noise"),
    "climb_noise_scale": Spec(float, 0.0, 5.0, doc="climb-axis noise / yaw-axis noise"),
}

#: share of the full-stick yaw (climb) rate the speed law leaves the turn (climb) ahead
FEASIBLE_SHARE = 0.9


@dataclass(frozen=True)
class PilotProfile:
    """Every parameter of the pilot model (see the module docstring for the sources)."""

    speed_m_s: float = 0.5
    reaction_delay_s: float = 0.2
    neuromuscular_lag_s: float = 0.1
    preview_s: float = 1.0
    min_lookahead_m: float = 0.3
    steering_gain: float = 1.0
    lead_s: float = 0.3
    refractory_s: float = 0.2
    revise_threshold: float = 0.04
    max_hold_s: float = 0.6
    correction_gain_sd: float = 0.15
    noise_floor: float = 0.01
    sdn_gain: float = 0.08
    noise_bandwidth_hz: float = 2.0
    tremor_rms: float = 0.008
    tremor_hz: float = 10.0
    stick_resolution: float = 2.0 / 1024.0
    altitude_gain_1_m: float = 1.0
    axes: str = "auto"
    speed_law_exponent: float = 1.0 / 3.0
    speed_noise_scale: float = 0.67
    climb_noise_scale: float = 0.16

    def __post_init__(self) -> None:
        validate(PILOT_PARAMS, asdict(self), "pilot.")

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], base: PilotProfile | None = None) -> PilotProfile:
        """Build a profile from a YAML mapping; a ``profile: NAME`` key starts from that profile."""
        values = dict(d)
        start = base if base is not None else cls()
        if "profile" in values:
            start = profile(values.pop("profile"))
        checked = validate(PILOT_PARAMS, values, "pilot.")
        return replace(start, **checked)


# beginner: shorter preview, slower, larger over/under-corrections, more noise, coarser stick
_NOVICE = PilotProfile(
    reaction_delay_s=0.25,
    neuromuscular_lag_s=0.12,
    preview_s=0.9,
    refractory_s=0.3,
    revise_threshold=0.06,
    correction_gain_sd=0.3,
    noise_floor=0.015,
    sdn_gain=0.12,
    tremor_rms=0.01,
    stick_resolution=2.0 / 256.0,
)

PROFILES: dict[str, PilotProfile] = {
    # practised operator: short delay, long preview, small, rare corrections
    "expert": PilotProfile(
        reaction_delay_s=0.18,
        neuromuscular_lag_s=0.08,
        preview_s=1.0,
        refractory_s=0.15,
        revise_threshold=0.03,
        correction_gain_sd=0.1,
        noise_floor=0.006,
        sdn_gain=0.05,
        tremor_rms=0.005,
    ),
    "novice": _NOVICE,
    # tired operator: longer delay and refractory period, more tremor and noise
    "fatigued": PilotProfile(
        reaction_delay_s=0.3,
        neuromuscular_lag_s=0.14,
        preview_s=1.0,
        refractory_s=0.4,
        revise_threshold=0.08,
        max_hold_s=0.8,
        correction_gain_sd=0.25,
        noise_floor=0.02,
        sdn_gain=0.15,
        tremor_rms=0.025,
        tremor_hz=9.0,
        stick_resolution=2.0 / 256.0,
    ),
    # more pilots for the populations, each a point of the same model's parameters
    # within the ranges its sources give (set before any engine was judged on them):
    # a novice with a strong, slower tremor (essential tremor, 4-8 Hz; Elble 2000, Neurology
    # 54:S2), everything else the novice's
    "shaky": replace(_NOVICE, tremor_rms=0.04, tremor_hz=6.0),
    # faster than is comfortable: speed bought with accuracy (Fitts 1954), so shorter
    # preview and refractory period, larger over/under-corrections and more
    # signal-dependent noise (Harris & Wolpert 1998)
    "hurried": PilotProfile(
        speed_m_s=0.6,
        reaction_delay_s=0.2,
        neuromuscular_lag_s=0.1,
        preview_s=0.8,
        refractory_s=0.2,
        revise_threshold=0.05,
        correction_gain_sd=0.35,
        noise_floor=0.012,
        sdn_gain=0.15,
        tremor_rms=0.01,
        stick_resolution=2.0 / 256.0,
    ),
    # slow and careful: long preview, small and frequent corrections, a modest stick
    "cautious": PilotProfile(
        speed_m_s=0.35,
        reaction_delay_s=0.22,
        neuromuscular_lag_s=0.1,
        preview_s=1.3,
        refractory_s=0.25,
        revise_threshold=0.03,
        correction_gain_sd=0.2,
        noise_floor=0.012,
        sdn_gain=0.1,
        tremor_rms=0.008,
        stick_resolution=2.0 / 256.0,
    ),
    # inattentive: a long delay and long holds between revisions (lapses of attention;
    # the upper end of McRuer & Jex's delays), then coarse corrections
    "lapsing": PilotProfile(
        reaction_delay_s=0.35,
        neuromuscular_lag_s=0.12,
        preview_s=0.9,
        refractory_s=0.5,
        revise_threshold=0.1,
        max_hold_s=1.2,
        correction_gain_sd=0.3,
        noise_floor=0.015,
        sdn_gain=0.12,
        tremor_rms=0.012,
        stick_resolution=2.0 / 256.0,
    ),
}
PROFILE_NAMES = tuple(PROFILES)


def _clamp(x: float, lo: float = -1.0, hi: float = 1.0) -> float:
    return lo if x < lo else hi if x > hi else float(x)


def _recovery_weight(off_course_m: float, lookahead_m: float) -> float:
    """Share (0..1) of the heading law in the yaw intent, ``off_course_m`` from the course.

    0 within one look-ahead (the pure pursuit alone, unchanged), 1 beyond two, a smoothstep
    (continuous, with a continuous slope) over the band between, so the stick never jumps.
    """
    u = (off_course_m - lookahead_m) / lookahead_m
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


def profile(name: str) -> PilotProfile:
    """The named built-in profile (``expert``, ``novice``, ``fatigued``)."""
    if name not in PROFILES:
        raise ValueError(
            f"pilot profile={name!r} is not allowed: expected one of {', '.join(PROFILES)}"
        )
    return PROFILES[name]


def profile_fields() -> tuple[str, ...]:
    """Names of every settable pilot parameter."""
    return tuple(f.name for f in fields(PilotProfile))


def pilot_axes(profile: PilotProfile, path: Path) -> str:
    """``yaw`` or ``all``: the axes that carry intent (``auto``: all on a 3-D course)."""
    if profile.axes == "auto":
        return "all" if path.is_3d else "yaw"
    return profile.axes


def _ahead_max(values: np.ndarray, window: int, closed: bool) -> np.ndarray:
    """Per sample, the largest of ``values`` over that sample and the next ``window``."""
    n = values.size
    ext = np.r_[values, values[1 : window + 1]] if closed else np.r_[values, np.zeros(window)]
    if closed and ext.size < n + window:  # a window longer than a lap: the whole lap
        return np.full(n, float(values.max()))
    view = np.lib.stride_tricks.sliding_window_view(ext[: n + window], window + 1)
    return view.max(axis=1)


class SpeedLaw:
    """The pilot's intended speed along a path: the two-thirds power law under the envelope.

    ``speed_at(s)`` = ``min(K |kappa_ahead(s)|^-beta, cap(s))`` where ``kappa_ahead`` is the
    tightest curvature within ``window_m`` ahead and ``cap`` the envelope (full-stick speed,
    and ``FEASIBLE_SHARE`` of the yaw- and climb-rate ranges on the turn and slope ahead).
    ``K`` is solved (bisection) so that the lap's time ``∫ ds / v`` is ``length / pace``.
    """

    def __init__(
        self,
        path: Path,
        *,
        pace_m_s: float,
        exponent: float,
        window_m: float,
        speed_max_m_s: float,
        yaw_rate_max_rad_s: float,
        climb_rate_max_m_s: float,
    ) -> None:
        ds = float(path.s_m[1])
        window = max(int(round(window_m / ds)), 0)
        kappa = _ahead_max(np.abs(path.curvature_1_m), window, path.closed)
        slope = _ahead_max(np.abs(path.climb_slope), window, path.closed)
        cap = np.full(kappa.shape, speed_max_m_s)
        with np.errstate(divide="ignore"):
            cap = np.minimum(cap, FEASIBLE_SHARE * yaw_rate_max_rad_s / kappa)
            cap = np.minimum(cap, FEASIBLE_SHARE * climb_rate_max_m_s / slope)
        shape = np.maximum(kappa, 1e-9) ** (-exponent)
        target_s = path.length_m / pace_m_s  # the lap time at the pilot's pace

        def lap_s(k: float) -> float:
            return float(np.mean(1.0 / np.minimum(k * shape, cap)) * path.length_m)

        lo, hi = 1e-6, 1e6
        for _ in range(100):  # lap time falls as K grows; geometric bisection
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if lap_s(mid) > target_s else (lo, mid)
        self.gain = math.sqrt(lo * hi)
        speed = np.minimum(self.gain * shape, cap)
        speed.setflags(write=False)
        self.speed_m_s = speed
        self._path = path

    def speed_at(self, s_m: float) -> float:
        """The intended speed (m/s) at arc length ``s_m``."""
        return float(self.speed_m_s[self._path._index(s_m)])


class PilotModel:
    """A seeded simulated pilot: observation of the vehicle in, three stick axes out."""

    def __init__(
        self,
        profile: PilotProfile,
        seed: int,
        *,
        path: Path,
        dt_s: float,
        speed_max_m_s: float,
        yaw_rate_max_rad_s: float,
        hold_altitude_m: float | None = None,
        climb_rate_max_m_s: float = 1.0,
    ) -> None:
        if not (dt_s > 0.0 and speed_max_m_s > 0.0 and yaw_rate_max_rad_s > 0.0):
            raise ValueError("dt_s, speed_max_m_s and yaw_rate_max_rad_s must be > 0")
        if not climb_rate_max_m_s > 0.0:
            raise ValueError(f"climb_rate_max_m_s={climb_rate_max_m_s!r} must be > 0")
        self.profile = profile
        self.seed = int(seed)
        self.path = path
        self.dt_s = float(dt_s)
        self.speed_max_m_s = float(speed_max_m_s)
        self.yaw_rate_max_rad_s = float(yaw_rate_max_rad_s)
        self.hold_altitude_m = hold_altitude_m
        self.climb_rate_max_m_s = float(climb_rate_max_m_s)
        self.axes = pilot_axes(profile, path)
        # the crossover model's gain for a heading (K / s) loop: phase margin 45 degrees
        # against the pilot's own effective delay (perception, hand, mean intermittent hold)
        delay_s = profile.reaction_delay_s + profile.neuromuscular_lag_s + profile.refractory_s / 2
        self._heading_gain_cap_1_s = (math.pi / 4.0) / max(delay_s, 1e-3)
        self.speed_law: SpeedLaw | None = None
        if self.axes == "all":
            self.speed_law = SpeedLaw(
                path,
                pace_m_s=profile.speed_m_s,
                exponent=profile.speed_law_exponent,
                window_m=self._lookahead_m(profile.speed_m_s),
                speed_max_m_s=speed_max_m_s,
                yaw_rate_max_rad_s=yaw_rate_max_rad_s,
                climb_rate_max_m_s=climb_rate_max_m_s,
            )
        self.reset()

    def _lookahead_m(self, speed_m_s: float) -> float:
        p = self.profile
        return max(p.min_lookahead_m, p.preview_s * max(speed_m_s, p.speed_m_s))

    @property
    def start_speed_m_s(self) -> float:
        """The speed the pilot intends at the start of the path."""
        return self.profile.speed_m_s if self.speed_law is None else self.speed_law.speed_at(0.0)

    def reset(self) -> None:
        """Back to the start of a run: empty perception buffer, centred hand, same seed."""
        p = self.profile
        self._rng = np.random.default_rng(self.seed)
        self._delay_ticks = int(round(p.reaction_delay_s / self.dt_s))
        self._seen: deque = deque(maxlen=self._delay_ticks + 1)
        self.progress_m = 0.0
        self.intended_yaw_stick = 0.0
        self._last_revision_s = -math.inf
        self._hand = np.zeros(3)
        self._noise = 0.0
        self._tremor_phase = float(self._rng.uniform(0.0, 2.0 * math.pi))
        self._tremor_amp = 0.0
        self._altitude_ref_m = self.hold_altitude_m
        self._last_desired: float | None = None
        self._desired_rate = 0.0
        # the speed and climb axes (axes: all): own random stream, held intentions, noise
        self._rng_axes = np.random.default_rng([self.seed, 14])
        self.intended_stick = np.zeros(3)
        self._last_axis_revision_s = np.full(3, -math.inf)
        self._axis_noise = np.zeros(3)
        self._axis_tremor_phase = self._rng_axes.uniform(0.0, 2.0 * math.pi, size=3)
        self._axis_tremor_amp = np.zeros(3)
        if self.speed_law is not None:
            self.intended_stick[0] = min(self.start_speed_m_s / self.speed_max_m_s, 1.0)

    def _desired_yaw_stick(self, pos_ne: np.ndarray, yaw_rad: float, speed_m_s: float) -> float:
        p = self.profile
        self.progress_m = self.path.project(pos_ne, self.progress_m)
        lookahead = self._lookahead_m(speed_m_s)
        target = self.path.point_at(self.progress_m + lookahead)
        los = target - pos_ne
        eta = math.atan2(los[1], los[0]) - yaw_rad
        eta = (eta + math.pi) % (2.0 * math.pi) - math.pi
        distance = max(float(np.hypot(*los)), 1e-3)
        yaw_rate = p.steering_gain * p.speed_m_s * 2.0 * math.sin(eta) / distance
        off_course_m = float(np.hypot(*(self.path.point_at(self.progress_m) - pos_ne)))
        weight = _recovery_weight(off_course_m, lookahead)
        if weight > 0.0:  # lost: turn on the heading error, as hard as the stick allows
            pursuit_gain_1_s = 2.0 * p.steering_gain * p.speed_m_s / lookahead
            gain_1_s = min(pursuit_gain_1_s, self._heading_gain_cap_1_s)
            limit = self.yaw_rate_max_rad_s
            heading_rate = min(max(gain_1_s * eta, -limit), limit)
            yaw_rate = (1.0 - weight) * yaw_rate + weight * heading_rate
        return _clamp(yaw_rate / self.yaw_rate_max_rad_s)

    def _revise(self, desired: float, t_s: float) -> None:
        """Intermittent revision of the held intention (event-triggered, refractory)."""
        p = self.profile
        since = t_s - self._last_revision_s
        error = desired - self.intended_yaw_stick
        if since < p.refractory_s:
            return
        if abs(error) < p.revise_threshold and since < p.max_hold_s:
            return
        gain = math.exp(p.correction_gain_sd * float(self._rng.standard_normal()))
        self.intended_yaw_stick = _clamp(self.intended_yaw_stick + gain * error)
        self._last_revision_s = t_s

    def stick(self, observation: Any, t_s: float) -> np.ndarray:
        """The three stick axes (speed, yaw, climb) in [-1, 1] the pilot holds at ``t_s``."""
        p = self.profile
        pos = np.asarray(observation.pos_ned_m, dtype=float)
        vel = np.asarray(observation.vel_ned_m_s, dtype=float)
        self._seen.append((pos.copy(), float(observation.yaw_rad), float(np.hypot(vel[0], vel[1]))))
        seen_pos, seen_yaw, seen_speed = self._seen[0]  # what happened reaction_delay_s ago
        if self._altitude_ref_m is None:
            self._altitude_ref_m = -float(seen_pos[2])
        desired = self._desired_yaw_stick(seen_pos[:2], seen_yaw, seen_speed)
        if self._last_desired is not None:
            # lead equalisation (T_L s + 1): the crossover model's compensation of a sluggish plant
            raw_rate = (desired - self._last_desired) / self.dt_s
            self._desired_rate += 0.2 * (raw_rate - self._desired_rate)
        self._last_desired = desired
        desired = _clamp(desired + p.lead_s * self._desired_rate)
        self._revise(desired, t_s)

        if self.speed_law is None:
            speed_cmd = min(p.speed_m_s / self.speed_max_m_s, 1.0)
            climb_cmd = float(
                _clamp(p.altitude_gain_1_m * (self._altitude_ref_m + float(seen_pos[2])))
            )
            command = np.array([speed_cmd, self.intended_yaw_stick, climb_cmd])
        else:
            command = self._speed_and_climb(seen_pos, seen_speed, t_s)
        self.intended_stick[1] = self.intended_yaw_stick

        # band-limited signal-dependent motor noise on the steering axis
        a_noise = 1.0 - math.exp(-2.0 * math.pi * p.noise_bandwidth_hz * self.dt_s)
        std = p.noise_floor + p.sdn_gain * abs(self.intended_yaw_stick)
        # scale so that the filtered noise has the stated std
        white = float(self._rng.standard_normal()) * std * math.sqrt((2.0 - a_noise) / a_noise)
        self._noise += a_noise * (white - self._noise)
        command[1] += self._noise

        # neuromuscular lag of the hand
        a_hand = (
            1.0 if p.neuromuscular_lag_s == 0.0 else self.dt_s / (p.neuromuscular_lag_s + self.dt_s)
        )
        self._hand += a_hand * (command - self._hand)

        # narrow-band physiological tremor: random-walk phase and amplitude around tremor_hz
        self._tremor_phase += 2.0 * math.pi * p.tremor_hz * self.dt_s + 0.3 * float(
            self._rng.standard_normal()
        )
        self._tremor_amp += 0.2 * (p.tremor_rms * math.sqrt(2.0) - self._tremor_amp) + 0.05 * (
            p.tremor_rms * float(self._rng.standard_normal())
        )
        out = self._hand.copy()
        out[1] += self._tremor_amp * math.sin(self._tremor_phase)
        if self.speed_law is not None:
            out += self._axis_tremor()
        if p.stick_resolution > 0.0:
            out = np.round(out / p.stick_resolution) * p.stick_resolution
        return np.clip(out, -1.0, 1.0)

    def _speed_and_climb(self, seen_pos: np.ndarray, seen_speed: float, t_s: float) -> np.ndarray:
        """Command (3,) with the speed and climb axes' held intentions plus their motor noise."""
        p = self.profile
        s_now = self.progress_m  # projected by the yaw axis from the same delayed percept
        speed_m_s = self.speed_law.speed_at(s_now)
        desired = np.zeros(3)
        desired[0] = _clamp(speed_m_s / self.speed_max_m_s)
        ahead = s_now + self._lookahead_m(seen_speed)
        height = -float(seen_pos[2]) - self._altitude_ref_m
        climb_rate = (float(self.path.height_at(ahead)) - height) / p.preview_s
        desired[2] = _clamp(climb_rate / self.climb_rate_max_m_s)
        for axis in (0, 2):
            self._revise_axis(axis, desired[axis], t_s)
        command = self.intended_stick.copy()
        command[1] = self.intended_yaw_stick
        a_noise = 1.0 - math.exp(-2.0 * math.pi * p.noise_bandwidth_hz * self.dt_s)
        for axis, scale in ((0, p.speed_noise_scale), (2, p.climb_noise_scale)):
            std = scale * (p.noise_floor + p.sdn_gain * abs(self.intended_stick[axis]))
            white = float(self._rng_axes.standard_normal()) * std
            white *= math.sqrt((2.0 - a_noise) / a_noise)
            self._axis_noise[axis] += a_noise * (white - self._axis_noise[axis])
            command[axis] += self._axis_noise[axis]
        return command

    def _revise_axis(self, axis: int, desired: float, t_s: float) -> None:
        """The yaw axis's intermittent revision (``_revise``) on another axis's intention."""
        p = self.profile
        since = t_s - self._last_axis_revision_s[axis]
        error = desired - self.intended_stick[axis]
        if since < p.refractory_s:
            return
        if abs(error) < p.revise_threshold and since < p.max_hold_s:
            return
        gain = math.exp(p.correction_gain_sd * float(self._rng_axes.standard_normal()))
        self.intended_stick[axis] = _clamp(self.intended_stick[axis] + gain * error)
        self._last_axis_revision_s[axis] = t_s

    def _axis_tremor(self) -> np.ndarray:
        """Tremor (3,) on the speed and climb axes: the yaw axis's oscillator, own phase, scaled."""
        p = self.profile
        out = np.zeros(3)
        for axis, scale in ((0, p.speed_noise_scale), (2, p.climb_noise_scale)):
            rms = scale * p.tremor_rms
            self._axis_tremor_phase[axis] += 2.0 * math.pi * p.tremor_hz * self.dt_s + 0.3 * float(
                self._rng_axes.standard_normal()
            )
            amp = self._axis_tremor_amp[axis]
            amp += 0.2 * (rms * math.sqrt(2.0) - amp) + 0.05 * rms * float(
                self._rng_axes.standard_normal()
            )
            self._axis_tremor_amp[axis] = amp
            out[axis] = amp * math.sin(self._axis_tremor_phase[axis])
        return out
