# teleopd configuration: every key, at its default, with what it means and what is allowed.
# Generated from the tables in daemon/config.py, intent/config.py, vehicle/setpoints.py and
# vehicle/link.py (tests/daemon/test_config.py checks it stays in sync).
# Sections control, worker, joystick, log, engine, setpoints and link are required in every
# config file (keys inside a section default as below); sim and gcs are optional.

control:
  # control tick rate; setpoints are sent once per tick; a finite number in [10, 200]
  rate_hz: 50.0
  # the next available set must be ready this long after the tick started, else the tick flies raw (counted); a finite number in [1, 100]
  deadline_ms: 15.0
  # the independent watchdog thread commands hover and stops offboard if no tick for this long; a finite number in [20, 5000]
  stall_ms: 200.0
  # after this long without a joystick in offboard, offboard is stopped so the autopilot's failsafe takes over (hover meanwhile); a finite number in [0, 30]
  input_loss_s: 1.0
  # no telemetry from the autopilot for this long (or the link says lost) is link loss (FAILSAFE); a finite number in [0.1, 30]
  link_loss_s: 1.0
  # every axis within this of 0 (after shaping) counts as a centred stick for engaging; a finite number in [0, 0.5]
  centre_tolerance: 0.05
  # engage offboard without a button press once READY and centred (sim only); true or false
  auto_engage: false
  # offboard engages only on a settled vehicle: ground speed at most this (a press on a drifting vehicle waits for it, up to engage_wait_s); a finite number in [0, 10]
  engage_max_speed_m_s: 0.2
  # offboard engages only on a settled vehicle: every body rate at most this; a finite number in [0, 10]
  engage_max_rate_rad_s: 0.2
  # the vehicle must stay within the engage limits this long before offboard engages; a finite number in [0, 30]
  engage_settle_s: 0.5
  # an engage press on an unsettled vehicle waits this long for it to settle, then is refused (press again); a finite number in [0, 120]
  engage_wait_s: 20.0
  # a tick starting this late is counted as lagging and logged; a finite number in [0.1, 1000]
  lag_warn_ms: 5.0
  # SCHED_FIFO priority for the control loop if allowed (0 = leave the scheduler alone); an integer in [0, 99]
  realtime_priority: 0

worker:
  # where observe_and_prepare runs: its own process (default), a thread, or inline in the loop; one of 'process', 'thread', 'inline'
  mode: process
  # a worker whose answer is this many ticks overdue is considered hung and restarted; an integer in [2, 10000]
  restart_after_misses: 50
  # wait this long before starting a replacement worker; a finite number in [0, 30]
  restart_backoff_s: 0.5
  # seed of the intent engine (deterministic given the seed); an integer in [0, 2.14748e+09]
  seed: 0

