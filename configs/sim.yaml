# The embedded default of `teleopd sim` (and `make sim`): the mock PX4 vehicle on UDP loopback,
# a simulated pilot flying the lemniscate, the inference worker in its own process.
# Every key is documented in configs/default.yaml; keys left out take those defaults.
control:
  rate_hz: 50.0
  deadline_ms: 15.0
  stall_ms: 200.0
  input_loss_s: 1.0
  auto_engage: false
worker:
  mode: process
joystick:
  device: 0
  mapping: auto
log:
  dir: out/flightlogs
  max_file_mb: 64.0
  max_files: 50
engine:
  # 9 speed levels over +-speed_max_m_s (1.0): steps of 0.25 m/s, so the simulated pilot's
  # 0.5 m/s is a level (the default 11 gives 0.4 and 0.6, and the pilot flew 0.4)
  speed_levels: 9
setpoints:
  thrust_mode: collective
link:
  # `teleopd sim` replaces the url with the mock's (or --external URL)
  url: udpin://127.0.0.1:14540
  connect_timeout_s: 15.0
  # the simulator's ground truth (PX4 SIH, ArduCopter SITL, the mock) for the simulated pilot,
  # the summary and the flight log's truth_* columns; the daemon flies on the estimate alone
  truth_rate_hz: 50.0
sim:
  duration_s: 60.0
  autopilot: px4
  pilot_profile: expert
  path: lemniscate
  seed: 1
  takeoff_alt_m: 3.0
