"""Algorithm I: hand-computed timelines for both timer modes, events, and invariants."""

import dataclasses

import numpy as np
import pytest
from hypothesis import event, given, settings, target
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_tool.tool.robot_goals import PossibleRobotGoals, RobotGoalParams
from tests.property_budget import examples

# Table 1: WP1 robot constraint, WP2 free, WP3 human constraint, WP4 robot constraint.
TABLE1_CODES = np.array([1, 3, 2, 1])
T_MIN = np.array([2.0, 1.0, 1.0, 2.0])
DT = 0.25  # binary-exact steps keep the timeline exact


def _belief_on(wp, p=0.95, n=4):
    b = np.full(n, (1.0 - p) / (n - 1))
    b[wp] = p
    return b


def _run(mode, above_windows, until=6.0):
    """Step every DT; P(WP0) = 0.95 inside the [start, end) windows, else 0.25 (uniform)."""
    goals = PossibleRobotGoals(RobotGoalParams(timer_mode=mode), TABLE1_CODES, T_MIN)
    freed_at = None
    for k in range(int(until / DT) + 1):
        t = k * DT
        above = any(a <= t < b for a, b in above_windows)
        state = goals.step(t, _belief_on(0) if above else np.full(4, 0.25))
        if freed_at is None and 0 in state.possible:
            freed_at = t
    return freed_at, state


def test_initial_possible_goals_exclude_robot_constraints():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    assert goals.step(0.0, np.full(4, 0.25)).possible == (1, 2)


def test_timer_crosses_t_min_continuous():
    # Above from t = 1.0: timer 0 at 1.0, 2.0 at 3.0 (not > 2), 2.25 at 3.25 -> freed at 3.25.
    freed_at, state = _run("continuous", [(1.0, 10.0)])
    assert freed_at == 3.25
    assert state.constraints[0] == 3


def test_continuous_timer_restarts_after_a_dip():
    # Above 1.0-2.0 (timer reaches 0.75), dip at 2.0, above again from 2.25: restart at 0,
    # so it exceeds 2.0 at 2.25 + 2.25 = 4.5.
    freed_at, _ = _run("continuous", [(1.0, 2.0), (2.25, 10.0)])
    assert freed_at == 4.5


def test_cumulative_timer_keeps_time_across_a_dip():
    # Above 1.0-2.0 gives 0.75 s (steps 1.0..1.75); from 2.25 it resumes: 0.75 at 2.25,
    # 2.0 at 3.5 (not > 2), 2.25 at 3.75 -> freed at 3.75.
    freed_at, _ = _run("cumulative", [(1.0, 2.0), (2.25, 10.0)])
    assert freed_at == 3.75


def test_probability_exactly_at_threshold_neither_starts_nor_stops():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    goals.step(0.0, _belief_on(0))
    goals.step(1.0, _belief_on(0))
    at_threshold = _belief_on(0, p=0.9)
    state = goals.step(1.5, at_threshold)
    assert state.timers_s[0] == 1.0  # held, not advanced by the step at exactly P^T
    state = goals.step(2.5, _belief_on(0))
    assert state.timers_s[0] == 2.0


def test_goal_done_removes_the_goal_and_is_idempotent():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    assert goals.goal_done(2) is True
    assert goals.goal_done(2) is False
    state = goals.step(0.0, np.full(4, 0.25))
    assert state.possible == (1,)
    assert not state.all_done


def test_all_done():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for j in range(4):
        goals.goal_done(j)
    assert goals.step(0.0, np.full(4, 0.25)).all_done


@pytest.mark.parametrize(("bad", "match"), [([0.5, 0.5], "goal probabilities: 2 values for 4 workpieces"),
                                           ([np.nan, 0.5, 0.25, 0.25], "goal probabilities: contains NaN or infinite values"),
                                           ([0.9, 0.9, 0.1, 0.1], r"goal probabilities: must be >= 0 and sum to 1 \(sum 2.0000\)")])
def test_bad_belief_is_refused_without_losing_state(bad, match):
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for k in range(13):
        goals.step(k * DT, _belief_on(0))
    goals.goal_done(1)
    with pytest.raises(InputError, match=match):
        goals.step(3.5, bad)
    state = goals.hold(3.5)
    assert state.constraints[0] == 3 and state.done[1]


