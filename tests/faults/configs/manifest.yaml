# The broken-config corpus: file -> a text the error must contain (the key path) and why it is broken.
auto_engage_int.yaml:
  expect: control.auto_engage
  why: int for a bool
binary_garbage.yaml:
  expect: not UTF-8
  why: binary garbage, not UTF-8
comments_only.yaml:
  expect: is empty
  why: only comments
control_null.yaml:
  expect: control
  why: required section is null
control_unknown_key.yaml:
  expect: control.rate
  why: unknown key
deadline_over_period.yaml:
  expect: control.deadline_ms
  why: deadline longer than a 20 ms tick
empty.yaml:
  expect: is empty
  why: an empty file
engine_beta.yaml:
  expect: engine.beta
  why: negative beta
engine_list.yaml:
  expect: engine
  why: a list where a mapping belongs
engine_rate_mismatch.yaml:
  expect: engine.rate_hz
  why: engine rate differs from the control rate
engine_unknown.yaml:
  expect: engine.bogus
  why: unknown engine key
faults_negative.yaml:
  expect: "config key faults: a lab-only hook"
  why: a fault hook in a field config
joystick_axis_range.yaml:
  expect: joystick.yaw.axis
  why: axis index out of range
joystick_axis_scalar.yaml:
  expect: joystick.speed
  why: scalar where a mapping belongs
joystick_axis_unknown.yaml:
  expect: joystick.yaw.exponent
  why: unknown nested key
joystick_deadzone.yaml:
  expect: joystick.yaw.deadzone
  why: deadzone too large
joystick_device_negative.yaml:
  expect: joystick.device
  why: negative index
link_heartbeat_zero.yaml:
  expect: link.heartbeat_timeout_s
  why: zero timeout
link_unknown.yaml:
  expect: link.retries
  why: unknown key
link_url_scheme.yaml:
  expect: link.url
  why: not a MAVSDK URL
log_dir_empty.yaml:
  expect: log.dir
  why: empty path
log_enabled_null.yaml:
  expect: log.enabled
  why: null bool
log_max_files.yaml:
  expect: log.max_files
  why: zero files
missing_engine.yaml:
  expect: engine
  why: required section engine missing
missing_link.yaml:
  expect: link
  why: required section link missing
nul_bytes.yaml:
  expect: not valid YAML
  why: NUL bytes in the text
python_tag.yaml:
  expect: not valid YAML
  why: a python object tag (safe_load refuses)
rate_bool.yaml:
  expect: control.rate_hz
  why: a bool is not a number
rate_nan.yaml:
  expect: control.rate_hz
  why: NaN
rate_overflow.yaml:
  expect: control.rate_hz
  why: 1e400 is inf
rate_range.yaml:
  expect: control.rate_hz
  why: out of range
rate_string.yaml:
  expect: control.rate_hz
  why: wrong type
setpoints_hover_above_max.yaml:
  expect: setpoints.hover_thrust
  why: hover thrust outside [thrust_min, thrust_max]
setpoints_mode.yaml:
  expect: setpoints.thrust_mode
  why: not a choice
setpoints_unknown.yaml:
  expect: setpoints.max_rate
  why: unknown setpoint key
sim_autopilot.yaml:
  expect: sim.autopilot
  why: not a choice
stall_under_period.yaml:
  expect: control.stall_ms
  why: stall timeout not above one tick
syntax_tab_indent.yaml:
  expect: not valid YAML
  why: tab indentation
syntax_unclosed.yaml:
  expect: not valid YAML
  why: unclosed flow mapping
top_list.yaml:
  expect: top level must be a mapping
  why: top level is a list
top_scalar.yaml:
  expect: top level must be a mapping
  why: top level is a scalar
unknown_section.yaml:
  expect: contrl
  why: misspelt section
worker_misses_float.yaml:
  expect: worker.restart_after_misses
  why: non-integer for an int
worker_mode.yaml:
  expect: worker.mode
  why: not a choice
