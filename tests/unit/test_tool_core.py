"""ToolCore: the per-cycle rules of the tool (freshness, gating, consistency, restart), hand-computed cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from hrc_common.geometry import quat_from_rpy
from hrc_tool.tool.core import (
    NO_TARGET,
    BeliefOut,
    GoalStep,
    GoalStepParams,
    StopOut,
    StopStep,
    StopStepParams,
    ToolCore,
    ToolInputs,
    ToolParams,
    TwistStep,
    TwistStepParams,
)
from hrc_tool.tool.policy import PolicyParams
from hrc_tool.tool.robot_goals import RobotGoalParams
from hrc_tool.tool.robot_stop import StopRule

CONFIG = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config"
DOWN = quat_from_rpy(np.pi, 0.0, 0.0)
WP_XYZ = np.array([[0.45, -0.3, 0.035], [0.45, -0.1, 0.035], [0.45, 0.1, 0.035], [0.45, 0.3, 0.035]])
GOALS = [(np.array([p + [0.0, 0.0, 0.15]]), np.array([DOWN])) for p in WP_XYZ]
DT = 1.0 / 64.0   # exact in binary: timer sums are exact


def belief(t: float, p: list[float], seq: int = 1) -> BeliefOut:
    probs = np.array(p, dtype=float)
    return BeliefOut(t, probs, int(np.argmax(probs)), seq, False, np.zeros(3))


def statics(constraints=(1, 3, 2, 1), t_min=(1.0, 1.0, 1.0, 1.0)) -> ToolInputs:
    return ToolInputs(workpieces_xyz=WP_XYZ, goal_poses=GOALS, constraints=list(constraints), min_task_time_s=list(t_min),
                      ee_pose=(np.array([0.3, 0.0, 0.4]), DOWN))


def test_both_profiles_load_and_differ_where_documented() -> None:
    default = ToolParams.from_config(yaml.safe_load((CONFIG / "tool.yaml").read_text()))
    paper = ToolParams.from_config(yaml.safe_load((CONFIG / "tool_paper.yaml").read_text()))
    assert default.goal.algorithm.probability_threshold == paper.goal.algorithm.probability_threshold == 0.9
    assert paper.stop.probability_threshold == 0.9 and paper.goal.algorithm.timer_mode == "continuous"
    assert paper.prediction.beta == 10.0 and paper.prediction.time_cost_mps == 0.0 and paper.prediction.cost == "squared"
    assert paper.prediction.filter_window == default.prediction.filter_window == 5
    assert paper.hand_time_source == "receipt"
    assert paper.twist.policy.commit_radius_m == 0.03 and paper.twist.policy.hold_without_target is False
    assert default.prediction.beta == 40.0 and default.prediction.carry_belief and not paper.prediction.carry_belief
    assert default.twist.policy.hold_without_target is True


def test_an_unknown_key_in_a_profile_is_an_error_naming_it() -> None:
    config = yaml.safe_load((CONFIG / "tool.yaml").read_text())
    config["robot_twist"]["max_linear_mps_typo"] = 0.1
    with pytest.raises(ValueError, match="max_linear_mps_typo"):
        ToolParams.from_config(config)
    config = yaml.safe_load((CONFIG / "tool.yaml").read_text())
    config["probability_threshold"] = 1.5
    with pytest.raises(ValueError, match="probability_threshold"):
        ToolParams.from_config(config)


def test_algorithm_i_through_the_core_frees_the_constraint_after_t_min() -> None:
    """P(WP 0) = 0.95 from t = 0; T_min = 1 s; cycles every 1/64 s: the timer starts at the first cycle
    above P^T and exceeds 1 s at the 65th cycle after it (65/64 s > 1 s, 64/64 s is not)."""
    core = ToolCore(ToolParams())
    core.step(0.0, statics())
    frees = []
    for k in range(80):
        t = k * DT
        core.feed_belief(t, belief(t, [0.95, 0.02, 0.02, 0.01]))
        out = core.step(t)
        assert out.goals is not None
        if out.goals.freed:
            frees.append((k, out.goals.freed))
    assert frees == [(65, (0,))]


def test_a_stale_belief_holds_the_timers_and_stops_the_robot() -> None:
    core = ToolCore(ToolParams())
    core.step(0.0, statics())
    for k in range(32):                      # 0.5 s above P^T
        core.feed_belief(k * DT, belief(k * DT, [0.95, 0.02, 0.02, 0.01]))
        core.step(k * DT)
    out = core.step(31 * DT + 0.6)           # no belief for 0.6 s > 0.5 s timeout
    assert out.goals is not None and out.goals.held.startswith("human goal belief stale")
    assert out.goals.timers_s[0] == pytest.approx(31 * DT)
    assert out.stop.stop and "stale" in out.stop.reason
    assert out.twist.zero and not np.any(out.twist.twist)


def test_stop_means_zero_twist_and_the_status_says_so() -> None:
    core = ToolCore(ToolParams())
    core.step(0.0, statics(constraints=(1, 1, 1, 1)))      # nothing possible -> stop
    core.feed_belief(0.01, belief(0.01, [0.25, 0.25, 0.25, 0.25]))
    out = core.step(0.01)
    assert out.stop.stop and out.stop.reason == "no possible robot goal"
    assert out.twist.zero and out.twist.reason == "stopped: no possible robot goal" and out.twist.target_wp == -1
    assert not np.any(out.twist.twist)


def test_no_target_under_the_most_likely_hypothesis_holds_in_the_default_and_moves_in_the_paper_profile() -> None:
    """Only WP 1 possible, P(WP 1) = 0.6: not stopped (P <= P^T), but the most likely hypothesis leaves
    no target. Default: zero twist, status 'no allowed target'. Paper: the 0.4 weight of the other
    hypotheses moves the robot towards WP 1, and the status names WP 1."""
    inputs = statics(constraints=(1, 3, 1, 1))
    results = {}
    for name, hold in (("default", True), ("paper", False)):
        core = ToolCore(ToolParams(twist=TwistStepParams(PolicyParams(hold_without_target=hold))))
        core.step(0.0, inputs)
        core.feed_belief(0.01, belief(0.01, [0.2, 0.6, 0.1, 0.1]))
        results[name] = core.step(0.01)
    d = results["default"]
    assert not d.stop.stop and d.twist.zero and d.twist.reason == NO_TARGET and not np.any(d.twist.twist)
    p = results["paper"]
    assert not p.twist.zero and p.twist.target_wp == 1
    to_wp1 = GOALS[1][0][0] - np.array([0.3, 0.0, 0.4])
    np.testing.assert_allclose(p.twist.twist[:3], 0.4 * 0.2 * to_wp1 / np.linalg.norm(to_wp1), atol=1e-12)


def test_twist_status_and_twist_always_agree() -> None:
    rng = np.random.default_rng(3)
    step = TwistStep(TwistStepParams())
    step.goal_poses_in(0.0, GOALS)
    moving = 0
    for k in range(300):
        t = 0.01 * k
        step.ee_pose(t, rng.uniform([0.2, -0.4, 0.1], [0.6, 0.4, 0.5]), DOWN)
        step.goals_in(t, tuple(int(j) for j in np.flatnonzero(rng.random(4) < 0.5)))
        step.stop_in(t, bool(rng.random() < 0.2), "test")
        step.belief_in(t, rng.dirichlet(np.ones(4)), k)
        out, _ = step.cycle(t)
        assert out.zero == (not np.any(out.twist))
        assert out.zero == bool(out.reason)
        assert (out.target_wp >= 0) == (not out.zero)
        moving += not out.zero
    assert 30 < moving < 270, "both moving and zero twists must occur, or the check is vacuous"


def test_goal_done_before_the_task_definition_is_kept_and_applied() -> None:
    step = GoalStep(GoalStepParams())
    assert step.goal_done(1).accepted is False and step.pending_done == [1]
    step.constraints([1, 3, 2, 1])
    assert step.cycle(0.0) is None           # T_min still missing
    assert step.min_task_time([1.0, 1.0, 1.0, 1.0]) == ""
    out = step.cycle(0.0)
    assert out is not None and out.done.tolist() == [False, True, False, False] and 1 not in out.possible


def test_goal_done_on_a_robot_constraint_wp_is_a_counted_violation_and_still_recorded() -> None:
    step = GoalStep(GoalStepParams())
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0, 1.0, 1.0, 1.0])
    result = step.goal_done(0)
    assert result.violation and result.accepted and "robot constraint" in result.error and step.violations == 1
    assert step.goal_done(0).violation is False            # a repeat is not a second violation
    assert step.goal_done(1).error == ""                    # a free WP is fine
    out = step.cycle(0.0)
    assert out is not None and out.done.tolist() == [True, True, False, False] and out.violations == 1
    assert "out of range" in step.goal_done(7).error


def test_restart_state_is_restored_for_the_same_constraints_only() -> None:
    step = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    step.constraints([1, 3, 2, 1])
    step.min_task_time([0.1, 1.0, 1.0, 1.0])
    for k in range(12):
        step.belief_in(k * DT, [0.97, 0.01, 0.01, 0.01])
        step.cycle(k * DT)
    step.goal_done(1)
    saved = step.saved_state()
    assert saved == {"codes": [1, 3, 2, 1], "done": [1], "freed": [0]}
    again = GoalStep(GoalStepParams())
    again.restore(saved)
    again.constraints([1, 3, 2, 1])
    again.min_task_time([0.1, 1.0, 1.0, 1.0])
    out = again.cycle(0.0)
    assert out is not None and out.constraints.tolist() == [3, 3, 2, 1] and out.done.tolist() == [False, True, False, False]
    other = GoalStep(GoalStepParams())
    other.restore(saved)
    other.constraints([1, 1, 2, 1])
    other.min_task_time([0.1, 1.0, 1.0, 1.0])
    out = other.cycle(0.0)
    assert out is not None and out.constraints.tolist() == [1, 1, 2, 1] and not out.done.any()


def test_restart_timers_go_on_from_the_saved_values_and_restart_below_the_threshold() -> None:
    """A restarted robot_goal restores its Algorithm I timers (saved_timers) instead of starting T_min over:
    the first cycle after the restart counts nothing (the downtime is not counted), then the timer goes on."""
    step = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0, 1.0, 1.0, 1.0])
    for k in range(33):
        step.belief_in(k * DT, [0.97, 0.01, 0.01, 0.01])
        out = step.cycle(k * DT)
    assert out is not None and out.timers_s[0] == 32 * DT
    saved = {**(step.saved_state() or {}), **(step.saved_timers() or {})}
    assert saved["timers"][0] == 32 * DT and saved["running"] == [True, False, False, False]
    again = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    again.restore(saved)
    again.constraints([1, 3, 2, 1])
    again.min_task_time([1.0, 1.0, 1.0, 1.0])
    t0 = 100.0
    frees = []
    for k in range(40):
        again.belief_in(t0 + k * DT, [0.97, 0.01, 0.01, 0.01])
        out = again.cycle(t0 + k * DT)
        assert out is not None
        if k == 0:
            assert out.timers_s[0] == 32 * DT       # restored, nothing counted for the downtime
        if 0 in out.possible:
            frees.append(k)
    assert frees and frees[0] == 33                 # 32 + 33 = 65 cycles of 1/64 s > T_min, as without a restart
    other = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    other.restore(saved)
    other.constraints([1, 3, 2, 1])
    other.min_task_time([1.0, 1.0, 1.0, 1.0])
    other.belief_in(t0, [0.5, 0.3, 0.1, 0.1])
    out = other.cycle(t0)
    assert out is not None and out.timers_s[0] == 0.0   # below P^T after the restart: restarts as usual


def test_bad_inputs_are_refused_with_a_message_and_nothing_already_done_is_lost() -> None:
    core = ToolCore(ToolParams())
    core.step(0.0, statics())
    core.step(0.01, ToolInputs(goal_done=[1]))
    out = core.step(0.02, ToolInputs(constraints=[1, 9, 2, 1], min_task_time_s=[np.nan, 1, 1, 1],
                                     hands=[(np.array([np.nan, 0.0, 0.0]), None)], goal_poses=[(np.zeros((1, 3)), np.zeros((1, 4)))],
                                     ee_pose=(np.array([0.3, 0.0, 0.4]), np.array([0.0, 0.0, 0.0, 2.0]))))
    text = " | ".join(out.errors)
    for topic in ("workpieces/constraints", "human/min_task_time", "human/hand_pose", "workpieces/robot_goal_poses", "robot/ee_pose"):
        assert f"ignoring {topic}" in text, topic
    assert out.goals is not None and out.goals.done.tolist() == [False, True, False, False]
    assert out.goals.constraints.tolist() == [1, 3, 2, 1]


def test_a_definition_of_another_length_is_refused_once_one_is_in_force() -> None:
    """A constraints message of another length than the task definition in force is refused and the codes
    kept: replacing them while the core keeps its WPs would make the saved restart state inconsistent."""
    step = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0, 1.0, 1.0, 1.0])
    step.goal_done(1)
    assert step.constraints([1, 2]) == "ignoring workpieces/constraints: 2 entries, the task definition in force has 4 WPs (kept)"
    assert "ignoring human/min_task_time: 3 entries" in step.min_task_time([1.0, 1.0, 1.0])
    assert step.saved_state() == {"codes": [1, 3, 2, 1], "done": [1], "freed": []}
    out = step.cycle(0.0)
    assert out is not None and out.constraints.tolist() == [1, 3, 2, 1] and out.done.tolist() == [False, True, False, False]
    before = GoalStep(GoalStepParams())         # before any definition, mismatched lengths still wait for a match
    assert "waiting for a match" in before.constraints([1, 2]) + before.min_task_time([1.0, 1.0, 1.0])
    assert before.constraints([1, 2, 3]) == "" and before.cycle(0.0) is not None


def _dwell_then_leave(core: ToolCore, dwell_s: float, until_s: float) -> list:
    """P(WP 0) = 0.95 for dwell_s (T_min 1 s... set by the caller), then the belief moves to WP 2."""
    outs = []
    for k in range(int(until_s / DT)):
        t = k * DT
        p = [0.95, 0.02, 0.02, 0.01] if t < dwell_s else [0.02, 0.02, 0.95, 0.01]
        core.feed_belief(t, belief(t, p))
        outs.append((t, core.step(t)))
    return outs


def test_a_robot_constraint_left_before_t_min_is_reported_as_stalled_once() -> None:
    # T_min 4 s on WP 0, the human stays 2 s (timer 2 s >= 1 s of presence) and leaves: after
    # stall_after_s = 3 s without the timer advancing, WP 0 is stalled, reported once, still a robot TPC.
    params = ToolParams(goal=GoalStepParams(stall_after_s=3.0))
    core = ToolCore(params)
    core.step(0.0, statics(t_min=(4.0, 1.0, 1.0, 4.0)))
    outs = _dwell_then_leave(core, 2.0, 6.0)
    reports = [(t, o.goals.new_stalled) for t, o in outs if o.goals.new_stalled]
    assert len(reports) == 1
    t_report, texts = reports[0]
    assert 2.0 + 3.0 - DT <= t_report <= 2.0 + 3.0 + 2 * DT
    assert texts[0].startswith("WP 0: robot constraint not freed") and "T_min 4.0 s" in texts[0]
    assert "the human's presence counted 2.0 s of T_min 4.0 s, then nothing for 3 s" in texts[0]   # 127/64 s
    last = outs[-1][1].goals
    assert last.stalled == (0,) and last.constraints[0] == 1 and 0 not in last.possible
    # WP 3 (robot TPC too) never had the human: not stalled, only waiting.
    assert 3 not in last.stalled


def test_task_done_frees_a_stalled_constraint_only_when_accepted() -> None:
    for accept in (False, True):
        core = ToolCore(ToolParams(goal=GoalStepParams(stall_after_s=3.0, accept_task_done=accept)))
        core.step(0.0, statics(t_min=(4.0, 1.0, 1.0, 4.0)))
        _dwell_then_leave(core, 2.0, 6.0)
        out = core.step(6.0, ToolInputs(task_done=[0]))
        assert out.goals is not None
        assert (0 in out.goals.possible) == accept
        said = [e for e in out.errors if "task_done" in e]   # logged either way: freed, or refused and why
        assert len(said) == 1 and ("robot constraint freed" in said[0]) == accept
        if accept:
            assert core.goal.saved_state()["freed"] == [0]   # survives a restart
        assert (0 in out.goals.stalled) == (not accept)       # a freed constraint is no longer reported stalled


def test_ready_only_with_every_input() -> None:
    core = ToolCore(ToolParams())
    out = core.step(0.0, ToolInputs(workpieces_xyz=WP_XYZ, constraints=[1, 3, 2, 1], min_task_time_s=[1.0] * 4))
    assert out.twist.waiting   # no goal poses, EE pose nor belief yet
    core.feed_belief(0.01, belief(0.01, [0.25] * 4))
    out = core.step(0.01, ToolInputs(goal_poses=GOALS, ee_pose=(np.array([0.3, 0.0, 0.4]), DOWN)))
    assert out.twist.waiting == ""
    out = core.step(0.8)   # inputs now stale
    assert "stale" in out.twist.waiting


def test_a_robot_constraint_never_recognised_is_reported_once_the_human_is_idle() -> None:
    # Table 1 codes, T_min 2 s, stall_after_s 3 s. The robot's free WP 1 is done; WPs 0 and 3 (robot TPC)
    # remain, so it has no possible goal. While the human is seen working on WP 2 (P > P^T) nothing is
    # reported; once no WP is above P^T for 3 + 2 s, WPs 0 and 3 are reported (never recognised).
    core = ToolCore(ToolParams(goal=GoalStepParams(stall_after_s=3.0)))
    core.step(0.0, ToolInputs(**{**statics(t_min=(2.0, 1.0, 1.0, 2.0)).__dict__, "goal_done": [1]}))
    core.step(0.0, ToolInputs(goal_done=[2]))
    reports = []
    for k in range(int(20.0 / DT)):
        t = k * DT
        p = [0.02, 0.02, 0.95, 0.01] if t < 8.0 else [0.25, 0.25, 0.25, 0.25]
        core.feed_belief(t, belief(t, p))
        out = core.step(t)
        assert out.goals is not None
        reports += [(t, why) for why in out.goals.new_stalled]
    assert [why.split(":")[0] for _, why in reports] == ["WP 0", "WP 3"]
    assert all("never recognised" in why for _, why in reports)
    assert 8.0 + 5.0 - DT <= reports[0][0] <= 8.0 + 5.0 + 2 * DT


def test_restart_warmup_holds_beliefs_until_decided_or_the_maximum() -> None:
    from hrc_tool.tool.core import PredictionStep
    from hrc_tool.tool.prediction import PredictionParams

    def run(hand_xyz, warm=(0.3, 1.0)):
        step = PredictionStep(PredictionParams(), "stamp")
        assert step.workpieces(WP_XYZ) == ""
        step.start_warmup(*warm, 0.8)
        first = None
        for k in range(1, 61):   # 30 Hz for 2 s
            out, why = step.hand(100.0, hand_xyz, k / 30.0)
            assert why == ""
            if out is not None:
                first = (k, out, step.warmed_up)
                break
        return first

    # The hand on WP2: held for >= 0.3 s of sample time (9 samples after the first), then decided.
    k, out, said = run(WP_XYZ[1] + [0.0, 0.0, 0.05])
    assert k >= 10 and out.most_likely == 1 and out.probabilities.max() > 0.8 and "restart" in said
    # The hand far from every WP: never decided, released at the maximum (1.0 s: sample 31).
    k, out, _ = run(np.array([0.9, 0.0, 0.15]))
    assert k == 31 and out.probabilities.max() <= 0.8
    # No warm-up: the first sample is published.
    assert run(WP_XYZ[1], warm=(0.0, 1.0))[0] == 1
    with pytest.raises(ValueError, match="need 0 <= warmup_s <= warmup_max_s, got 1.0, 0.5"):
        PredictionStep(PredictionParams()).start_warmup(1.0, 0.5, 0.8)


def test_a_workpiece_array_of_another_length_is_refused_and_the_beliefs_keep_their_length() -> None:
    """A bad /workpieces/poses with 3 poses mid-session (tests/.. bags/table1_bad_inputs): accepting it made
    every later belief 3 long, which Algorithm I and the twist refuse for 4 WPs: the session stalled."""
    core = ToolCore(ToolParams())
    core.step(0.0, statics())
    out = core.step(0.01, ToolInputs(workpieces_xyz=WP_XYZ[:3], hands=[(WP_XYZ[1] + [0.0, 0.0, 0.05], None)]))
    assert any("3 poses, but this session has 4 WPs" in e for e in out.errors), out.errors
    assert [b.probabilities.shape for b in out.beliefs] == [(4,)]


def test_stop_step_stops_on_a_goal_index_outside_the_belief() -> None:
    step = StopStep(StopStepParams())
    step.belief_in(0.0, [0.5, 0.5])
    step.goals_in(0.0, (0, 3))              # WP 3 does not exist in a belief over 2 WPs
    out = step.cycle(0.1)
    assert out.stop and out.reason == "possible goals [0, 3] do not fit a belief over 2 WPs"
    step.goals_in(0.2, (0, 1))
    assert not step.cycle(0.2).stop         # two possible goals, fitting: move


def test_stop_step_stops_on_a_missing_or_stale_input() -> None:
    step = StopStep(StopStepParams())
    assert step.cycle(0.0) == StopOut(True, "no possible robot goals yet")
    step.goals_in(0.0, (0, 1))
    assert step.cycle(0.0) == StopOut(True, "no human goal belief yet")
    step.belief_in(0.0, [0.5, 0.5])
    assert not step.cycle(0.5).stop          # 0.5 s old: not older than the 0.5 s timeouts
    step.goals_in(0.25, (0, 1))
    out = step.cycle(0.625)                  # belief 0.625 s old, goals 0.375 s
    assert out.stop and out.reason == "human goal belief stale (0.62 s old > 0.5 s)"
    step.belief_in(0.625, [0.5, 0.5])
    out = step.cycle(0.875)                  # goals 0.625 s old
    assert out.stop and out.reason == "possible robot goals stale (0.62 s old > 0.5 s)"


def _fresh_twist_step(skip: str = "", old: str = "", old_t: float = 0.0, t: float = 0.5) -> TwistStep:
    """A TwistStep with every input fed at ``t`` but ``old`` (fed at ``old_t``) and ``skip`` (never fed).
    Human surely on WP 0, WP 1 the only possible goal, EE away from it: a moving twist when all is fresh."""
    step = TwistStep(TwistStepParams())
    feeds = {
        "ee": lambda now: step.ee_pose(now, [0.3, 0.0, 0.4], DOWN),
        "goal_poses": lambda now: step.goal_poses_in(now, GOALS),
        "goals": lambda now: step.goals_in(now, (1,)),
        "stop": lambda now: step.stop_in(now, False),
        "belief": lambda now: step.belief_in(now, [0.97, 0.01, 0.01, 0.01], seq=7),
    }
    for name, feed in feeds.items():
        if name != skip:
            assert feed(old_t if name == old else t) == ""
    return step


def test_twist_step_zero_on_every_missing_or_stale_input() -> None:
    out, err = _fresh_twist_step().cycle(0.5)
    assert not out.zero and out.target_wp == 1 and np.linalg.norm(out.twist[:3]) > 0.05 and err == ""
    names = {"ee": "robot/ee_pose", "goal_poses": "robot goal poses", "goals": "possible robot goals",
             "stop": "robot stop", "belief": "human goal belief"}
    for key, name in names.items():
        out, _ = _fresh_twist_step(skip=key).cycle(0.5)
        assert out.zero and not np.any(out.twist) and out.reason == f"no {name} yet" and out.waiting == out.reason
    # Stale: the EE pose after 0.2 s, belief, possible goals and stop after 0.5 s (goal poses are latched:
    # never stale).
    for key, name, age, limit in (("ee", "robot/ee_pose", 0.25, 0.2), ("goals", "possible robot goals", 0.75, 0.5),
                                  ("stop", "robot stop", 0.75, 0.5), ("belief", "human goal belief", 0.75, 0.5)):
        out, _ = _fresh_twist_step(old=key, old_t=1.0 - age, t=1.0).cycle(1.0)
        assert out.zero and not np.any(out.twist), key
        assert out.reason == f"{name} stale ({age:.2f} s old > {limit} s)"
    out, _ = _fresh_twist_step(old="goal_poses", old_t=0.0, t=100.0).cycle(100.0)
    assert not out.zero


def test_twist_step_refuses_goal_poses_for_another_number_of_wps() -> None:
    """Goal poses for another number of WPs are refused and the current ones kept: taking them would make
    every later belief the wrong length for the goal poses."""
    step = _fresh_twist_step()
    why = step.goal_poses_in(0.1, GOALS[:1])
    assert why == "ignoring workpieces/robot_goal_poses: 1 arrays, but this session has 4 WPs: keeping the current ones"
    out, err = step.cycle(0.5)
    assert not out.zero and out.target_wp == 1 and err == ""



def test_goal_state_saver_survives_an_unreachable_master(monkeypatch) -> None:
    """An unreachable master (rospy.set_param raises ConnectionRefusedError) must not raise out of the saver,
    which runs in robot_goal's timer (the thread that publishes the possible goals); the next record is stored
    once the master is back. rospy.set_param is replaced here: the code under test is the saver around it."""
    import rospy

    from hrc_tool.ros import tool_nodes

    step = GoalStep(GoalStepParams())
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0, 1.0, 1.0, 1.0])
    saver = tool_nodes.GoalStateSaver(step)
    stored: list[dict] = []

    def down(_name: str, _value: dict) -> None:
        raise ConnectionRefusedError(111, "Connection refused")

    monkeypatch.setattr(rospy, "set_param", down)
    record = saver.state(0.0, force=True)
    assert record is not None
    saver.store(record)                       # must not raise
    assert saver.schedule.stored_seq == 0
    monkeypatch.setattr(rospy, "set_param", lambda name, value: stored.append(value))
    step.goal_done(1)
    saver.store(saver.state(0.1, force=True))  # the master is back: the newer record is stored
    assert saver.schedule.stored_seq == 2 and stored[-1]["done"] == [1]


def _configured_goal_step(timer_mode: str = "continuous") -> GoalStep:
    step = GoalStep(GoalStepParams(RobotGoalParams(timer_mode=timer_mode)))
    assert step.constraints([3, 1, 2, 3]) == "" and step.min_task_time([1.0, 1.0, 1.0, 1.0]) == ""   # WP 1: robot
    return step


def test_goal_state_schedule_saves_on_changes_and_every_period_while_a_timer_runs() -> None:
    from hrc_tool.tool.core import TIMER_SAVE_PERIOD_S, GoalStateSchedule

    assert TIMER_SAVE_PERIOD_S == 0.1
    assert GoalStateSchedule(GoalStep(GoalStepParams())).record(0.0, force=True) is None   # no task definition yet
    step = _configured_goal_step()
    schedule = GoalStateSchedule(step, period_s=0.25)
    first = schedule.record(0.0)                       # nothing saved yet: the running flags "changed"
    assert first is not None and first[0] == 1
    assert first[1] == {"codes": [3, 1, 2, 3], "done": [], "freed": [], "timers": [0.0] * 4, "running": [False] * 4}
    assert schedule.record(5.0) is None                # no timer runs, nothing changed: never due
    assert schedule.record(5.0, force=True) is not None and schedule.seq == 2
    # WP 1 is the robot constraint: a belief on it starts its timer, a change of the running flags.
    step.belief_in(6.0, [0.0, 1.0, 0.0, 0.0])
    step.cycle(6.0)
    step.cycle(6.125)
    rec = schedule.record(6.125)
    assert rec is not None and rec[1]["running"] == [False, True, False, False] and rec[1]["timers"][1] == 0.125
    step.cycle(6.25)
    assert schedule.record(6.25) is None               # 0.125 s < the 0.25 s period since the last record
    step.cycle(6.375)
    rec = schedule.record(6.375)                       # 0.25 s since: due while the timer runs
    assert rec is not None and rec[0] == 4 and rec[1]["timers"][1] == 0.375


def test_goal_state_schedule_saves_a_restarted_timer_at_once_and_orders_its_records() -> None:
    from hrc_tool.tool.core import GoalStateSchedule

    step = _configured_goal_step()
    schedule = GoalStateSchedule(step, period_s=10.0)
    step.belief_in(0.0, [0.0, 1.0, 0.0, 0.0])
    step.cycle(0.0)
    step.cycle(0.5)
    assert schedule.record(0.5) is not None            # timer of WP 1 at 0.5 s, running
    step.belief_in(0.5, [1.0, 0.0, 0.0, 0.0])          # the human leaves WP 1: continuous mode resets its timer
    step.cycle(0.5)
    step.belief_in(0.5, [0.0, 1.0, 0.0, 0.0])          # ... and comes back: running again, from 0
    step.cycle(0.5)
    step.cycle(0.625)
    rec = schedule.record(0.625)                       # same running flags, period not over: saved as restarted
    assert rec is not None and rec[1]["timers"][1] == 0.125 and rec[1]["running"][1]
    older, newer = 1, rec[0]
    assert schedule.claim(newer)
    schedule.stored(newer)
    assert not schedule.claim(older) and not schedule.claim(newer) and schedule.stored_seq == newer


def test_goal_state_schedule_saves_goal_done_and_freed_at_once_and_other_changes_at_full_steps() -> None:
    from dataclasses import replace

    from hrc_tool.tool.core import GoalStateSchedule, ToolOutputs, TwistOut

    step = _configured_goal_step()
    schedule = GoalStateSchedule(step, period_s=10.0)
    assert schedule.after_cycle(0.0, None) is None               # no task definition in the cycle: nothing
    held = step.cycle(0.0)                                       # no belief yet: timers held, none running
    assert held is not None and schedule.after_cycle(0.0, held) is not None   # the first record
    assert schedule.after_cycle(0.1, step.cycle(0.1)) is None    # nothing changed
    assert schedule.after_cycle(0.2, replace(held, freed=(1,))) is not None   # a freed constraint: at once
    quiet = ToolOutputs([], None, StopOut(True, ""), TwistOut(np.zeros(6), -1, True, "", 0), [], [])
    assert schedule.after_step(0.3, replace(quiet, goal_done_recorded=[2]), full=False) is not None
    assert schedule.after_step(0.4, replace(quiet, goals=replace(held, freed=(1,))), full=False) is not None
    step.belief_in(0.5, [0.0, 1.0, 0.0, 0.0])                    # WP 1's timer starts: the running flags change
    step.cycle(0.5)
    assert schedule.after_step(0.5, quiet, full=False) is None   # a hand-sample step: saved at the next full one
    rec = schedule.after_step(0.51, quiet, full=True)
    assert rec is not None and rec[1]["running"] == [False, True, False, False]


def test_ready_debounce_is_not_ready_at_once_and_ready_after_the_hold() -> None:
    from hrc_tool.tool.core import READY_HOLD_S, ReadyDebounce

    assert READY_HOLD_S == 0.5
    ready = ReadyDebounce(hold_s=0.5)
    assert ready.update("robot/ee_pose missing", 0.0) is False     # the first update always reports
    assert ready.update("robot/ee_pose missing", 0.1) is None
    assert ready.update("", 1.0) is None                            # every input since 1.0 s ...
    assert ready.update("", 1.25) is None
    assert ready.update("", 1.5) is True                            # ... for 0.5 s: ready
    assert ready.update("", 9.0) is None and ready.ready is True    # stays ready while nothing is missing
    assert ready.update("robot stop stale", 9.5) is False           # not ready at once
    assert ready.update("", 9.75) is None                           # the hold starts over
    assert ready.update("robot stop stale", 10.0) is None           # a flap inside the hold: still not ready
    assert ready.update("", 10.1) is None and ready.update("", 10.5) is None
    assert ready.update("", 10.6) is True                           # 10.1 + 0.5
    fresh = ReadyDebounce(hold_s=0.5)
    assert fresh.update("", 3.0) is False                           # first update, inputs present: not ready yet
    assert fresh.update("", 3.5) is True


# --- mutation testing (docs/mutation.md): the gaps its survivors showed, each case hand-checked ----------------


def test_prediction_step_counts_its_wps_refuses_another_number_and_takes_moved_ones() -> None:
    from hrc_tool.tool.core import PredictionStep
    from hrc_tool.tool.prediction import PredictionParams

    step = PredictionStep(PredictionParams())
    assert step.n_wp == 0 and step.hand(0.0, WP_XYZ[0])[1] == "no workpieces/poses yet: cannot predict"
    assert step.workpieces(WP_XYZ) == "" and step.n_wp == 4
    five = np.vstack([WP_XYZ, [[0.45, 0.5, 0.035]]])
    assert step.workpieces(five) == ("ignoring workpieces/poses: 5 poses, but this session has 4 WPs: keeping the "
                                     "current ones (restart the tool for another scene)")
    assert step.workpieces(WP_XYZ[::-1]) == "" and step.n_wp == 4   # the same WPs, moved: taken
    out = None
    for k in range(30):   # 1 s at 30 Hz resting on the first row of the old layout: WP 3 of the new one
        out, why = step.hand(k / 30, WP_XYZ[0] + [0.0, 0.0, 0.05])
        assert why == ""
    assert out is not None and out.most_likely == 3


def test_prediction_step_with_stamp_timing_refuses_zero_repeated_and_earlier_stamps() -> None:
    from hrc_tool.tool.core import PredictionStep
    from hrc_tool.tool.prediction import PredictionParams

    with pytest.raises(ValueError, match="hand_time_source must be 'receipt' or 'stamp', got 'arrival'"):
        PredictionStep(PredictionParams(), "arrival")
    step = PredictionStep(PredictionParams(), "stamp")
    step.workpieces(WP_XYZ)
    hand = WP_XYZ[1] + [0.0, 0.0, 0.05]
    zero = "ignoring human/hand_pose_stamped: zero or missing stamp (hand_time_source is 'stamp')"
    assert step.hand(5.0, hand, 0.0) == (None, zero) and step.hand(5.0, hand, None) == (None, zero)
    out, why = step.hand(5.0, hand, 0.5)
    assert why == "" and out is not None and out.time_s == 0.5 and out.hand_seq == 1
    for stamp in (0.5, 0.4):
        assert step.hand(5.0, hand, stamp) == (None, f"ignoring human/hand_pose_stamped: stamp {stamp:.3f} s not after "
                                                     "the previous 0.500 s")
    out, _ = step.hand(5.0, hand, 0.55)
    assert out is not None and out.time_s == 0.55 and out.hand_seq == 2
    receipt = PredictionStep(PredictionParams())      # receipt timing: the stamp is not read
    receipt.workpieces(WP_XYZ)
    out, why = receipt.hand(5.0, hand, 0.0)
    assert why == "" and out is not None and out.time_s == 5.0


def test_restart_warmup_holds_a_belief_exactly_at_the_threshold() -> None:
    """The warm-up ends when some WP is *above* the threshold: P = 0.8 exactly with threshold 0.8 is held.
    The predictor is replaced by one returning fixed beliefs (the code under test is the step around it)."""
    from hrc_tool.tool.core import PredictionStep
    from hrc_tool.tool.prediction import Belief, PredictionParams

    class Fixed:
        n_goals = 2

        def __init__(self) -> None:
            self.p = [0.8, 0.2]

        def update(self, t: float, xyz: np.ndarray) -> Belief:
            probs = np.array(self.p)
            return Belief(probs, np.log(probs), 0, False, np.zeros(3), np.asarray(xyz), 1)

    step = PredictionStep(PredictionParams(), "stamp")
    fixed = Fixed()
    step.predictor = fixed  # type: ignore[assignment]
    step.start_warmup(0.1, 1.0, 0.8)
    assert step.hand(0.0, np.zeros(3), 1.0) == (None, "")      # the first sample: nothing folded yet
    assert step.hand(0.0, np.zeros(3), 1.2) == (None, "")      # 0.2 s >= 0.1 s, but P = 0.8 is not above 0.8
    fixed.p = [0.815, 0.185]
    out, why = step.hand(0.0, np.zeros(3), 1.3)
    assert why == "" and out is not None and out.time_s == 1.3
    assert step.warmed_up == "restart: publishing again after 0.30 s of hand samples (P = [0.815, 0.185])"
    # Undecided (P 0.5): released once the folded time reaches the maximum, also when a gap jumps past it.
    step = PredictionStep(PredictionParams(), "stamp")
    step.predictor = fixed  # type: ignore[assignment]
    fixed.p = [0.5, 0.5]
    step.start_warmup(0.1, 1.0, 0.8)
    assert step.hand(0.0, np.zeros(3), 1.0) == (None, "") and step.hand(0.0, np.zeros(3), 1.5) == (None, "")
    out, why = step.hand(0.0, np.zeros(3), 2.25)   # 1.25 s folded > 1.0 s
    assert why == "" and out is not None and out.time_s == 2.25


def test_goal_done_before_the_definition_refuses_what_is_no_wp_index_and_keeps_wp_0() -> None:
    step = GoalStep(GoalStepParams())
    assert step.configured is False
    for bad in (-1, 1.5):
        result = step.goal_done(bad)  # type: ignore[arg-type]
        assert (result.accepted, result.error, result.violation) == (False, f"ignoring robot/goal_done {bad}: not a WP index", False)
    result = step.goal_done(0)
    assert (result.accepted, result.error, result.violation) == (False, "", False) and step.pending_done == [0]
    step.constraints([2, 3, 2, 1])            # WP 0 is not under robot constraint: no violation when applied
    assert step.min_task_time([1.0] * 4) == "" and step.configured is True
    out = step.cycle(0.0)
    assert out is not None and out.done.tolist() == [True, False, False, False] and out.violations == 0
    result = step.goal_done(7)                 # out of range once configured: refused, not raised
    assert (result.accepted, result.violation) == (False, False) and result.error.startswith("ignoring robot/goal_done: ")


def test_a_belief_over_another_number_of_wps_holds_the_timers() -> None:
    step = GoalStep(GoalStepParams(RobotGoalParams(), belief_timeout_s=10.0))
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0] * 4)
    for k in range(9):                         # 8 intervals of 1/64 s above P^T on WP 0
        step.belief_in(k * DT, [0.97, 0.01, 0.01, 0.01])
        out = step.cycle(k * DT)
    assert out is not None and out.timers_s[0] == 8 * DT and out.held == ""
    for k, probs in ((9, [0.96, 0.01, 0.01, 0.01, 0.01]), (10, [0.98, 0.01, 0.01])):
        step.belief_in(k * DT, probs)
        out = step.cycle(k * DT)
        assert out is not None and out.held == f"belief has {len(probs)} WPs, constraints 4"
        assert out.timers_s[0] == 8 * DT       # held: neither advanced nor reset


def test_restart_state_of_other_constraints_is_not_applied_either_way() -> None:
    """Saved under codes that compare below the ones configured ([1, 1, 2, 1] < [1, 3, 2, 1]): not applied
    (the other order is in test_restart_state_is_restored_for_the_same_constraints_only)."""
    step = GoalStep(GoalStepParams())
    step.constraints([1, 1, 2, 1])
    step.min_task_time([1.0] * 4)
    step.goal_done(2)
    saved = step.saved_state()
    assert saved == {"codes": [1, 1, 2, 1], "done": [2], "freed": []}
    other = GoalStep(GoalStepParams())
    other.restore(saved)
    other.constraints([1, 3, 2, 1])
    other.min_task_time([1.0] * 4)
    out = other.cycle(0.0)
    assert out is not None and not out.done.any()


def test_stop_step_stops_on_a_negative_goal_index() -> None:
    step = StopStep(StopStepParams())
    step.belief_in(0.0, [0.5, 0.5])
    step.goals_in(0.0, (-1,))
    assert step.cycle(0.0) == StopOut(True, "possible goals [-1] do not fit a belief over 2 WPs")


def test_twist_step_zero_output_is_six_zeros_without_target_and_seq_0_before_a_belief() -> None:
    out, err = _fresh_twist_step(skip="belief").cycle(0.5)
    assert out.twist.shape == (6,) and not np.any(out.twist) and out.target_wp == -1 and out.belief_seq == 0 and err == ""
    out, _ = _fresh_twist_step(old="ee", old_t=0.0, t=0.5).cycle(0.5)
    assert out.twist.shape == (6,) and out.target_wp == -1 and out.belief_seq == 7


def test_twist_step_invalid_input_is_a_zero_twist_and_an_error() -> None:
    step = _fresh_twist_step()
    step.belief_in(0.5, [0.5, 0.3, 0.2], seq=8)      # 3 values for the 4 goal-pose arrays
    out, err = step.cycle(0.5)
    assert out.zero and out.twist.shape == (6,) and not np.any(out.twist) and out.target_wp == -1
    assert err.startswith("invalid input: ") and out.reason == err and out.belief_seq == 8


def test_no_target_holds_only_while_the_most_likely_hypothesis_is_believed() -> None:
    """Default profile (hold_without_target), commit_max_probability 0.5, WP 1 the only possible goal and the
    human's most likely WP: held at P(WP 1) = 0.5 exactly (believed: P >= 0.5); at 0.45 the other hypotheses
    pull towards WP 1 (the paper's formula)."""
    outs = {}
    for p1 in (0.5, 0.45):
        step = _fresh_twist_step()
        step.belief_in(0.5, [0.3, p1, 0.7 - p1 - 0.1, 0.1])
        outs[p1], _ = step.cycle(0.5)
    assert outs[0.5].zero and outs[0.5].reason == NO_TARGET and outs[0.5].target_wp == -1 and outs[0.5].twist.shape == (6,)
    assert not outs[0.45].zero and outs[0.45].target_wp == 1 and np.linalg.norm(outs[0.45].twist[:3]) > 0


def test_no_target_in_the_paper_profile_heads_for_wp_0_when_that_is_the_pull() -> None:
    step = TwistStep(TwistStepParams(PolicyParams(hold_without_target=False)))
    step.ee_pose(0.0, [0.3, 0.0, 0.4], DOWN)
    step.goal_poses_in(0.0, GOALS)
    step.goals_in(0.0, (0,))
    step.stop_in(0.0, False)
    step.belief_in(0.0, [0.6, 0.2, 0.1, 0.1])   # the human most likely on WP 0, the only possible goal
    out, _ = step.cycle(0.0)
    assert not out.zero and out.target_wp == 0
    to_wp0 = GOALS[0][0][0] - np.array([0.3, 0.0, 0.4])
    np.testing.assert_allclose(out.twist[:3] / np.linalg.norm(out.twist[:3]), to_wp0 / np.linalg.norm(to_wp0), atol=1e-9)


def test_twist_step_refuses_more_goal_pose_arrays_than_wps() -> None:
    step = _fresh_twist_step()
    extra = (np.array([[0.45, 0.5, 0.185]]), np.array([DOWN]))
    assert step.goal_poses_in(0.1, [*GOALS, extra]) == ("ignoring workpieces/robot_goal_poses: 5 arrays, but this "
                                                        "session has 4 WPs: keeping the current ones")
    assert len(step.goal_poses.value or []) == 4


def test_tool_core_before_its_first_cycle_and_what_it_records() -> None:
    core = ToolCore(ToolParams())
    out = core.step(0.0, statics(), full=False, twist=False)
    assert out.goals is None and out.stop == StopOut(True, "no cycle yet")
    assert out.twist.reason == "no cycle yet" and out.twist.zero and out.twist.target_wp == -1 and out.twist.twist.shape == (6,)
    assert out.twist.belief_seq == 0
    assert core.step(0.01, ToolInputs(goal_done=[1])).goal_done_recorded == [1]
    assert core.step(0.02, ToolInputs(goal_done=[1, 9])).goal_done_recorded == []   # a repeat, out of range


def test_empty_config_gives_the_code_defaults_and_those_are_the_documented_ones() -> None:
    assert ToolParams.from_config({}) == ToolParams()
    documented = ToolParams.from_config(yaml.safe_load((CONFIG / "tool.yaml").read_text()))
    for key in ("belief_timeout_s", "stall_after_s", "stall_min_dwell_s", "accept_task_done"):
        assert getattr(documented.goal, key) == getattr(GoalStepParams(), key), key
    assert (documented.stop.belief_timeout_s, documented.stop.goals_timeout_s) == (0.5, 0.5) == (
        StopStepParams().belief_timeout_s, StopStepParams().goals_timeout_s)
    for key in ("ee_pose_timeout_s", "belief_timeout_s", "goals_timeout_s", "stop_timeout_s"):
        assert getattr(documented.twist, key) == getattr(TwistStepParams(), key), key
    assert GoalStep(GoalStepParams()).task_done(0).startswith("ignoring human/task_done 0: accept_task_done is false")


def test_robot_goal_block_values_reach_the_goal_step_with_their_types() -> None:
    config = {"robot_goal": {"rate_hz": 50.0, "timer_mode": "cumulative", "belief_timeout_s": 1, "stall_after_s": 7.5,
                             "stall_min_dwell_s": 0.5, "accept_task_done": 1}}
    goal = ToolParams.from_config(config).goal
    assert goal.algorithm.timer_mode == "cumulative"
    values = (goal.belief_timeout_s, goal.stall_after_s, goal.stall_min_dwell_s, goal.accept_task_done)
    assert values == (1.0, 7.5, 0.5, True) and [type(v) for v in values] == [float, float, float, bool]


def test_step_outputs_and_parameters_are_immutable() -> None:
    import dataclasses

    out = ToolCore(ToolParams()).step(0.0, statics())
    step = GoalStep(GoalStepParams())
    for obj in (out, out.stop, out.twist, belief(0.0, [1.0, 0.0]), ToolParams(), GoalStepParams(), StopStepParams(),
                TwistStepParams(), step.goal_done(-1)):
        name = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError, match=f"cannot assign to field '{name}'"):
            setattr(obj, name, None)
    step.constraints([1, 3, 2, 1])
    step.min_task_time([1.0] * 4)
    goals = step.cycle(0.0)
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'possible'"):
        goals.possible = ()  # type: ignore[misc, union-attr]


