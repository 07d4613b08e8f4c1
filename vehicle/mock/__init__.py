"""vehicle.mock: a pymavlink MAVLink 2 autopilot that imitates PX4 (and ArduCopter).

Public API: ``MockAutopilot(MockConfig(...))`` (thread, real clock; see runner.py),
``MockConfig``/``FaultConfig`` (config.py), ``SetpointRecord``/``ReceivedSetpoint``
(record.py), ``MockProcess`` (process.py: the same mock in a child process, for
measurements that must not share the GIL with the link). The flavours
``Px4Autopilot``/``ArduCopterAutopilot`` can also be stepped on a simulated clock without
sockets (core.py; ``tests.support.mock_autopilot.SimulatedMock``).
"""

from vehicle.mock.config import FaultConfig, MockConfig
from vehicle.mock.record import ReceivedSetpoint, SetpointRecord
from vehicle.mock.runner import MockAutopilot

__all__ = ["FaultConfig", "MockAutopilot", "MockConfig", "ReceivedSetpoint", "SetpointRecord"]
