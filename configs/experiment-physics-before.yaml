# configs/experiment.yaml on the physics and setpoint law from before the PX4 SIH refit (the
# mock's old parameter set and the P + drag feed-forward speed loop without integral, height
# hold or hover estimate): the baseline of docs/history.md's "the physics refit" entry.
# teleopd experiment: the paper's closed-loop lemniscate experiment (sim/experiment.py).
# Every key is optional; unknown keys are errors. Run:
#   teleopd experiment --config configs/experiment.yaml --json --plot out/ [--sweep]
experiment:
  trials: 10            # per condition; trial i uses seed + i for pilot and engine (paired)
  seed: 0
  altitude_m: 2.0       # hold altitude; trials start at the path's start, moving at pilot speed
  timeout_factor: 3.0   # a trial stops at 3x the nominal lap time
  latency_min_step: 0.1 # a step of the pilot's intended yaw stick of at least this counts

  path:
    name: lemniscate    # lemniscate | circle | rounded_square | slalom
    a_m: 0.95           # Bernoulli lemniscate, ~5 m long, tip radius a/3

  pilot:
    profile: novice     # expert | novice | fatigued; any field of sim.pilot.PilotProfile below
    speed_m_s: 0.5      # tips need 1.6 rad/s at 0.5 m/s (intent-model.md section 7)

  engine:               # intent.config.EngineConfig keys; defaults everywhere else
    speed_max_m_s: 1.25 # so that 0.5 m/s is one of the 11 speed levels (stick 0.4)
    yaw_rate_max_rad_s: 2.0

  setpoints:            # the setpoint law before the refit: P + drag feed-forward, no integral, no estimate
    hover_thrust: 0.49
    speed_p_gain_1_s: 1.0           # the default is 2 since the PX4-fidelity change
    lateral_speed_p_gain_1_s: 1.0   # the default is 2 since the PX4-fidelity change
    drag_ff_1_s: 0.2
    speed_i_gain_1_s2: 0.0
    lateral_speed_i_gain_1_s2: 0.0
    height_p_gain_1_s: 0.0
    climb_i_gain_1_s2: 0.0
    hover_estimate_tau_s: 0.0
  dynamics:             # the mock physics before the refit (yaw first-order 0.37 s ~ damping 5, tau 0.037)
    max_thrust_n: 20.0
    drag_n_per_m_s: 0.2
    vertical_drag_n_per_m_s: 0.2
    roll_rate_tau_s: 0.023
    pitch_rate_tau_s: 0.023
    yaw_rate_tau_s: 0.037
    yaw_rate_damping: 5.0
    yaw_rate_gain: 1.0
    rate_delay_s: 0.08
    yaw_rate_delay_s: 0.08
    thrust_time_constant_s: 0.05

  conditions: [raw, lpf, one_euro, px4_shaping, adaptive, adaptive_literal, prior_only]
  # your own conditions, usable in the list above:
  condition_defs:
    lpf_half: {filter: lpf, weight: 0.5}
    adaptive_prior_004: {engine: {prior_std: 0.04}}

  sweep:                # used with --sweep
    lpf_weight: [0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95]
    one_euro_min_cutoff_hz: [0.1, 0.3, 1.0, 2.0, 5.0]
    one_euro_beta: [0.0, 0.5, 1.0]
