"""MockProcess: the mock in a child process answers controls and read-outs and stops cleanly."""

from __future__ import annotations

import pytest

from tests.support.mock_autopilot import mock_config
from vehicle.mock.process import MockProcess


def test_child_mock_forwards_controls_and_readouts() -> None:
    with MockProcess(mock_config("px4")) as mock:
        assert mock.client_url.startswith("udpin://127.0.0.1:")
        assert 0.3 < mock.hover_thrust < 0.7
        assert mock.get("flight_mode") == "HOLD" and mock.get("armed") is False
        mock.call("set_param", "COM_OF_LOSS_T", 2.0)
        assert mock.call("param", "COM_OF_LOSS_T") == 2.0
        assert mock.setpoints_received() == []
        with pytest.raises(ValueError, match="control must be one of"):
            mock.call("shutdown")
        with pytest.raises(RuntimeError, match="unknown parameter"):
            mock.call("set_param", "NO_SUCH", 1.0)
        assert mock.get("running") is True
    assert mock.stop() == ""
