"""Robot stop: the cases of the paper's rule (stop when no possible goal, or only the human's likely WP with P > P^T)."""

import dataclasses

import pytest

from hrc_tool.tool.robot_stop import decide_stop


def test_no_possible_goal_stops():
    assert decide_stop((), [0.25, 0.25, 0.25, 0.25]).stop


def test_only_goal_is_where_the_human_works_stops():
    decision = decide_stop((2,), [0.02, 0.02, 0.94, 0.02])
    assert decision.stop and "WP 2" in decision.reason


def test_only_goal_elsewhere_moves():
    assert not decide_stop((1,), [0.02, 0.02, 0.94, 0.02]).stop


def test_only_goal_likely_but_below_threshold_moves():
    assert not decide_stop((2,), [0.1, 0.05, 0.8, 0.05]).stop


def test_two_goals_one_under_the_human_moves():
    assert not decide_stop((1, 2), [0.02, 0.02, 0.94, 0.02]).stop


def test_threshold_is_a_parameter():
    assert decide_stop((2,), [0.1, 0.05, 0.8, 0.05], threshold=0.7).stop


def test_probability_exactly_at_threshold_does_not_stop():
    # The rule: stop needs P > P^T; P == P^T (0.9 both, the same float) moves on.
    assert not decide_stop((2,), [0.05, 0.05, 0.9, 0.0], threshold=0.9).stop
    assert decide_stop((2,), [0.05, 0.0, 0.95, 0.0], threshold=0.9).stop


def test_two_goals_the_first_under_the_human_moves():
    # Only a single possible goal can be "the human's": with two, the robot has somewhere else to go,
    # whichever of them is listed first.
    assert not decide_stop((2, 1), [0.02, 0.02, 0.94, 0.02]).stop


def test_the_decision_is_immutable():
    decision = decide_stop((), [0.5, 0.5])
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'stop'"):
        decision.stop = False  # type: ignore[misc]


def test_only_goal_on_a_later_wp_than_the_humans_moves():
    assert not decide_stop((3,), [0.02, 0.02, 0.94, 0.02]).stop
