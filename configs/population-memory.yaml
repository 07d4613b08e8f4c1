# teleopd experiment --population: the route memory's population (sim/population.py).
# Sessions: 10 trials of one lap in a row per set, every condition's state carried from trial
# to trial (carry_state), so trial 1 is the first lap (view first_lap) and trials 2-10 the
# later ones (view later_laps). 5 courses (4 closed, 1 open) x 4 pilots x 2 seed streams = 40
# sets, each with raw, today's engine (adaptive), the engine with the route memory (memory)
# and the filters' full grid (sim.experiment.DEFAULT_SWEEP, 42 settings): 45 sessions of 10
# trials per set, 18000 trials in all. The courses are short
# (3.5-4.7 m, laps of 7-10 s at the pilots' 0.5 m/s) to keep the run's time down; one seed
# stream (20 sets) took about 35 min of one core at load 2-3. Run:
#   heavy teleopd experiment --population configs/population-memory.yaml --jobs 1 --json
# The courses and pilots were chosen, and their sizes set, before the memory was flown on
# any of them (sized for the run's time and the stick's yaw range only); the pilots are the
# built-in profiles unchanged, the expert among them. Tuning ran on another seed stream.
population:
  trials: 10
  carry_state: true       # one engine (and filter) through a set's 10 trials: a session
  seed_streams: [0, 1000] # two independent streams of every course and pilot
  courses:                # path sections (sim/paths.py)
    lemniscate_0_9: {name: lemniscate, a_m: 0.9}              # the paper's figure-eight
    circle_0_55: {name: circle, radius_m: 0.55}
    rounded_square_1_2: {name: rounded_square, side_m: 1.2, corner_radius_m: 0.35}
    climbing_lemniscate_0_9: {name: climbing_lemniscate, a_m: 0.9, climb_amplitude_m: 0.3}
    slalom_3_5: {name: slalom, length_m: 3.5, amplitude_m: 0.3, n_gates: 3}   # open
  pilots: [expert, novice, shaky, fatigued]   # sim/pilot.py profiles, unchanged
  engine:                 # intent.config.EngineConfig keys (the base of every engine condition)
    speed_max_m_s: 1.25
    yaw_rate_max_rad_s: 2.0
  conditions: [raw, adaptive, memory]          # raw is always flown: every ratio is to it
  condition_defs:
    memory: {engine: {memory_enabled: true}}   # today's engine with the route memory on
