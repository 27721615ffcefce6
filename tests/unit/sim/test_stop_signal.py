"""robot_sim's view of /robot/stop (hrc_tool.sim.robot_action.StopSignal): fresh, stale, never received."""

import pytest

from hrc_tool.sim.robot_action import StopSignal


def test_none_received_moves_a_fresh_value_is_obeyed_a_stale_one_holds_still():
    signal = StopSignal(0.5)
    assert signal.state(3.0) == (False, "")            # no stop source (Algorithm 2): the twist decides
    signal.set(10.0, False)
    assert signal.state(10.5) == (False, "")           # 0.5 s old: not older than the timeout
    stop, why = signal.state(10.625)                   # the source went silent with "go": hold still
    assert stop and why == "robot/stop stale (0.62 s old > 0.5 s)"
    signal.set(11.0, False)
    assert signal.state(11.25) == (False, "")          # fresh again: moves
    signal.set(12.0, True)
    assert signal.state(12.25) == (True, "")
    assert signal.state(20.0)[0]                       # a stale "stop" still stops


def test_the_timeout_must_be_positive():
    with pytest.raises(ValueError, match="stop_timeout_s must be > 0"):
        StopSignal(0.0)
