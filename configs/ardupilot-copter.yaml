# Field deployment: an ArduCopter quadrotor in GUIDED (offboard) mode over the companion's serial
# port. Set GUID_OPTIONS bit 3 on the autopilot to make thrust a collective; otherwise keep
# thrust_mode climb_rate (ArduCopter reads the thrust field as a climb-rate demand, 0.5 = hold).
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
  device: 0
  mapping: auto
  engage_button: 0
  assist_button: 1
  arm_button: -1
log:
  dir: /var/lib/teleopd/flightlogs
  max_files: 200
engine:
  speed_max_m_s: 2.0
setpoints:
  thrust_mode: climb_rate
  hover_thrust: 0.36
  climb_rate_up_max_m_s: 2.5     # WPNAV_SPEED_UP / 100
  climb_rate_down_max_m_s: 1.5   # WPNAV_SPEED_DN / 100
link:
  url: serial:///dev/ttyAMA0:921600
  connect_timeout_s: 60.0        # the EKF takes tens of seconds after boot
# Ground-station texts: the daemon's STATUSTEXTs (engaged, released, stick lost, ...) reach
# Mission Planner / QGroundControl through ArduPilot, which routes MAVLink between its links by
# default (keep SERIALn_PROTOCOL=2 on the companion's port; no MAVLink option blocks forwarding).
gcs:
  status_text: true
  min_severity: info
  rate_limit_s: 1.0
