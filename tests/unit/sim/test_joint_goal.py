"""robot_sim's joint-goal path (calibration poses): synchronous joint motion at the speed limits, then hold;
bad goals are refused and the arm holds still; a twist command cancels the goal."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_common.errors import InputError
from hrc_tool.robot import jaco2
from hrc_tool.sim.arm import ArmController, ArmParams

Q0 = np.radians([168.8, 184.3, 73.5, -23.5, 82.0, 145.3])


def no_jacobian(q: np.ndarray) -> np.ndarray:
    raise AssertionError("the joint-goal path must not use the Jacobian")


def test_joint_goal_is_reached_with_all_joints_arriving_together():
    arm = ArmController(ArmParams(), Q0, no_jacobian)
    goal = Q0 + np.radians([18.0, -9.0, 0.0, 24.0, 0.0, -12.0])
    arm.set_joint_goal(goal)
    dt = arm.params.dt_s
    limits = np.asarray(jaco2.JACO2.joint_speed_limit_radps)
    # slowest joint: joint 1 (18 deg at 36 deg/s) and joint 4 (24 deg at 48 deg/s) both need 0.5 s = 50 steps
    for steps in range(50):
        s = arm.step(steps * dt)
        assert np.all(np.abs(s.qdot_radps) <= limits + 1e-9)
        # straight line in joint space: the remaining motion stays parallel to the whole
        rest = goal - s.q
        assert np.allclose(rest, (goal - Q0) * (np.max(np.abs(rest)) / np.radians(24.0)), atol=1e-9)
    assert np.max(np.abs(arm.q - goal)) < 1e-12       # there after 0.5 s (up to rounding)
    np.testing.assert_array_equal(arm.step(0.5).q, goal)   # the last, rounding-sized step lands exactly
    hold = arm.step(0.5 + dt)
    np.testing.assert_array_equal(hold.q, goal)
    assert not np.any(hold.qdot_radps) and hold.hold_reason == "joint_goal"


def test_stop_holds_the_arm_on_its_way():
    arm = ArmController(ArmParams(), Q0, no_jacobian)
    arm.set_joint_goal(Q0 + 0.2)
    s = arm.step(0.0, stop=True)
    np.testing.assert_array_equal(s.q, Q0)
    assert s.hold_reason == "stop"


@pytest.mark.parametrize(("goal", "message"), [
    (np.r_[Q0[:5], np.nan], r"expected 6 finite joint positions"),
    (Q0[:4], r"expected 6 finite joint positions"),
    (np.r_[Q0[0], np.radians(10.0), Q0[2:]], r"outside the joint limits"),
])
def test_bad_joint_goal_is_refused_and_the_arm_holds(goal, message):
    arm = ArmController(ArmParams(), Q0, no_jacobian)
    arm.set_joint_goal(Q0 + 0.1)
    with pytest.raises(InputError, match=message):
        arm.set_joint_goal(goal)
    assert arm.joint_goal is None
    s = arm.step(0.0)
    np.testing.assert_array_equal(s.q, Q0)          # the earlier goal is dropped too: no motion at all


def test_a_twist_cancels_the_joint_goal(tmp_path):
    arm = ArmController(ArmParams(), Q0, lambda q: jaco2.jacobian(q))
    arm.set_joint_goal(Q0 + 0.1)
    arm.set_command(0.0, [0.0] * 6)
    assert arm.joint_goal is None
    s = arm.step(0.0)
    np.testing.assert_array_equal(s.q, Q0)
