# teleopd experiment --population: courses x pilots x seed streams, each set with the sweeps
# (sim/population.py). Every (course, pilot, stream) is one set: the experiment of
# configs/experiment.yaml flown with --sweep: 45 conditions x 2 trials x 32 sets = 2880 trials,
# about 8 min of CPU on this machine when idle; --jobs spreads it over the cores. Run:
#   nice -n 10 teleopd experiment --population configs/population.yaml --json > pop.json
# None of these courses or pilots was chosen by looking at how any engine does on them.
population:
  trials: 2               # per set; trial i of a stream s uses seed s + i (pilot and engine)
  seed_streams: [0, 1000] # two independent streams of every course and pilot
  # laps: 1               # laps per trial (closed courses; open ones fly one)
  # carry_state: false    # one engine (and filter) carried through a set's trials
  courses:                # path sections (sim/paths.py)
    lemniscate_1_1: {name: lemniscate, a_m: 1.1}            # the paper's figure, a size up
    rounded_square: {name: rounded_square, side_m: 1.8, corner_radius_m: 0.45}
    random_1: {name: random_course, seed: 1, length_m: 6.0, curvature_1_m: 2.0}
    random_2: {name: random_course, seed: 2, length_m: 6.0, curvature_1_m: 2.5, turn_length_m: 0.8}
  pilots: [novice, fatigued, shaky, hurried]   # sim/pilot.py profiles (configs/pilots.yaml)
  engine:                 # intent.config.EngineConfig keys
    speed_max_m_s: 1.25
    yaw_rate_max_rad_s: 2.0
  conditions: [raw, adaptive, prior_only]      # raw is always flown: every ratio is to it
  # sweep: {...}          # the filters' grid (default: sim.experiment.DEFAULT_SWEEP)
