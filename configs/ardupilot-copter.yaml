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
  # GUID_OPTIONS 0 (ArduCopter's default): climb_rate, ArduCopter holds the height itself.
  # With GUID_OPTIONS bit 3 set: collective, and the height hold and hover estimate below apply.
  thrust_mode: climb_rate
  # Used in collective mode only (the starting value of the online estimate, logged as
  # hover_thrust_est): the autopilot's MOT_THST_HOVER after a few flights.
  hover_thrust: 0.36
  # The climb-rate decoding ArduCopter uses: its WPNAV_SPEED_UP / 100 and WPNAV_SPEED_DN / 100.
  climb_rate_up_max_m_s: 2.5
  climb_rate_down_max_m_s: 1.5
  # Climb rate at full climb stick (m/s): at most the two above.
  max_climb_rate_m_s: 1.0
  # Tilt and speed envelope: below ANGLE_MAX (centidegrees -> rad) and the airframe's safe
  # speed; the speed is also capped by engine.speed_max_m_s.
  max_tilt_rad: 0.5
  max_speed_m_s: 3.0
  # Speed loop: P (1/s; 1 here, 2 on PX4 whose estimate errors need it: docs/vehicle-math.md),
  # I (1/s^2), drag feed-forward (1/s; ArduCopter SITL's linear drag is
  # 0.18-0.35 per kg, a real airframe similar); the integral makes up what the feed-forward
  # misses, clamped to speed_integral_max_m_s2 and frozen while the tilt limit bites.
  speed_p_gain_1_s: 1.0
  speed_i_gain_1_s2: 1.0
  lateral_speed_p_gain_1_s: 1.0
  lateral_speed_i_gain_1_s2: 1.0
  drag_ff_1_s: 0.2
  speed_integral_max_m_s2: 3.0
  # Attitude loop (1/s): ArduCopter's rate loop answers in about 0.03 s, so 5 has margin.
  attitude_p_gain_1_s: 5.0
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
