# A study: the paper's experiment with a person at the stick (`teleopd study`).
#
#   teleopd study configs/study-example.yaml --participant P01 --index 0
#   teleopd study --resume studies/P01          # after a crash or Ctrl-C
#   teleopd study report studies/P01 studies/P02 -o study-report.html
#
# Every key is optional (the defaults are shown); the table is lab/study/studyfile.py.
# A bad key or value stops the study before anything starts (exit 2), naming the key.

study:
  name: paper-replication   # written to every participant's manifest
  seed: 1                   # randomisation: condition order, engine and pilot seeds

course:
  path: lemniscate          # lemniscate, circle, rounded_square, slalom, climbing_lemniscate, gate_slalom
  params: {a_m: 0.95}       # the course's own parameters (sim/paths.py); a_m 0.95: about 5 m a lap
  laps: 1                   # a trial ends once this many laps are flown ...
  time_limit_s: 60.0        # ... or after this long in offboard
  gates: 4                  # checkpoints drawn across the course; the first is the start line

# Conditions (sim/conditions.py): raw, adaptive, lpf (the paper's w = 0.9), one_euro,
# alpha_beta, px4_shaping, adaptive_literal, prior_only, ... or your own below.
conditions: [raw, adaptive, lpf]
custom_conditions: {}
#  lpf_half: {filter: lpf, weight: 0.5}
#  adaptive_wide_prior: {engine: {prior_std: 0.04}}

trials:
  per_condition: 10         # the paper: 10 trials of each
  practice: 2               # before the counted trials; they cycle through the conditions
  rest_s: 10.0              # rest between trials (a countdown in the window)

order:
  counterbalance: latin     # latin: a balanced Latin square row per participant index; shuffle
  blocking: interleaved     # interleaved: rounds of one trial per condition; blocked

ratings:
  enabled: true             # after each trial: 1-7 "smooth" and "in control"

vehicle:
  autopilot: px4            # the mock autopilot's flavour (px4 or ardupilot)
  takeoff_alt_m: 2.0

daemon:
  config: null              # the daemon config flown (default: the embedded configs/sim.yaml)

pilot:
  profile: expert           # the simulated pilot of --pilot sim: expert, novice, fatigued
