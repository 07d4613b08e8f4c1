"""vehicle: arc -> setpoint conversion and dynamics (pure).

The MAVSDK link and the mock autopilot live at the edges.
"""