joystick:
  # where the stick comes from: usb (a stick on this computer, through SDL) or mavlink (the ground station's MANUAL_CONTROL, forwarded by the autopilot; README 'The stick at the ground station'); one of 'usb', 'mavlink'
  source: usb
  # which stick: SDL index, exact name, or SDL GUID; an index (an integer >= 0) or a name
  device: 0
  # auto: SDL GameController mapping if SDL knows the stick, else raw axes; one of 'auto', 'gamecontroller', 'raw'
  mapping: auto
  speed:
    # SDL axis index (raw joystick) or SDL GameController axis (0 leftx, 1 lefty, 2 rightx, 3 righty, 4/5 triggers); an integer in [0, 15]
    axis: 3
    # flip the sign after calibration (SDL reports stick-forward as negative); true or false
    invert: true
    # PX4-style deadzone: |x| below it reads 0, the rest is rescaled to reach 1 at full deflection; a finite number in [0, 0.5]
    deadzone: 0.05
    # PX4 expo e in (1-e)x + e x^3: 0 linear, 1 fully cubic; a finite number in [0, 1]
    expo: 0.0
  yaw:
    # SDL axis index (raw joystick) or SDL GameController axis (0 leftx, 1 lefty, 2 rightx, 3 righty, 4/5 triggers); an integer in [0, 15]
    axis: 0
    # flip the sign after calibration (SDL reports stick-forward as negative); true or false
    invert: false
    # PX4-style deadzone: |x| below it reads 0, the rest is rescaled to reach 1 at full deflection; a finite number in [0, 0.5]
    deadzone: 0.05
    # PX4 expo e in (1-e)x + e x^3: 0 linear, 1 fully cubic; a finite number in [0, 1]
    expo: 0.0
  climb:
    # SDL axis index (raw joystick) or SDL GameController axis (0 leftx, 1 lefty, 2 rightx, 3 righty, 4/5 triggers); an integer in [0, 15]
    axis: 1
    # flip the sign after calibration (SDL reports stick-forward as negative); true or false
    invert: true
    # PX4-style deadzone: |x| below it reads 0, the rest is rescaled to reach 1 at full deflection; a finite number in [0, 0.5]
    deadzone: 0.05
    # PX4 expo e in (1-e)x + e x^3: 0 linear, 1 fully cubic; a finite number in [0, 1]
    expo: 0.0
  # hold to engage offboard, hold again to disengage (-1 none); usb: the SDL button, mavlink: the bit of MANUAL_CONTROL buttons (0-15) and buttons2 (16-31); an integer in [-1, 31]
  engage_button: 0
  # press to toggle assistance on/off (-1 none); an integer in [-1, 31]
  assist_button: 1
  # hold to arm/disarm (-1 = off, the default); an integer in [-1, 31]
  arm_button: -1
  # how long the engage button must be held; a finite number in [0, 5]
  engage_hold_s: 0.5
  # how long the arm button must be held; a finite number in [0, 5]
  arm_hold_s: 1.0
  # JSON file written by `teleopd joysticks --calibrate` (centre and range per axis); a non-empty string or null
  calibration_file: null
  # source mavlink: the ground station whose MANUAL_CONTROL counts (MAVLink system id; QGroundControl's is 255); other senders are dropped and counted; an integer in [1, 255]
  gcs_system_id: 255
  # source mavlink: the ground station's component id (QGroundControl: 190); 0 = any component of gcs_system_id; an integer in [0, 255]
  gcs_component_id: 190
  # source mavlink: the latest MANUAL_CONTROL older than this is stale (counted; the last value is still flown, buttons read released); a finite number in [0.02, 5]
  mavlink_stale_s: 0.25
  # source mavlink: no MANUAL_CONTROL for this long is input loss (hover at once, offboard stopped after control.input_loss_s); more than mavlink_stale_s; a finite number in [0.04, 10]
  mavlink_lost_s: 0.5
  # source mavlink: the throttle (z) range: zero_to_1000 (centre 500: QGroundControl's full-range throttle, as PX4 and ArduCopter read it), symmetric (-1000..1000, centre 0), auto = zero_to_1000; one of 'auto', 'zero_to_1000', 'symmetric'
  mavlink_z_range: auto

log:
  # write a flight log (one gzip CSV per flight); true or false
  enabled: true
  # directory for flight logs (created 0750; files 0640); a non-empty string
  dir: flightlogs
  # rotate to a new file of the same flight past this size; a finite number in [0.01, 4096]
  max_file_mb: 64.0
  # keep at most this many log files; the oldest are deleted; an integer in [1, 100000]
  max_files: 50
  # flush a complete gzip block every this many ticks (a SIGKILL loses at most one block); an integer in [1, 100000]
  flush_every_ticks: 50

