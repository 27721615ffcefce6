"""TwistStep reuses the policy's result for an EE pose that repeats the last one with the same belief, goals and
goal poses (the arm standing still between two hand samples): the same twist as computing it afresh, and a
recomputation as soon as any of those inputs changes. Every gate (stop, staleness) still applies each cycle."""

from __future__ import annotations

import numpy as np

from hrc_common.geometry import quat_from_rpy
from hrc_tool.tool.core import TwistStep, TwistStepParams
from hrc_tool.tool.policy import PolicyParams, TwistPolicy

DOWN = quat_from_rpy(np.pi, 0.0, 0.0)
WP_XYZ = np.array([[0.40, -0.20, 0.03], [0.45, 0.00, 0.03], [0.50, 0.20, 0.03]])
GOALS = [(np.array([p + [0.0, 0.0, 0.15], p + [0.01, 0.0, 0.16]]), np.array([DOWN, quat_from_rpy(np.pi, 0.0, 0.5)]))
         for p in WP_XYZ]


class CountingPolicy(TwistPolicy):
    calls = 0

    def compute(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        CountingPolicy.calls += 1
        return super().compute(*args, **kwargs)


def _step() -> TwistStep:
    step = TwistStep(TwistStepParams())
    step.policy = CountingPolicy(PolicyParams())
    CountingPolicy.calls = 0
    step.goal_poses_in(0.0, GOALS)
    step.goals_in(0.0, (0, 2))
    step.stop_in(0.0, False)
    return step


def _fresh(ee, belief, possible) -> np.ndarray:
    return TwistPolicy(PolicyParams()).compute(np.asarray(ee, float), DOWN, np.asarray(belief), possible, GOALS).twist


def test_a_repeated_ee_pose_reuses_the_result_and_gives_the_fresh_twist() -> None:
    step = _step()
    ee, belief = [0.30, 0.05, 0.40], [0.2, 0.5, 0.3]
    step.belief_in(0.0, belief, seq=1)
    twists = []
    for k in range(4):                       # the same EE pose four times, as an arm standing still reports it
        step.ee_pose(0.01 * k, list(ee), DOWN)
        out, why = step.cycle(0.01 * k)
        assert why == "" and not out.zero and out.belief_seq == 1
        twists.append(out.twist)
    assert CountingPolicy.calls == 1
    expected = _fresh(ee, belief, (0, 2))
    for twist in twists:
        np.testing.assert_array_equal(twist, expected)
    assert twists[0] is not twists[1]          # no array shared between two outputs


def test_any_changed_input_recomputes() -> None:
    step = _step()
    step.belief_in(0.0, [0.2, 0.5, 0.3], seq=1)
    step.ee_pose(0.0, [0.30, 0.05, 0.40], DOWN)
    step.cycle(0.0)
    step.ee_pose(0.01, [0.30, 0.05, 0.41], DOWN)                 # the arm moved 1 cm
    moved, _ = step.cycle(0.01)
    np.testing.assert_array_equal(moved.twist, _fresh([0.30, 0.05, 0.41], [0.2, 0.5, 0.3], (0, 2)))
    step.belief_in(0.02, [0.7, 0.2, 0.1], seq=2)                 # a new belief, same EE pose
    believed, _ = step.cycle(0.02)
    np.testing.assert_array_equal(believed.twist, _fresh([0.30, 0.05, 0.41], [0.7, 0.2, 0.1], (0, 2)))
    step.goals_in(0.03, (2,))                                    # Algorithm I changed the possible goals
    regoaled, _ = step.cycle(0.03)
    np.testing.assert_array_equal(regoaled.twist, _fresh([0.30, 0.05, 0.41], [0.7, 0.2, 0.1], (2,)))
    step.goal_poses_in(0.04, [(xyz + 0.01, q) for xyz, q in GOALS])  # new goal poses
    step.cycle(0.04)
    assert CountingPolicy.calls == 5


def test_gates_apply_to_a_reused_result() -> None:
    step = _step()
    step.belief_in(0.0, [0.2, 0.5, 0.3], seq=1)
    step.ee_pose(0.0, [0.30, 0.05, 0.40], DOWN)
    assert not step.cycle(0.0)[0].zero
    step.stop_in(0.01, True, "human near")
    step.ee_pose(0.01, [0.30, 0.05, 0.40], DOWN)
    stopped, _ = step.cycle(0.01)
    assert stopped.zero and stopped.reason == "stopped: human near" and not np.any(stopped.twist)
    step.stop_in(0.02, False)
    step.ee_pose(0.02, [0.30, 0.05, 0.40], DOWN)
    stale, _ = step.cycle(0.02 + 0.6)                             # belief older than belief_timeout_s (0.5 s)
    assert stale.zero and "stale" in stale.reason
