# broken on purpose: required section is null
control: null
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