@pytest.mark.parametrize("timers", [[1.0], ["abc"] * 4, {"0": 1.0}], ids=["InputError", "ValueError", "TypeError"])
def test_a_malformed_saved_timer_record_restarts_the_timers_and_keeps_the_rest(timers) -> None:
    """A saved record whose timers are too short (InputError), not numbers (ValueError) or not a list
    (TypeError): the restore goes on without them (timers from zero), done goals and freed constraints kept."""
    step = GoalStep(GoalStepParams())
    step.restore({"codes": [1, 3, 2, 1], "done": [1], "freed": [3], "timers": timers, "running": [True] * 4})
    step.constraints([1, 3, 2, 1])
    assert step.min_task_time([1.0] * 4) == ""
    out = step.cycle(0.0)
    assert out is not None and out.done.tolist() == [False, True, False, False] and out.constraints.tolist() == [1, 3, 2, 3]
    assert out.timers_s.tolist() == [0.0] * 4


def test_twist_step_heads_for_wp_0_as_its_own_target() -> None:
    """The human surely on WP 2, WP 0 the only possible goal: the target is WP 0 (index 0 is a target)."""
    step = TwistStep(TwistStepParams())
    step.ee_pose(0.0, [0.3, 0.0, 0.4], DOWN)
    step.goal_poses_in(0.0, GOALS)
    step.goals_in(0.0, (0,))
    step.stop_in(0.0, False)
    step.belief_in(0.0, [0.01, 0.01, 0.97, 0.01])
    out, err = step.cycle(0.0)
    assert not out.zero and out.target_wp == 0 and err == ""
    to_wp0 = GOALS[0][0][0] - np.array([0.3, 0.0, 0.4])
    np.testing.assert_allclose(out.twist[:3] / np.linalg.norm(out.twist[:3]), to_wp0 / np.linalg.norm(to_wp0), atol=1e-9)