engine:
  # rate_hz is taken from control.rate_hz (set it here only to the same value)
  # arc horizon T_h of a primitive [s]; a finite number in (0, 10]
  horizon_s: 1.0
  # sampled poses P per arc; an integer in [2, 100]
  n_poses: 10
  # dense primitives N per adapted dimension (odd); an integer in [3, 4001]
  n_primitives: 101
  # library levels M of speed when not adapted (odd); an integer in [1, 101]
  speed_levels: 11
  # library levels L of climb when not adapted (odd); an integer in [1, 101]
  climb_levels: 11
  # speed at full stick [m/s]; a finite number in (0, 30]
  speed_max_m_s: 1.0
  # yaw rate at full stick [rad/s]; a finite number in (0, 10]
  yaw_rate_max_rad_s: 2.0
  # climb rate of a full-climb arc [m/s]; a finite number in (0, 10]
  climb_rate_max_m_s: 1.0
  # adapted dimensions: yaw rate only, or all three; one of 'yaw', 'all'
  adapt: yaw
  # how the stick picks a primitive; one of 'posterior', 'nearest'
  selector: posterior
  # stick noise of the posterior selector [stick]; a finite number in (0, 2]
  sigma_sel: 0.05
  # |u| at or below this selects zero (besides half a grid step); a finite number in [0, 0.5]
  centre_band: 0.0
  # ticks of a still stick before its selection is held; 0 = never held; an integer in [0, 1000]
  hold_ticks: 3
  # largest spread of the stick over those ticks that is still [stick]; a finite number in [0, 1]
  hold_tolerance: 0.02
  # a previous selection farther than this from the stick is not held; a finite number in [0, 2]
  hold_band: 0.04
  # window m of past selected primitives; an integer in [1, 200]
  window: 10
  # LWPR inputs: signed offsets or the paper's squares; one of 'signed', 'squared'
  bases: signed
  # append the candidate's own action as a fourth LWPR input; true or false
  candidate_input: false
  # floor of the mean speed in the time basis [stick]; a finite number in (0, 1]
  speed_floor: 0.05
  # k: LWPR models in the queue; each lives k ticks; an integer in [1, 100]
  queue_length: 10
  # H: ticks of stick input averaged into a hindsight label; an integer in [1, 100]
  label_delay: 5
  # width of the hindsight label around the mean stick [stick]; a finite number in (0, 2]
  sigma_u: 0.05
  # S: training candidates per tick (stratified draw + own action); an integer in [2, 200]
  train_samples: 12
  # init_D of new receptive fields (times identity); a finite number in (0, 1e+06]
  lwpr_init_d: 25.0
  # learning rate of the distance metric; a finite number in (0, 1e+06]
  lwpr_init_alpha: 50.0
  # initial forgetting factor; a finite number in [0.5, 1]
  lwpr_init_lambda: 0.95
  # final forgetting factor; a finite number in [0.5, 1]
  lwpr_final_lambda: 0.999
  # forgetting schedule constant; a finite number in [0, 1]
  lwpr_tau_lambda: 0.99
  # activation below which a new field is created; a finite number in (0, 1]
  lwpr_w_gen: 0.2
  # activation above which overlapping fields are pruned; a finite number in (0, 1]
  lwpr_w_prune: 1.0
  # receptive-field cap per queued model; an integer in [1, 10000]
  lwpr_max_rfs: 200
  # learn the distance metric; true or false
  lwpr_update_d: true
  # cap on the predicted reward's confidence (std); a finite number in (0, 10]
  conf_cap: 0.5
  # Boltzmann rationality; 0 = prior only (nothing learned); a finite number in [0, 1000]
  beta: 8.0
  # motion prior around the last selection; one of 'gaussian', 'uniform'
  prior: gaussian
  # std of the Gaussian motion prior [stick]; a finite number in (0, 2]
  prior_std: 0.02
  # floor of the importance weights; a finite number in [0, 1]
  eps: 0.05
  # primitives drawn into the available set; 0 = N; an integer in [0, 100000]
  n_available: 0
  # LWPR backend: compiled (numba; numpy if it is unavailable) or the numpy reference; one of 'numba', 'numpy'
  lwpr_backend: numba
  # predictive (prior on the predicted intention, learned width) or reward (Eq. 2); one of 'predictive', 'reward'
  belief_model: predictive
  # gain of the residual on the predicted intention's rate; a finite number in [0, 2]
  predict_rate_gain: 0.01
  # prior std around the prediction at noise_ref [stick]; a finite number in (0, 2]
  predict_std: 0.025
  # narrowest prior std [stick]; a finite number in (0, 2]
  predict_std_min: 0.005
  # widest prior std [stick]; a finite number in (0, 10]
  predict_std_max: 0.5
  # exponent of noise_ref / learned noise in the prior std; 0 = fixed; a finite number in [0, 4]
  predict_noise_power: 1.0
  # uniform share of the belief, so a stick far off is followed; a finite number in [0, 0.5]
  predict_tail: 0.0
  # stick noise std at which the prior std is predict_std; a finite number in (0, 1]
  noise_ref: 0.014
  # half-window of the zero-phase hindsight smoothing [ticks]; an integer in [1, 100]
  noise_window: 5
  # LWPR models of the noise queue; each lives this many ticks; an integer in [1, 1000]
  noise_queue_length: 150
  # init_D of the noise queue's receptive fields; a finite number in (0, 1e+06]
  noise_init_d: 1.0
  # prior centre: the learned predictor (RLS on hindsight) or the extrapolation only; one of 'learned', 'extrapolated'
  predict_centre: learned
  # past raw sticks the learned centre reads; an integer in [1, 64]
  centre_taps: 16
  # RLS forgetting factor (memory 1/(1-lambda) ticks); a finite number in [0.9, 1)
  centre_forgetting: 0.995
  # std of the zero-phase hindsight label [ticks]; a finite number in (0, 50]
  centre_label_sigma: 3.0
  # weight of the centre's squared second difference in its fit; a finite number in [0, 1e+06]
  centre_smoothness: 1000.0
  # prior width: from the learned stick noise, the centre's learned error, or both; one of 'noise', 'error', 'ratio'
  centre_width: error
  # prior std per learned error std (centre_width error, ratio); a finite number in (0, 100]
  centre_width_scale: 0.5
  # assist_strength sets the prior width and the extrapolation's gain together (False: predict_std and centre_width_scale, the engine without the knob); true or false
  strength_knob: false
  # how much assistance: 0 = raw input, 1 = the heaviest smoothing; a finite number in [0, 1]
  assist_strength: 0.5
  # largest rate gain under the knob; 0 = no extrapolation (an LPF); a finite number in [0, 2]
  knob_rate_gain: 0.0
  # |stick| below which the knob's gain ramps to 1 before the centre; a finite number in [0, 1]
  knob_centre_ramp: 0.1
  # learn this pilot's strength online under the knob (intent.strength); true or false
  strength_adapt: false
  # forgetting of the strength bank's errors per tick; a finite number in [0.9, 1)
  strength_forgetting: 0.998
  # hindsight labels before the learned strength replaces the knob's; an integer in [0, 100000]
  strength_warmup: 100
  # time constant with which the strength follows its choice [s]; a finite number in [0, 100]
  strength_tau_s: 2.0
  # remember the route: earlier passes move the belief's centre (predictive belief); true or false
  memory_enabled: false
  # remembered samples within this distance match [m]; a finite number in (0, 10]
  memory_radius_m: 0.35
  # and within this heading difference [rad]; a finite number in (0, 3.14159]
  memory_heading_tol_rad: 1.0
  # window ahead whose shape the suggestion follows [m]; a finite number in (0, 10]
  memory_lookahead_m: 0.6
  # flown distance between two remembered samples [m]; a finite number in (0, 1]
  memory_spacing_m: 0.05
  # samples the memory holds; the newest replaces the oldest; an integer in [16, 1e+06]
  memory_max_samples: 4096
  # samples younger than this (the current pass) never match [s]; a finite number in [0, 3600]
  memory_exclude_s: 4.0
  # a pass's weight halves with this age [s]; a finite number in (0, 1e+06]
  memory_half_life_s: 900.0
  # matching passes (faded) that give full confidence; a finite number in [1, 100]
  memory_min_passes: 1.0
  # spread of the passes' suggestions halving it [stick]; a finite number in (0, 2]
  memory_spread: 0.15
  # yaw suggestion: the route's shape ahead, or the yaw sticks flown over it; one of 'shape', 'stick'
  memory_yaw: shape
  # length of the return to the remembered route [m]; 0 = shape only; a finite number in [0, 10]
  memory_track_m: 0.5
  # stick off the remembered sticks that mutes it [stick]; a finite number in (0, 2]
  memory_agree: 0.35
  # time constant of that disagreement's forgetting mean [s]; a finite number in [0, 10]
  memory_agree_tau_s: 0.1
  # share of the way to the suggestion the centre moves at weight 1; a finite number in [0, 1]
  memory_pull: 0.9
  # share by which the prior narrows around it at weight 1; a finite number in [0, 0.95]
  memory_narrow: 0.0

