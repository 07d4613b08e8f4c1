# A small population for the tests (tests/sim/test_population.py): 2 courses x 2 pilots x
# 1 seed stream, 2 trials, a small sweep grid. configs/population.yaml is the real one.
population:
  trials: 2
  seed_streams: [0]
  courses:
    circle: {name: circle, radius_m: 0.5}
    random_short: {name: random_course, seed: 3, length_m: 3.0, curvature_1_m: 2.0}
  pilots: [novice, shaky]
  conditions: [raw, adaptive]
  sweep:
    lpf_weight: [0.5, 0.9]
    one_euro_min_cutoff_hz: [1.0]
    one_euro_beta: [0.5]
    alpha_beta_alpha: [0.2]
    alpha_beta_beta: [0.01]
