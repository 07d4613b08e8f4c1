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

  # setpoints: {...}    # vehicle.setpoints.SetpointConfig keys
  # dynamics: {...}     # vehicle.dynamics.QuadrotorParams keys
  # estimate: {preset: px4_ekf2}  # fly on PX4 EKF2-like estimate errors (vehicle.estimate; default none)

  conditions: [raw, lpf, one_euro, px4_shaping, adaptive, adaptive_literal, prior_only]
  # your own conditions, usable in the list above:
  condition_defs:
    lpf_half: {filter: lpf, weight: 0.5}
    adaptive_prior_004: {engine: {prior_std: 0.04}}

  sweep:                # used with --sweep
    lpf_weight: [0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95]
    one_euro_min_cutoff_hz: [0.1, 0.3, 1.0, 2.0, 5.0]
    one_euro_beta: [0.0, 0.5, 1.0]
