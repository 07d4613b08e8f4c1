# Pilot profiles as YAML: every field of sim.pilot.PilotProfile, starting from a built-in
# profile. Use one as the `pilot:` section of an experiment config. Values are the
# built-in `novice` profile written out (sources in the sim/pilot.py docstring).
novice:
  profile: novice
  speed_m_s: 0.5
  reaction_delay_s: 0.25     # McRuer & Jex 1967: effective delay 0.1-0.3 s
  neuromuscular_lag_s: 0.12  # precision model: T_N about 0.1 s
  preview_s: 0.9             # look-ahead time of the pursuit point
  min_lookahead_m: 0.3
  steering_gain: 1.0
  lead_s: 0.3                # crossover-model lead equalisation of the sluggish yaw response
  refractory_s: 0.3          # intermittent control: Craik 1947, Gawthrop et al. 2011
  revise_threshold: 0.06
  max_hold_s: 0.6
  correction_gain_sd: 0.3    # over/under-corrections (log-normal gain)
  noise_floor: 0.015
  sdn_gain: 0.12             # Harris & Wolpert 1998: noise std grows with the command
  noise_bandwidth_hz: 2.0
  tremor_rms: 0.01           # physiological tremor 8-12 Hz
  tremor_hz: 10.0
  stick_resolution: 0.0078125  # 8-bit stick
  altitude_gain_1_m: 1.0
# More pilots for the populations (configs/population.yaml), built in too (the
# sources are in sim/pilot.py's PROFILES). Each is written as the novice plus what differs.
shaky:        # a strong, slower tremor (essential tremor, 4-8 Hz)
  profile: novice
  tremor_rms: 0.04
  tremor_hz: 6.0
hurried:      # speed bought with accuracy (Fitts 1954; Harris & Wolpert 1998)
  profile: novice
  speed_m_s: 0.6
  reaction_delay_s: 0.2
  neuromuscular_lag_s: 0.1
  preview_s: 0.8
  refractory_s: 0.2
  revise_threshold: 0.05
  correction_gain_sd: 0.35
  noise_floor: 0.012
  sdn_gain: 0.15
cautious:     # slow and careful: long preview, small and frequent corrections
  profile: novice
  speed_m_s: 0.35
  reaction_delay_s: 0.22
  neuromuscular_lag_s: 0.1
  preview_s: 1.3
  refractory_s: 0.25
  revise_threshold: 0.03
  correction_gain_sd: 0.2
  noise_floor: 0.012
  sdn_gain: 0.1
  tremor_rms: 0.008
lapsing:      # lapses of attention: a long delay, long holds, coarse corrections
  profile: novice
  reaction_delay_s: 0.35
  refractory_s: 0.5
  revise_threshold: 0.1
  max_hold_s: 1.2
  tremor_rms: 0.012