setpoints:
  # one of 'collective', 'climb_rate'
  thrust_mode: collective
  # a finite number in [0.05, 0.95]
  hover_thrust: 0.49
  # a finite number in [0, 1]
  thrust_min: 0.1
  # a finite number in [0, 1]
  thrust_max: 0.9
  # a finite number in [0.05, 20]
  max_roll_rate_rad_s: 3.0
  # a finite number in [0.05, 20]
  max_pitch_rate_rad_s: 3.0
  # a finite number in [0.05, 20]
  max_yaw_rate_rad_s: 2.5
  # a finite number in [0.01, 1.2]
  max_tilt_rad: 0.6108652381980153
  # a finite number in [0, 30]
  max_speed_m_s: 5.0
  # a finite number in [0, 10]
  max_climb_rate_m_s: 1.0
  # a finite number in [0.1, 10]
  climb_rate_up_max_m_s: 2.5
  # a finite number in [0.1, 10]
  climb_rate_down_max_m_s: 1.5
  # a finite number in [0, 50]
  attitude_p_gain_1_s: 5.0
  # a finite number in [0, 20]
  speed_p_gain_1_s: 2.0
  # a finite number in [0, 20]
  lateral_speed_p_gain_1_s: 2.0
  # a finite number in [0, 20]
  climb_p_gain_1_s: 2.0
  # a finite number in [0, 10]
  drag_ff_1_s: 1.0
  # a finite number in [0, 20]
  speed_i_gain_1_s2: 1.0
  # a finite number in [0, 20]
  lateral_speed_i_gain_1_s2: 1.0
  # a finite number in [0, 10]
  speed_integral_max_m_s2: 3.0
  # a finite number in [0, 10]
  height_p_gain_1_s: 1.0
  # a finite number in [0, 20]
  climb_i_gain_1_s2: 1.0
  # a finite number in [0, 10]
  climb_integral_max_m_s2: 2.0
  # a finite number in [0, 20]
  height_error_max_m: 1.0
  # a finite number in [0, 60]
  hover_estimate_tau_s: 2.0

