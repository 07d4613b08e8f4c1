"""vehicle: arc -> setpoint conversion and dynamics (pure), the MAVSDK link and the mock autopilot (edges)."""