def test_bad_goal_done_and_codes_are_refused():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    with pytest.raises(InputError, match="out of range"):
        goals.goal_done(4)
    with pytest.raises(InputError, match="unknown code"):
        goals.configure(np.array([1, 3, 0, 4]))
    with pytest.raises(InputError, match="4 workpieces"):
        PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, [1.0, 2.0])


def test_republished_same_constraints_keep_state_new_ones_reset():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for k in range(13):
        goals.step(k * DT, _belief_on(0))
    goals.goal_done(1)
    assert goals.configure(TABLE1_CODES.copy()) is False
    assert goals.state().constraints[0] == 3 and goals.state().done[1]
    assert goals.configure(np.array([3, 3, 3]), [1.0, 1.0, 1.0]) is True
    assert goals.state().possible == (0, 1, 2)


def test_hold_neither_advances_nor_resets_the_timer():
    # Above P^T at 0.0, 0.5, 1.0 (timer 1.0); held 1.25..2.0 (stale belief); above again at 2.25:
    # the held interval counts nothing and resets nothing, so the timer is 1.0 + 0.25 = 1.25 and WP 0
    # stays under its robot constraint (T_min 2.0). Resetting on hold would give 0.25; crediting the
    # held interval would give 2.25 and free WP 0.
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for t in (0.0, 0.5, 1.0):
        goals.step(t, _belief_on(0))
    for t in (1.25, 1.5, 1.75, 2.0):
        held = goals.hold(t)
        assert held.timers_s[0] == 1.0
    state = goals.step(2.25, _belief_on(0))
    assert state.timers_s[0] == 1.25
    assert state.constraints[0] == 1 and 0 not in state.possible


def test_time_going_backwards_adds_nothing():
    # Timer 1.0 at t = 1.0; a step at 0.5 (clock jumped back) adds max(0, -0.5) = 0; then 1.0 -> 1.5
    # adds 0.5: timer 1.5 (without the clamp: 1.0 - 0.5 + 0.5 = 1.0).
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    goals.step(0.0, _belief_on(0))
    assert goals.step(1.0, _belief_on(0)).timers_s[0] == 1.0
    assert goals.step(0.5, _belief_on(0)).timers_s[0] == 1.0
    assert goals.step(1.0, _belief_on(0)).timers_s[0] == 1.5


def test_each_wp_is_freed_after_its_own_t_min():
    # T_min 2.0 on WP 0 but 0.5 on WP 3: the human on WP 3 from t = 0 frees it at the first step with
    # timer > 0.5, i.e. t = 0.75 (timer 0.75); WP 0's T_min would keep it until t = 2.25.
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, [2.0, 1.0, 1.0, 0.5])
    freed_at = None
    for k in range(10):
        state = goals.step(k * DT, _belief_on(3))
        if freed_at is None and 3 in state.possible:
            freed_at = k * DT
    assert freed_at == 0.75
    assert state.constraints.tolist() == [1, 3, 2, 3]


def test_same_length_other_codes_start_over():
    # A new task definition of the same length is a new task: timers, freed constraints and done goals reset.
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for k in range(13):
        goals.step(k * DT, _belief_on(0))
    goals.goal_done(1)
    assert goals.configure(np.array([3, 3, 3, 3])) is True
    state = goals.state()
    assert state.possible == (0, 1, 2, 3) and not state.done.any() and not state.timers_s.any()


def _two_robot_wps(t_min=(2.0, 2.0)):
    """Two robot-constraint WPs and a free one that is already done: the robot has no possible goal."""
    goals = PossibleRobotGoals(RobotGoalParams(), [1, 1, 3], [*t_min, 1.0])
    goals.goal_done(2)
    return goals


