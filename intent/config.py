"""EngineConfig: every parameter of the intent engine, documented defaults, one range table.

The default belief is ``predictive`` (``intent.predictive``): the prior is
centred on the learned prediction of the intention (``intent.centre``: an online linear
predictor trained from hindsight on top of the constant-velocity extrapolation) and its
width follows that predictor's learned error (``centre_width=error``; ``noise``: the
pilot's stick noise that an LWPR queue learns from hindsight, the design before the
learned centre); ``beta=0`` switches the learning off (the extrapolation as the centre,
a fixed-gain alpha-beta on the engine's grid). ``belief_model="reward"`` is
the earlier engine, whose defaults the closed-loop prototype found to work (design note
intent-model.md, section 8): posterior selector, signed bases, label delay 5,
Gaussian motion prior of std 0.02 around the last selected action; a still stick
holds its selection (``hold_ticks=3``, ``hold_tolerance=0.02``, ``hold_band=0.04``;
open loop on real pilots' sticks it removed the plateau wander, JSE 0.476 -> 0.391,
lower on 6 of 6 logs; closed loop within the trials' noise). The paper's literal
reading stays selectable (``belief_model="reward"``, ``selector="nearest"``, ``label_delay=1``,
``bases="squared"``, ``hold_ticks=0``), as does learning switched off (``beta=0``).

Build variants with ``dataclasses.replace(cfg, beta=0.0)``; build from a
config file with ``EngineConfig.from_mapping(d)``, which validates every key
against ``ENGINE_SPECS`` (unknown keys and out-of-range values raise
``spec.SpecError``, a ``ValueError``, naming the key path and the allowed values).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from spec import Spec, bad_value, validate

#: Names of the three action dimensions, in the order of every (3,) action array.
DIMENSIONS: tuple[str, str, str] = ("speed", "yaw", "climb")
#: Index of the yaw-rate dimension (the paper's adapted dimension).
YAW = 1

ENGINE_SPECS: dict[str, Spec] = {
    # primitives and libraries (section 1)
    "rate_hz": Spec(float, 1.0, 1000.0, doc="control tick rate [Hz]"),
    "horizon_s": Spec(float, 0.0, 10.0, lo_open=True, doc="arc horizon T_h of a primitive [s]"),
    "n_poses": Spec(int, 2, 100, doc="sampled poses P per arc"),
    "n_primitives": Spec(int, 3, 4001, doc="dense primitives N per adapted dimension (odd)"),
    "speed_levels": Spec(int, 1, 101, doc="library levels M of speed when not adapted (odd)"),
    "climb_levels": Spec(int, 1, 101, doc="library levels L of climb when not adapted (odd)"),
    "speed_max_m_s": Spec(float, 0.0, 30.0, lo_open=True, doc="speed at full stick [m/s]"),
    "yaw_rate_max_rad_s": Spec(
        float, 0.0, 10.0, lo_open=True, doc="yaw rate at full stick [rad/s]"
    ),
    "climb_rate_max_m_s": Spec(
        float, 0.0, 10.0, lo_open=True, doc="climb rate of a full-climb arc [m/s]"
    ),
    "adapt": Spec(
        "choice", choices=("yaw", "all"), doc="adapted dimensions: yaw rate only, or all three"
    ),
    # selector (section 2)
    "selector": Spec(
        "choice", choices=("posterior", "nearest"), doc="how the stick picks a primitive"
    ),
    "sigma_sel": Spec(
        float, 0.0, 2.0, lo_open=True, doc="stick noise of the posterior selector [stick]"
    ),
    "centre_band": Spec(
        float, 0.0, 0.5, doc="|u| at or below this selects zero (besides half a grid step)"
    ),
    "hold_ticks": Spec(
        int, 0, 1000, doc="ticks of a still stick before its selection is held; 0 = never held"
    ),
    "hold_tolerance": Spec(
        float, 0.0, 1.0, doc="largest spread of the stick over those ticks that is still [stick]"
    ),
    "hold_band": Spec(
        float, 0.0, 2.0, doc="a previous selection farther than this from the stick is not held"
    ),
    # hindsight bases (section 3)
    "window": Spec(int, 1, 200, doc="window m of past selected primitives"),
    "bases": Spec(
        "choice",
        choices=("signed", "squared"),
        doc="LWPR inputs: signed offsets or the paper's squares",
    ),
    "candidate_input": Spec(bool, doc="append the candidate's own action as a fourth LWPR input"),
    "speed_floor": Spec(
        float, 0.0, 1.0, lo_open=True, doc="floor of the mean speed in the time basis [stick]"
    ),
    # reward model (section 4)
    "queue_length": Spec(int, 1, 100, doc="k: LWPR models in the queue; each lives k ticks"),
    "label_delay": Spec(int, 1, 100, doc="H: ticks of stick input averaged into a hindsight label"),
    "sigma_u": Spec(
        float,
        0.0,
        2.0,
        lo_open=True,
        doc="width of the hindsight label around the mean stick [stick]",
    ),
    "train_samples": Spec(
        int, 2, 200, doc="S: training candidates per tick (stratified draw + own action)"
    ),
    "lwpr_init_d": Spec(
        float, 0.0, 1e6, lo_open=True, doc="init_D of new receptive fields (times identity)"
    ),
    "lwpr_init_alpha": Spec(
        float, 0.0, 1e6, lo_open=True, doc="learning rate of the distance metric"
    ),
    "lwpr_init_lambda": Spec(float, 0.5, 1.0, doc="initial forgetting factor"),
    "lwpr_final_lambda": Spec(float, 0.5, 1.0, doc="final forgetting factor"),
    "lwpr_tau_lambda": Spec(float, 0.0, 1.0, doc="forgetting schedule constant"),
    "lwpr_w_gen": Spec(
        float, 0.0, 1.0, lo_open=True, doc="activation below which a new field is created"
    ),
    "lwpr_w_prune": Spec(
        float, 0.0, 1.0, lo_open=True, doc="activation above which overlapping fields are pruned"
    ),
    "lwpr_max_rfs": Spec(int, 1, 10000, doc="receptive-field cap per queued model"),
    "lwpr_update_d": Spec(bool, doc="learn the distance metric"),
    "conf_cap": Spec(
        float, 0.0, 10.0, lo_open=True, doc="cap on the predicted reward's confidence (std)"
    ),
    # belief and available set (section 5)
    "beta": Spec(float, 0.0, 1000.0, doc="Boltzmann rationality; 0 = prior only (nothing learned)"),
    "prior": Spec(
        "choice", choices=("gaussian", "uniform"), doc="motion prior around the last selection"
    ),
    "prior_std": Spec(
        float, 0.0, 2.0, lo_open=True, doc="std of the Gaussian motion prior [stick]"
    ),
    "eps": Spec(float, 0.0, 1.0, doc="floor of the importance weights"),
    "n_available": Spec(int, 0, 100000, doc="primitives drawn into the available set; 0 = N"),
    # LWPR kernel backend (intent/lwpr_kernel.py; same models to rounding)
    "lwpr_backend": Spec(
        "choice",
        choices=("numba", "numpy"),
        doc="LWPR backend: compiled (numba; numpy if it is unavailable) or the numpy reference",
    ),
    # predictive belief (intent.predictive)
    "belief_model": Spec(
        "choice",
        choices=("predictive", "reward"),
        doc="predictive (prior on the predicted intention, learned width) or reward (Eq. 2)",
    ),
    "predict_rate_gain": Spec(
        float, 0.0, 2.0, doc="gain of the residual on the predicted intention's rate"
    ),
    "predict_std": Spec(
        float, 0.0, 2.0, lo_open=True, doc="prior std around the prediction at noise_ref [stick]"
    ),
    "predict_std_min": Spec(float, 0.0, 2.0, lo_open=True, doc="narrowest prior std [stick]"),
    "predict_std_max": Spec(float, 0.0, 10.0, lo_open=True, doc="widest prior std [stick]"),
    "predict_noise_power": Spec(
        float, 0.0, 4.0, doc="exponent of noise_ref / learned noise in the prior std; 0 = fixed"
    ),
    "predict_tail": Spec(
        float, 0.0, 0.5, doc="uniform share of the belief, so a stick far off is followed"
    ),
    "noise_ref": Spec(
        float, 0.0, 1.0, lo_open=True, doc="stick noise std at which the prior std is predict_std"
    ),
    "noise_window": Spec(
        int, 1, 100, doc="half-window of the zero-phase hindsight smoothing [ticks]"
    ),
    "noise_queue_length": Spec(
        int, 1, 1000, doc="LWPR models of the noise queue; each lives this many ticks"
    ),
    "noise_init_d": Spec(
        float, 0.0, 1e6, lo_open=True, doc="init_D of the noise queue's receptive fields"
    ),
    # learned centre of the predictive belief (intent.centre)
    "predict_centre": Spec(
        "choice",
        choices=("learned", "extrapolated"),
        doc="prior centre: the learned predictor (RLS on hindsight) or the extrapolation only",
    ),
    "centre_taps": Spec(int, 1, 64, doc="past raw sticks the learned centre reads"),
    "centre_forgetting": Spec(
        float, 0.9, 1.0, hi_open=True, doc="RLS forgetting factor (memory 1/(1-lambda) ticks)"
    ),
    "centre_label_sigma": Spec(
        float, 0.0, 50.0, lo_open=True, doc="std of the zero-phase hindsight label [ticks]"
    ),
    "centre_smoothness": Spec(
        float, 0.0, 1e6, doc="weight of the centre's squared second difference in its fit"
    ),
    "centre_width": Spec(
        "choice",
        choices=("noise", "error", "ratio"),
        doc="prior width: from the learned stick noise, the centre's learned error, or both",
    ),
    "centre_width_scale": Spec(
        float,
        0.0,
        100.0,
        lo_open=True,
        doc="prior std per learned error std (centre_width error, ratio)",
    ),
    # the one "how much assistance" knob (docs/evaluation.md, "The strength knob")
    "strength_knob": Spec(
        bool,
        doc="assist_strength sets the prior width and the extrapolation's gain together "
        "(False: predict_std and centre_width_scale, the engine without the knob)",
    ),
    "assist_strength": Spec(
        float, 0.0, 1.0, doc="how much assistance: 0 = raw input, 1 = the heaviest smoothing"
    ),
    "knob_rate_gain": Spec(
        float, 0.0, 2.0, doc="largest rate gain under the knob; 0 = no extrapolation (an LPF)"
    ),
    "knob_centre_ramp": Spec(
        float, 0.0, 1.0, doc="|stick| below which the knob's gain ramps to 1 before the centre"
    ),
    "strength_adapt": Spec(
        bool, doc="learn this pilot's strength online under the knob (intent.strength)"
    ),
    "strength_forgetting": Spec(
        float, 0.9, 1.0, hi_open=True, doc="forgetting of the strength bank's errors per tick"
    ),
    "strength_warmup": Spec(
        int, 0, 100000, doc="hindsight labels before the learned strength replaces the knob's"
    ),
    "strength_tau_s": Spec(
        float, 0.0, 100.0, doc="time constant with which the strength follows its choice [s]"
    ),
    # route memory (intent.route_memory): where this pilot went from here on earlier passes
    "memory_enabled": Spec(
        bool, doc="remember the route: earlier passes move the belief's centre (predictive belief)"
    ),
    "memory_radius_m": Spec(
        float, 0.0, 10.0, lo_open=True, doc="remembered samples within this distance match [m]"
    ),
    "memory_heading_tol_rad": Spec(
        float, 0.0, math.pi, lo_open=True, doc="and within this heading difference [rad]"
    ),
    "memory_lookahead_m": Spec(
        float, 0.0, 10.0, lo_open=True, doc="window ahead whose shape the suggestion follows [m]"
    ),
    "memory_spacing_m": Spec(
        float, 0.0, 1.0, lo_open=True, doc="flown distance between two remembered samples [m]"
    ),
    "memory_max_samples": Spec(
        int, 16, 1000000, doc="samples the memory holds; the newest replaces the oldest"
    ),
    "memory_exclude_s": Spec(
        float, 0.0, 3600.0, doc="samples younger than this (the current pass) never match [s]"
    ),
    "memory_half_life_s": Spec(
        float, 0.0, 1e6, lo_open=True, doc="a pass's weight halves with this age [s]"
    ),
    "memory_min_passes": Spec(
        float, 1.0, 100.0, doc="matching passes (faded) that give full confidence"
    ),
    "memory_spread": Spec(
        float, 0.0, 2.0, lo_open=True, doc="spread of the passes' suggestions halving it [stick]"
    ),
    "memory_yaw": Spec(
        "choice",
        choices=("shape", "stick"),
        doc="yaw suggestion: the route's shape ahead, or the yaw sticks flown over it",
    ),
    "memory_track_m": Spec(
        float, 0.0, 10.0, doc="length of the return to the remembered route [m]; 0 = shape only"
    ),
    "memory_agree": Spec(
        float, 0.0, 2.0, lo_open=True, doc="stick off the remembered sticks that mutes it [stick]"
    ),
    "memory_agree_tau_s": Spec(
        float, 0.0, 10.0, doc="time constant of that disagreement's forgetting mean [s]"
    ),
    "memory_pull": Spec(
        float, 0.0, 1.0, doc="share of the way to the suggestion the centre moves at weight 1"
    ),
    "memory_narrow": Spec(
        float, 0.0, 0.95, doc="share by which the prior narrows around it at weight 1"
    ),
}


@dataclass(frozen=True)
class EngineConfig:
    """All parameters of the intent engine; frozen, validated against ``ENGINE_SPECS``."""

    rate_hz: float = 50.0
    horizon_s: float = 1.0
    n_poses: int = 10
    n_primitives: int = 101
    speed_levels: int = 11
    climb_levels: int = 11
    speed_max_m_s: float = 1.0
    yaw_rate_max_rad_s: float = 2.0
    climb_rate_max_m_s: float = 1.0
    adapt: str = "yaw"
    selector: str = "posterior"
    sigma_sel: float = 0.05
    centre_band: float = 0.0
    hold_ticks: int = 3
    hold_tolerance: float = 0.02
    hold_band: float = 0.04
    window: int = 10
    bases: str = "signed"
    candidate_input: bool = False
    speed_floor: float = 0.05
    queue_length: int = 10
    label_delay: int = 5
    sigma_u: float = 0.05
    train_samples: int = 12
    lwpr_init_d: float = 25.0
    lwpr_init_alpha: float = 50.0
    lwpr_init_lambda: float = 0.95
    lwpr_final_lambda: float = 0.999
    lwpr_tau_lambda: float = 0.99
    lwpr_w_gen: float = 0.2
    lwpr_w_prune: float = 1.0
    lwpr_max_rfs: int = 200
    lwpr_update_d: bool = True
    conf_cap: float = 0.5
    beta: float = 8.0
    prior: str = "gaussian"
    prior_std: float = 0.02
    eps: float = 0.05
    n_available: int = 0
    lwpr_backend: str = "numba"
    belief_model: str = "predictive"
    predict_rate_gain: float = 0.01
    predict_std: float = 0.025
    predict_std_min: float = 0.005
    predict_std_max: float = 0.5
    predict_noise_power: float = 1.0
    predict_tail: float = 0.0
    noise_ref: float = 0.014
    noise_window: int = 5
    noise_queue_length: int = 150
    noise_init_d: float = 1.0
    predict_centre: str = "learned"
    centre_taps: int = 16
    centre_forgetting: float = 0.995
    centre_label_sigma: float = 3.0
    centre_smoothness: float = 1000.0
    centre_width: str = "error"
    centre_width_scale: float = 0.5
    strength_knob: bool = False
    assist_strength: float = 0.5
    knob_rate_gain: float = 0.0
    knob_centre_ramp: float = 0.1
    strength_adapt: bool = False
    strength_forgetting: float = 0.998
    strength_warmup: int = 100
    strength_tau_s: float = 2.0
    memory_enabled: bool = False
    memory_radius_m: float = 0.35
    memory_heading_tol_rad: float = 1.0
    memory_lookahead_m: float = 0.6
    memory_spacing_m: float = 0.05
    memory_max_samples: int = 4096
    memory_exclude_s: float = 4.0
    memory_half_life_s: float = 900.0
    memory_min_passes: float = 1.0
    memory_spread: float = 0.15
    memory_yaw: str = "shape"
    memory_track_m: float = 0.5
    memory_agree: float = 0.35
    memory_agree_tau_s: float = 0.1
    memory_pull: float = 0.9
    memory_narrow: float = 0.0

    def __post_init__(self) -> None:
        values = validate(ENGINE_SPECS, dataclasses.asdict(self), where="engine.")
        for name in ("n_primitives", "speed_levels", "climb_levels"):
            if values[name] % 2 == 0:
                raise bad_value(
                    f"engine.{name}",
                    values[name],
                    "an odd integer (so that the zero action is a member)",
                )
        if values["memory_enabled"] and values["belief_model"] != "predictive":
            raise ValueError(
                "engine.memory_enabled=True is not allowed with engine.belief_model="
                f"{values['belief_model']!r}: expected belief_model 'predictive' (the memory "
                "moves the predictive belief's centre)"
            )
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> EngineConfig:
        """Build from a plain mapping (a config file section); unknown keys raise ValueError."""
        values = validate(ENGINE_SPECS, dict(d), where="engine.")
        return cls(**values)

    def to_mapping(self) -> dict[str, Any]:
        """Plain dict of every parameter, the inverse of ``from_mapping``."""
        return dataclasses.asdict(self)

    @property
    def adapted_dims(self) -> tuple[int, ...]:
        """Indices of the adapted dimensions (each has its own dense set, queue and belief)."""
        return (0, 1, 2) if self.adapt == "all" else (YAW,)

    @property
    def available_count(self) -> int:
        """Number of draws into the available set (``n_available``, or N when it is 0)."""
        return self.n_available or self.n_primitives

    @property
    def scale(self) -> tuple[float, float, float]:
        """Physical value at full stick, per dimension: (m/s, rad/s, normalised climb = 1)."""
        return (self.speed_max_m_s, self.yaw_rate_max_rad_s, 1.0)