link:
  # MAVSDK connection URL
  url: udpin://127.0.0.1:14540
  # a finite number in [0.1, 600]
  connect_timeout_s: 10.0
  # a finite number in [0.2, 30]
  heartbeat_timeout_s: 1.2
  # a finite number in [0.05, 30]
  message_timeout_s: 0.5
  # a finite number in [1, 250]
  telemetry_rate_hz: 50.0
  # a finite number in [0.2, 50]
  status_rate_hz: 5.0
  # a finite number in [0.5, 600]
  reconnect_after_s: 3.0
  # a finite number in [0.5, 120]
  command_timeout_s: 10.0
  # one of 'daemon', 'mavsdk'
  streams: daemon
  # an integer in [1, 255]
  system_id: 1
  # a finite number in [0, 250]
  truth_rate_hz: 0.0

sim:
  # length of `teleopd sim` in seconds; a finite number in [1, 86400]
  duration_s: 60.0
  # flavour of the mock autopilot; one of 'px4', 'ardupilot'
  autopilot: px4
  # simulated pilot profile (sim/pilot.py); a non-empty string
  pilot_profile: expert
  # reference path the simulated pilot flies (sim/paths.py); a non-empty string
  path: lemniscate
  # seed of the simulated pilot; an integer in [0, 2.14748e+09]
  seed: 1
  # take-off altitude before offboard is engaged; a finite number in [0.5, 100]
  takeoff_alt_m: 5.0

gcs:
  # send the daemon's state changes to the ground station as STATUSTEXT; true or false
  status_text: true
  # least severe MAV_SEVERITY that is sent; one of 'debug', 'info', 'notice', 'warning', 'error', 'critical', 'alert', 'emergency'
  min_severity: info
  # at most one text per condition (engage, assist, stick, ...) per this many seconds; a finite number in [0.1, 600]
  rate_limit_s: 1.0
  # a run of deadline misses (ticks flown raw while assisted) this long is announced; a finite number in [0.02, 600]
  raw_fallback_s: 0.5