def test_stalled_after_a_visit_counts_the_dwell_from_exactly_min_dwell():
    # The human on WP 0 for 1.0 s (timer exactly 1.0 = min_dwell_s), then away from t = 1.25: stalled once the
    # timer has not advanced for after_s = 2.0 s (from 1.25, the first step below P^T), not before.
    goals = _two_robot_wps()
    for k in range(5):
        goals.step(k * DT, [0.95, 0.025, 0.025])
    assert goals.counted_s(0) == 1.0
    for k in range(5, 20):
        goals.step(k * DT, [0.3, 0.3, 0.4])
    assert goals.stalled(3.0, after_s=2.0, min_dwell_s=1.0) == ()
    assert goals.stalled(3.25, after_s=2.0, min_dwell_s=1.0) == (0,)
    assert goals.stalled(5.0, after_s=2.0, min_dwell_s=1.0) == (0,)
    assert goals.stalled(3.25, after_s=2.0, min_dwell_s=1.25) == ()


def test_a_running_timer_is_never_stalled():
    # The human stays on WP 0 (timer running, 1.0 s counted) with a short after_s: not stalled.
    goals = _two_robot_wps()
    for k in range(5):
        goals.step(k * DT, [0.95, 0.025, 0.025])
    assert goals.running()[0]
    assert goals.stalled(1.0, after_s=0.5, min_dwell_s=0.5) == ()


def test_never_recognised_stall_needs_an_idle_human_and_nothing_else_to_do():
    # Times from -5 s (any clock). The human never above P^T: with nothing else possible, both robot WPs are
    # reported once after_s + the longest T_min (1 + 2 s) has passed since the first step, not before.
    goals = _two_robot_wps()
    for k in range(13):
        goals.step(-5.0 + k * DT, [0.3, 0.3, 0.4])
    assert goals.stalled(-2.25, after_s=1.0, min_dwell_s=0.5) == ()
    assert goals.stalled(-2.0, after_s=1.0, min_dwell_s=0.5) == (0, 1)
    assert goals.stalled(0.0, after_s=1.0, min_dwell_s=0.5) == (0, 1)
    # The same, but a free WP is still possible: the robot has work, nothing is stalled.
    goals = PossibleRobotGoals(RobotGoalParams(), [1, 1, 3], [2.0, 2.0, 1.0])
    for k in range(13):
        goals.step(-5.0 + k * DT, [0.3, 0.3, 0.4])
    assert goals.stalled(10.0, after_s=1.0, min_dwell_s=0.5) == ()


def test_a_human_exactly_at_the_threshold_is_not_seen_working():
    # P exactly P^T on the free WP: not "above", so the human counts as idle and the stall is reported.
    goals = _two_robot_wps()
    for k in range(13):
        goals.step(k * DT, [0.05, 0.05, 0.9])
    assert goals.stalled(3.0, after_s=1.0, min_dwell_s=0.5) == (0, 1)


@pytest.mark.parametrize(("timers", "running"), [([1.0, 0.5], [True, False]), ([1.0, 0.5, 0.0, 0.2, 0.1], [True] * 5),
                                                ([1.0, 0.5, 0.0, 0.2], [True, False]), ([1.0, -0.5, 0.0, 0.2], [False] * 4),
                                                ([1.0, 0.5], [True] * 4), ([1.0, 0.5, 0.0, 0.2, 0.1], [True] * 4),
                                                ([1.0, 0.5, 0.0, 0.2], [True] * 5)])
def test_saved_timers_of_another_length_or_negative_are_refused(timers, running):
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    with pytest.raises(InputError, match="saved timers: .* for 4 WPs"):
        goals.restore_timers(timers, running)
    assert not goals.state().timers_s.any()


def test_free_by_evidence_frees_only_a_robot_constraint_and_stops_its_timer():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    goals.step(0.0, _belief_on(0))
    goals.step(0.5, _belief_on(0))
    assert goals.running()[0]
    assert goals.free_by_evidence(0) is True
    assert not goals.running()[0] and goals.state().constraints[0] == 3
    assert goals.free_by_evidence(1) is False and goals.free_by_evidence(2) is False   # free, human constraint
    assert goals.state().constraints.tolist() == [3, 3, 2, 1]


def test_only_robot_constraints_have_timers_and_a_freed_one_stops_running():
    # The human on WP 2 (human constraint) for 3 s: no timer there, its code stays 2. Then on WP 0 until
    # freed (T_min 2 s): freed at 2.25 s of timer, no longer running.
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    for k in range(13):
        state = goals.step(k * DT, _belief_on(2))
    assert state.constraints.tolist() == [1, 3, 2, 1] and not state.timers_s.any()
    for k in range(13, 24):
        state = goals.step(k * DT, _belief_on(0))
    assert state.constraints[0] == 3 and state.timers_s[0] == 2.25 and not goals.running()[0]