def test_robot_stop_block_values_reach_the_stop_step() -> None:
    config = {"probability_threshold": 0.8, "robot_stop": {"rate_hz": 50.0, "belief_timeout_s": 0.25,
                                                           "goals_timeout_s": 0.3, "rule": "argmax"}}
    assert ToolParams.from_config(config).stop == StopStepParams(0.8, 0.25, 0.3, StopRule.ARGMAX)


def test_twist_step_takes_a_wp_without_robot_goal_poses() -> None:
    """A WP the robot has no goal pose on (empty arrays) is a valid entry of workpieces/robot_goal_poses."""
    step = _fresh_twist_step()
    poses = [*GOALS[:3], (np.zeros((0, 3)), np.zeros((0, 4)))]
    assert step.goal_poses_in(0.2, poses) == ""
    out, err = step.cycle(0.5)
    assert step.goal_poses.value is not None and step.goal_poses.value[3][0].shape == (0, 3)
    assert not out.zero and out.target_wp == 1 and err == ""


def test_a_stall_whose_counted_presence_equals_the_minimum_dwell_says_what_was_counted() -> None:
    # As test_a_robot_constraint_left_before_t_min_is_reported_as_stalled_once, with stall_min_dwell_s equal
    # to the presence counted (127 cycles of 1/64 s, exact): "counted", not "never recognised".
    core = ToolCore(ToolParams(goal=GoalStepParams(stall_after_s=3.0, stall_min_dwell_s=127 * DT)))
    core.step(0.0, statics(t_min=(4.0, 1.0, 1.0, 4.0)))
    texts = [why for _, o in _dwell_then_leave(core, 2.0, 6.0) for why in o.goals.new_stalled]
    assert len(texts) == 1 and "the human's presence counted 2.0 s of T_min 4.0 s" in texts[0]


