# Field deployment: a PX4 X500-class quadrotor, companion computer on the TELEM2 serial port
# (or PX4's UDP output on the companion's Ethernet), USB gamepad on the companion computer.
# Run as `teleopd run --config /etc/teleopd/px4-x500.yaml` (see systemd/teleopd.service).
control:
  rate_hz: 50.0
  deadline_ms: 15.0
  stall_ms: 200.0
  input_loss_s: 1.0
  link_loss_s: 1.0
  realtime_priority: 10
worker:
  mode: process
joystick:
  device: 0            # or the stick's exact name, or its SDL GUID (see `teleopd joysticks`)
  mapping: auto        # SDL GameController mapping when SDL knows the pad
  speed: {axis: 3, invert: true, deadzone: 0.05, expo: 0.2}
  yaw: {axis: 0, invert: false, deadzone: 0.05, expo: 0.3}
  climb: {axis: 1, invert: true, deadzone: 0.08, expo: 0.0}
  engage_button: 0
  assist_button: 1
  arm_button: -1       # arming from the stick is off; arm with the RC transmitter
  calibration_file: /var/lib/teleopd/joystick-calibration.json
log:
  dir: /var/lib/teleopd/flightlogs
  max_file_mb: 64.0
  max_files: 200
engine:
  speed_max_m_s: 2.0
  yaw_rate_max_rad_s: 1.5
setpoints:
  thrust_mode: collective
  hover_thrust: 0.38    # PX4 MPC_THR_HOVER of the airframe
  max_tilt_rad: 0.5
  max_speed_m_s: 3.0
link:
  url: serial:///dev/ttyAMA0:921600
  connect_timeout_s: 30.0
  heartbeat_timeout_s: 1.2
# Ground-station texts: the daemon's STATUSTEXTs (engaged, released, stick lost, ...) reach
# QGroundControl only if PX4 forwards this companion link: set MAV_<n>_FORWARD=1 on the MAVLink
# instance of the companion's port (TELEM2) and on the ground link's instance (the radio, TELEM1):
# PX4 forwards only between instances that both have it, and it is off by default.
gcs:
  status_text: true
  min_severity: info
  rate_limit_s: 1.0
