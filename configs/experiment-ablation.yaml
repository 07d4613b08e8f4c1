# Which part of the intent engine does what: one engine key changed per condition,
# lemniscate, novice pilot, 5 paired trials (docs/evaluation.md).
#   teleopd experiment --config configs/experiment-ablation.yaml --json
experiment:
  trials: 5
  path: {name: lemniscate}
  pilot: {profile: novice}
  engine: {speed_max_m_s: 1.25}
  conditions: [raw, adaptive, adaptive_prior001, adaptive_prior004, adaptive_uniform_prior]
  condition_defs:
    adaptive_prior001: {engine: {prior_std: 0.01}}
    adaptive_prior004: {engine: {prior_std: 0.04}}
    adaptive_uniform_prior: {engine: {prior: uniform}}
