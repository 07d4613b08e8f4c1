# `teleopd sim --config configs/sim-adapt-all.yaml`: the embedded sim (configs/sim.yaml) with the
# engine adapting all three axes: speed, yaw rate and climb each with its own dense
# set, queue and belief. The simulated pilot flies the 3-D climbing figure-eight, so it carries
# intent on speed (slowing into the tips) and on height (the lobes' height sine) as well as yaw.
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
  adapt: all
setpoints:
  thrust_mode: collective
link:
  # `teleopd sim` replaces the url with the mock's (or --external URL)
  url: udpin://127.0.0.1:14540
  connect_timeout_s: 15.0
sim:
  duration_s: 60.0
  autopilot: px4
  pilot_profile: expert
  path: climbing_lemniscate
  seed: 1
  takeoff_alt_m: 3.0
