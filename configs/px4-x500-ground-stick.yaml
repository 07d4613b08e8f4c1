# Field deployment with the stick at the ground station: a PX4 X500-class quadrotor, companion
# computer on TELEM2, the pilot's joystick on QGroundControl, which sends it as MANUAL_CONTROL
# over the telemetry radio; PX4 forwards it to the companion (docs/ground-stick.md:
# MAV_<n>_FORWARD = 1 on the radio's and the companion's MAVLink instances,
# COM_RC_IN_MODE = 0 so that PX4 itself ignores the joystick, QGC throttle mode "full range").
# Run as `teleopd run --config /etc/teleopd/teleopd.yaml` (see systemd/teleopd.service).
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
  source: mavlink        # the ground station's MANUAL_CONTROL, forwarded by PX4
  gcs_system_id: 255     # QGroundControl's MAVLink system id ...
  gcs_component_id: 190  # ... and component; any other sender is dropped and counted
  mavlink_stale_s: 0.25  # older than this: stale (flown as the last value, buttons released)
  mavlink_lost_s: 0.5    # no message this long: input loss (hover, then control.input_loss_s)
  mavlink_z_range: auto  # QGC's throttle 0..1000, centre 500, as PX4 reads it
  # deadzone and expo as on USB (no calibration file: QGC calibrates; invert is not used)
  speed: {deadzone: 0.05, expo: 0.2}
  yaw: {deadzone: 0.05, expo: 0.3}
  climb: {deadzone: 0.08, expo: 0.0}
  engage_button: 0       # bits of MANUAL_CONTROL buttons: QGC's button 0, with no QGC action
  assist_button: 1
  arm_button: -1         # arming from the stick is off; arm with the RC transmitter
log:
  dir: /var/lib/teleopd/flightlogs
  max_file_mb: 64.0
  max_files: 200
engine:
  speed_max_m_s: 2.0
  yaw_rate_max_rad_s: 1.5
setpoints:
  # PX4 reads the thrust field as normalised collective thrust: always collective on PX4.
  thrust_mode: collective
  # Starting value of the online hover-thrust estimate (refined in flight, logged as
  # hover_thrust_est): the airframe's MPC_THR_HOVER, or its hover throttle from a log.
  hover_thrust: 0.38
  # Collective envelope: thrust_min keeps the motors spinning (above PX4's idle),
  # thrust_max leaves headroom for attitude control; widen only with a known-strong airframe.
  thrust_min: 0.1
  thrust_max: 0.9
  # Tilt and speed envelope: at most the airframe's MPC_TILTMAX_AIR (rad) and below
  # MPC_XY_VEL_MAX; the speed is also capped by engine.speed_max_m_s.
  max_tilt_rad: 0.5
  max_speed_m_s: 3.0
  # Climb rate at full climb stick (m/s): below MPC_Z_VEL_MAX_UP / _DN.
  max_climb_rate_m_s: 1.0
  # Attitude loop (1/s): 5 suits a 0.08 s rate-loop delay; lower it (3-4) on an airframe with
  # a slower rate response (larger props), raise it only with a faster one.
  attitude_p_gain_1_s: 5.0
  # Speed loop: P (1/s), I (1/s^2) and the drag feed-forward (1/s, the airframe's linear drag
  # per kg; 0.2 is conservative, the integral makes up the rest). The integral is clamped to
  # speed_integral_max_m_s2 (about g tan(max tilt) / 2) and frozen while the tilt limit bites.
  speed_p_gain_1_s: 1.0
  speed_i_gain_1_s2: 1.0
  lateral_speed_p_gain_1_s: 1.0
  lateral_speed_i_gain_1_s2: 1.0
  drag_ff_1_s: 0.2
  speed_integral_max_m_s2: 3.0
  # Height hold (collective only): P on the height error (1/s) into the vertical-speed loop
  # (P 1/s, I 1/s^2, integral clamp m/s^2); height_error_max_m bounds how far the held height
  # may lead the vehicle. Keep climb_p above height_p (inner loop faster than the outer).
  height_p_gain_1_s: 1.0
  climb_p_gain_1_s: 2.0
  climb_i_gain_1_s2: 1.0
  climb_integral_max_m_s2: 2.0
  height_error_max_m: 1.0
  # Time constant (s) of the online hover-thrust estimate; 0 turns it off (then hover_thrust
  # must be right). 2 s follows a battery sagging; longer for a noisy accelerometer.
  hover_estimate_tau_s: 2.0
link:
  system_id: 1          # the vehicle's MAV_SYS_ID: PX4 forwards to where it hears it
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
