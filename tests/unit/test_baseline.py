"""Algorithm 2 baseline core: the fixed sequence, waiting for announced completions, the tool's twist and limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_common.geometry import quat_from_rpy
from hrc_tool.baseline.fixed_order import BaselineCore, BaselineInputs, BaselineParams, FreeWpRule, fixed_order
from hrc_tool.tool.policy import PolicyParams, TwistPolicy

CONFIG = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config"
DOWN = quat_from_rpy(np.pi, 0.0, 0.0)
TABLE1 = (1, 3, 2, 1)   # robot, free, human, robot
GOALS = [(np.array([[0.45, y, 0.21]]), np.array([DOWN])) for y in (-0.3, -0.1, 0.1, 0.3)]
HOME = (np.array([0.30, 0.0, 0.35]), DOWN)


def started(params: BaselineParams | None = None) -> BaselineCore:
    core = BaselineCore(params or BaselineParams())
    core.step(0.0, BaselineInputs(goal_poses=GOALS, constraints=TABLE1, ee_pose=HOME))
    return core


def test_fixed_order_puts_human_constraints_first_then_scene_order() -> None:
    assert fixed_order(TABLE1) == (2, 0, 1, 3)
    assert fixed_order((3, 3, 3)) == (0, 1, 2)
    assert fixed_order(TABLE1, (3, 2, 1, 0)) == (3, 2, 1, 0)
    with pytest.raises(InputError, match=r"baseline order \[0, 1, 1, 3\] is not a permutation of the 4 WPs"):
        fixed_order(TABLE1, (0, 1, 1, 3))


def test_human_constraint_wp_first_then_waits_for_each_announced_completion() -> None:
    core = started()
    out = core.step(0.01, BaselineInputs(ee_pose=HOME))
    assert (out.next_wp, out.target_wp, out.possible, out.reason, out.waiting) == (2, 2, (2,), "", "")
    assert not out.stop and np.linalg.norm(out.twist[:3]) > 0.19   # far away: the cruise speed
    out = core.step(3.0, BaselineInputs(goal_done=[2], ee_pose=HOME))
    # Next is WP 0 (robot constraint): blocked until the human's task on it is announced done.
    assert (out.next_wp, out.target_wp, out.possible) == (0, -1, ())
    assert not np.any(out.twist) and "WP 0" in out.reason
    out = core.step(4.0, BaselineInputs(task_done=[1], ee_pose=HOME))   # WP 1 announced: the order stays fixed
    assert (out.next_wp, out.target_wp) == (0, -1)
    out = core.step(5.0, BaselineInputs(task_done=[0], ee_pose=HOME))
    assert (out.target_wp, out.possible) == (0, (0,)) and out.constraints.tolist() == [3, 3, 2, 1]
    out = core.step(8.0, BaselineInputs(goal_done=[0], ee_pose=HOME))
    assert out.target_wp == 1                                        # WP 1 was announced before
    core.step(9.0, BaselineInputs(goal_done=[1], task_done=[3], ee_pose=HOME))
    out = core.step(12.0, BaselineInputs(goal_done=[3], ee_pose=HOME))
    assert out.all_done and out.next_wp == -1 and not np.any(out.twist) and out.violations == 0


def test_immediate_rule_goes_to_a_free_wp_without_waiting() -> None:
    core = started(BaselineParams(free_wp_rule="immediate"))
    out = core.step(3.0, BaselineInputs(goal_done=[2], ee_pose=HOME))
    assert out.next_wp == 0 and out.target_wp == -1               # WP 0 still waits (robot constraint)
    core = started(BaselineParams(order=(1, 0, 2, 3), free_wp_rule=FreeWpRule.IMMEDIATE))
    assert core.step(0.01, BaselineInputs(ee_pose=HOME)).target_wp == 1


def test_twist_is_the_tools_single_target_descent_with_the_same_limits() -> None:
    core = started()
    ee = (np.array([0.40, 0.12, 0.30]), quat_from_rpy(np.pi, 0.0, 0.3))
    out = core.step(0.05, BaselineInputs(ee_pose=ee))
    policy = TwistPolicy(PolicyParams())
    # The tool with the whole belief on a WP other than the target, and only the target possible: one target.
    tool = policy.compute(ee[0], ee[1], np.array([1.0, 0.0, 0.0, 0.0]), [2], GOALS)
    assert np.allclose(out.twist, tool.twist, atol=1e-12)


def test_the_baseline_config_has_the_tools_twist_values() -> None:
    base = yaml.safe_load((CONFIG / "baseline.yaml").read_text())["baseline"]
    tool = yaml.safe_load((CONFIG / "tool.yaml").read_text())["robot_twist"]
    shared = ("translation_switch_m", "rotation_switch_rad", "translation_cost", "rotation_cost", "cruise_linear_mps",
              "cruise_angular_radps", "max_linear_mps", "max_angular_radps", "ee_pose_timeout_s", "rate_hz")
    for key in shared:
        assert base[key] == pytest.approx(tool[key]), key
    BaselineParams.from_config(base)
    with pytest.raises(ValueError, match="nonsense"):
        BaselineParams.from_config({**base, "nonsense": 1})


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3), st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5))
def test_twist_never_exceeds_the_limits(xyz: list[float], yaw: float, tilt: float) -> None:
    core = started()
    out = core.step(0.05, BaselineInputs(ee_pose=(np.array(xyz), quat_from_rpy(np.pi + tilt, 0.0, yaw))))
    assert np.linalg.norm(out.twist[:3]) <= 0.2 + 1e-9 and np.linalg.norm(out.twist[3:]) <= 1.07 + 1e-9


def test_missing_or_stale_inputs_zero_the_twist_and_say_what_is_missing() -> None:
    core = BaselineCore(BaselineParams())
    out = core.step(0.0, BaselineInputs(ee_pose=HOME))
    assert out.waiting == "no workpieces/constraints yet" and not np.any(out.twist)
    out = core.step(0.1, BaselineInputs(constraints=TABLE1, ee_pose=HOME))
    assert "goal poses" in out.waiting and not np.any(out.twist)
    out = core.step(0.2, BaselineInputs(goal_poses=GOALS, ee_pose=HOME))
    assert out.waiting == "" and out.target_wp == 2
    out = core.step(0.5, BaselineInputs())                        # EE pose 0.3 s old > 0.2 s
    assert "robot/ee_pose stale" in out.waiting and out.target_wp == -1 and not np.any(out.twist)


def test_bad_inputs_are_refused_and_violations_counted() -> None:
    core = started()
    out = core.step(0.1, BaselineInputs(goal_done=[7], task_done=[-1], constraints=(1, 9),
                                        ee_pose=(np.array([np.nan, 0, 0]), DOWN)))
    assert len(out.errors) == 4 and out.waiting == "" and out.target_wp == 2   # all refused, the rest kept
    out = core.step(0.15, BaselineInputs(goal_done=[0], ee_pose=HOME))   # WP 0 photographed before the human's task
    assert out.violations == 1 and "violation 1" in out.errors[0] and out.done[0]
    # A latched constraints message sent again keeps the progress.
    out = core.step(0.2, BaselineInputs(constraints=TABLE1, ee_pose=HOME))
    assert out.done[0] and out.violations == 1


def test_events_before_the_task_definition_are_kept() -> None:
    core = BaselineCore(BaselineParams())
    core.step(0.0, BaselineInputs(task_done=[0], goal_done=[2]))
    out = core.step(0.1, BaselineInputs(constraints=TABLE1, goal_poses=GOALS, ee_pose=HOME))
    assert out.done.tolist() == [False, False, True, False] and out.target_wp == 0 and out.violations == 0


# --- the paper's Algorithm 2 (config/baseline_paper.yaml): scene order, a free WP at once ---------------

ROW6 = (1, 3, 2, 2, 1, 3)   # robot, free, human, human, robot, free


def paper() -> BaselineParams:
    return BaselineParams.from_config(yaml.safe_load((CONFIG / "baseline_paper.yaml").read_text())["baseline"])


def test_scene_sequence_is_the_wp_numbers_whatever_the_constraints() -> None:
    assert fixed_order(TABLE1, sequence="scene") == (0, 1, 2, 3)
    assert fixed_order(ROW6, sequence="scene") == (0, 1, 2, 3, 4, 5)
    assert fixed_order(ROW6) == (2, 3, 0, 1, 4, 5)             # the planned variant, for contrast
    assert fixed_order(ROW6, (5, 4, 3, 2, 1, 0), "scene") == (5, 4, 3, 2, 1, 0)   # an explicit order wins
    with pytest.raises(ValueError, match="sequence must be one of"):
        BaselineParams(sequence="random")
    p = paper()
    assert (p.sequence, p.free_wp_rule) == ("scene", "immediate")


def test_paper_baseline_on_table1_waits_at_wp1_then_goes_on_in_wp_order() -> None:
    """A hand-made timeline: the human does WP 2 (free) first, then WP 1; the robot waits at WP 1 (robot
    constraint) through both, then photographs 1, 2 (already free to go), 3 (goes first), 4 after its announcement."""
    core = started(paper())
    out = core.step(0.01, BaselineInputs(ee_pose=HOME))
    assert (out.next_wp, out.target_wp, out.possible) == (0, -1, ()) and not np.any(out.twist)
    assert out.reason == "waiting for the announced completion of the human task on WP 0"
    out = core.step(14.0, BaselineInputs(task_done=[1], ee_pose=HOME))   # the free WP's announcement changes nothing
    assert (out.next_wp, out.target_wp) == (0, -1)
    out = core.step(33.0, BaselineInputs(task_done=[0], ee_pose=HOME))
    assert (out.next_wp, out.target_wp, out.possible) == (0, 0, (0,)) and np.linalg.norm(out.twist[:3]) > 0.19
    out = core.step(36.0, BaselineInputs(goal_done=[0], ee_pose=HOME))
    assert (out.next_wp, out.target_wp) == (1, 1)
    out = core.step(39.0, BaselineInputs(goal_done=[1], ee_pose=HOME))
    assert (out.next_wp, out.target_wp) == (2, 2)                      # human constraint: the robot goes first
    out = core.step(42.0, BaselineInputs(goal_done=[2], ee_pose=HOME))
    assert (out.next_wp, out.target_wp) == (3, -1) and "WP 3" in out.reason   # robot constraint: waits
    out = core.step(60.0, BaselineInputs(task_done=[3], ee_pose=HOME))
    assert out.target_wp == 3
    out = core.step(63.0, BaselineInputs(goal_done=[3], task_done=[2], ee_pose=HOME))
    assert out.all_done and out.violations == 0


def test_paper_baseline_goes_to_a_free_wp_at_once_while_the_human_works_on_it() -> None:
    """Row6-like codes reordered so that a free WP comes first: the robot goes to it at once, with no
    announcement (the participant gives way); the planned variant with after_human waits instead."""
    codes = (3, 1, 2)
    goals = GOALS[:3]
    core = BaselineCore(paper())
    out = core.step(0.0, BaselineInputs(goal_poses=goals, constraints=codes, ee_pose=HOME))
    assert (out.next_wp, out.target_wp, out.possible, out.reason) == (0, 0, (0,), "")
    core = BaselineCore(BaselineParams(sequence="scene"))            # after_human on the same free WP
    out = core.step(0.0, BaselineInputs(goal_poses=goals, constraints=codes, ee_pose=HOME))
    assert (out.next_wp, out.target_wp, out.possible) == (0, -1, ())


def test_paper_baseline_moves_as_the_paper_profile() -> None:
    base = yaml.safe_load((CONFIG / "baseline_paper.yaml").read_text())["baseline"]
    tool = yaml.safe_load((CONFIG / "tool_paper.yaml").read_text())["robot_twist"]
    for key in ("translation_switch_m", "rotation_switch_rad", "translation_cost", "rotation_cost", "cruise_linear_mps",
                "cruise_angular_radps", "max_linear_mps", "max_angular_radps", "ee_pose_timeout_s", "rate_hz"):
        assert base[key] == pytest.approx(tool[key]), key