def test_parameters_and_states_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'timer_mode'"):
        RobotGoalParams().timer_mode = "cumulative"  # type: ignore[misc]
    state = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN).state()
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'possible'"):
        state.possible = ()  # type: ignore[misc]


def test_restored_timers_apply_to_robot_constraint_wps_only():
    goals = PossibleRobotGoals(RobotGoalParams(), TABLE1_CODES, T_MIN)
    goals.restore_timers([1.0, 0.5, 0.25, 1.5], [True, True, True, False])
    timers, running = goals.timer_state()
    assert timers.tolist() == [1.0, 0.0, 0.0, 1.5] and running.tolist() == [True, False, False, False]


P_T = 0.9


@st.composite
def runs_around_the_threshold(draw):
    """(P(WP 0), dt) samples in runs: above P^T for 2-16 steps or below it for 1-6, steps of 0.04-0.3 s,
    the last run above.
    Runs long enough to free the constraint (T_min 0.7 s) come up in most examples, and in cumulative mode
    short runs add up across dips; P exactly P^T is left to the hand-computed test."""
    samples = []
    for above in [draw(st.booleans()), *draw(st.lists(st.booleans(), min_size=1, max_size=10)), True]:
        n = draw(st.integers(2, 16) if above else st.integers(1, 6))
        dt = draw(st.floats(0.04, 0.3))
        p = draw(st.floats(P_T, 1.0, exclude_min=True) if above else st.floats(0.0, P_T, exclude_max=True))
        samples.extend([(p, dt)] * n)
    return samples


def _reference_timer(samples, mode):
    """Independent model of Algorithm I's timer: per step, the time since the current run above P^T began
    (continuous) or the summed spans of all runs so far (cumulative); a run spans its first to last step."""
    t, last, spans, out = 0.0, 0.0, [], []
    run_start: float | None = None
    for p, dt in samples:
        t += dt
        if p > P_T:
            run_start = t if run_start is None else run_start
            current = t - run_start
            out.append((t, current if mode == "continuous" else sum(spans) + current))
        else:
            if run_start is not None:
                spans.append(last - run_start)
            run_start = None
            out.append((t, 0.0 if mode == "continuous" else sum(spans)))
        last = t
    return out


def test_robot_constraint_wp_is_freed_exactly_when_its_timer_exceeds_t_min():
    """Against the reference model, at every step: the timer (while under the constraint), and the WP
    freed at the first step whose timer exceeds T_min, not before. Counts that the examples reach that."""
    t_min = 0.7
    seen = {"examples": 0, "freed": 0, "freed_after_a_dip": 0}

    @settings(max_examples=examples(200), deadline=None)
    @given(runs_around_the_threshold(), st.sampled_from(["continuous", "cumulative"]))
    def check(samples, mode):
        goals = PossibleRobotGoals(RobotGoalParams(timer_mode=mode), [1, 3], [t_min, 1.0])
        freed, dips = False, 0
        for (p0, _), (t, timer) in zip(samples, _reference_timer(samples, mode), strict=True):
            dips += p0 < P_T
            state = goals.step(t, [p0, 1.0 - p0])
            if abs(timer - t_min) < 1e-9:
                return   # float rounding decides this step; the hand-computed timelines cover equality
            if timer > t_min:
                assert 0 in state.possible and state.constraints[0] == 3
                freed = True
                break
            assert 0 not in state.possible and state.timers_s[0] == pytest.approx(timer, abs=1e-9)
        seen["examples"] += 1
        seen["freed"] += freed
        seen["freed_after_a_dip"] += freed and dips > 0
        event("freed" if freed else "not freed")
        target(float(freed), label="freed")

    check()
    # The strategy must exercise the interesting case: most examples free the constraint, some after a dip.
    assert seen["freed"] >= 0.5 * seen["examples"], seen
    assert seen["freed_after_a_dip"] >= 0.1 * seen["examples"], seen
    assert seen["examples"] - seen["freed"] >= 0.1 * seen["examples"], seen   # and some that must not be freed
