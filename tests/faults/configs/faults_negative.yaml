# broken on purpose: a fault hook (lab-only) in a field config
control:
  rate_hz: 50.0
  deadline_ms: 15.0
  stall_ms: 200.0
  input_loss_s: 1.0
worker:
  mode: inline
joystick:
  device: 0
  mapping: auto
  yaw:
    axis: 0
    deadzone: 0.05
log:
  dir: flightlogs-never-created
  max_files: 5
engine: {}
setpoints:
  thrust_mode: collective
link:
  url: udpout://127.0.0.1:14599
  connect_timeout_s: 2.0
faults:
  loop_stall_ms: -5.0