def test_twist_step_belief_without_a_seq_counts_as_seq_0() -> None:
    step = _fresh_twist_step()
    step.belief_in(0.5, [0.97, 0.01, 0.01, 0.01])
    assert step.cycle(0.5)[0].belief_seq == 0


def test_paper_profile_with_the_ee_on_the_heading_target_reports_no_target() -> None:
    """Paper profile, only WP 1 possible, P(WP 1) = 0.6, the EE exactly on WP 1's goal pose: the other
    hypotheses' pull is zero there, so the twist is zero and the status says no target (not 'moving to WP 1')."""
    step = TwistStep(TwistStepParams(PolicyParams(hold_without_target=False)))
    step.ee_pose(0.0, GOALS[1][0][0], DOWN)
    step.goal_poses_in(0.0, GOALS)
    step.goals_in(0.0, (1,))
    step.stop_in(0.0, False)
    step.belief_in(0.0, [0.2, 0.6, 0.1, 0.1])
    out, _ = step.cycle(0.0)
    assert out.zero and out.reason == NO_TARGET and out.target_wp == -1 and not np.any(out.twist)


def test_timer_cycle_due_after_nine_tenths_of_a_period() -> None:
    from hrc_tool.tool.core import TIMER_CYCLE_FRACTION, timer_cycle_due

    assert TIMER_CYCLE_FRACTION == 0.9
    # 100 Hz: a period of 10 ms, due from 9 ms after the last cycle (a timer firing 1 ms early still cycles).
    assert not timer_cycle_due(1.0085, 1.0, 100.0)
    assert timer_cycle_due(1.0095, 1.0, 100.0) and timer_cycle_due(1.02, 1.0, 100.0)
    # 4 Hz: 0.25 s period, due from 0.225 s after the last cycle (input-driven or not): not at 0.2 s.
    assert not timer_cycle_due(10.2, 10.0, 4.0) and timer_cycle_due(10.25, 10.0, 4.0)
    assert timer_cycle_due(0.0, -np.inf, 100.0)   # no cycle yet
