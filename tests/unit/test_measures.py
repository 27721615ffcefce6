"""The study's measures on hand-made timelines, against hand-computed values (hrc_tool.experiment.measures)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from hrc_common.errors import InputError
from hrc_tool.experiment.measures import (
    Interval,
    MeasureParams,
    Timeline,
    closest_hand,
    evaluate,
    hand_ee_distances,
    merged,
    moving_intervals,
    union_length,
)
from hrc_tool.experiment.session_log import SessionLog
from hrc_tool.human.skeleton import JOINT_INDEX, JOINT_NAMES

ROBOT, HUMAN, FREE = 1, 2, 3
UP = (0.0, 0.0, 0.0, 1.0)


def ee_track() -> tuple[np.ndarray, np.ndarray]:
    """EE samples every 0.1 s from 10 to 30 s, along x: still, 0.05 m/s in 13-17 and 22-26, still, and
    0.05 m/s in 28-29 (after the robot's last task: not busy)."""
    t = 10.0 + 0.1 * np.arange(201)
    x = np.interp(t, [10, 13, 17, 22, 26, 28, 29, 30], [0, 0, 0.2, 0.2, 0.4, 0.4, 0.45, 0.45])
    return t, np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])


def timeline(events, done, constraints=(ROBOT, HUMAN), true_hands=(), tracked_hands=()) -> Timeline:
    t, xyz = ee_track()
    quat = np.tile(UP, (t.size, 1))
    th = np.array([h[0] for h in true_hands]), np.array([h[1] for h in true_hands]).reshape(-1, 3)
    kh = np.array([h[0] for h in tracked_hands]), np.array([h[1] for h in tracked_hands]).reshape(-1, 3)
    return Timeline(2, constraints, 10.0, tuple(events), tuple(done), t, xyz, quat, th[0], th[1], kh[0], kh[1])


# Human: reach 11, wp0 12-20, waits 20.5-25, reach wp1 25, wp1 26-30. Robot: photo wp1 17-18, wp0 26-27.
EVENTS = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0), (20.0, "reach_started", -1),
          (20.5, "wait_started", -1), (25.0, "reach_started", 1), (26.0, "task_started", 1), (30.0, "task_completed", 1),
          (30.0, "reach_started", -1), (30.8, "finished", -1)]
DONE = [(1, 18.0), (0, 27.0)]


def test_idle_times_hand_computed() -> None:
    m, intervals = evaluate(timeline(EVENTS, DONE), now=40.0)   # ends when both are done (30 s), not at `now`
    assert m.complete and m.total_s == pytest.approx(20.0)
    # human: not started 10-11 (1) + wait 20.5-25 (4.5) + finished early 30-30 (0)
    assert m.human_idle_s == pytest.approx(5.5) and m.human_idle_pct == pytest.approx(27.5)
    # robot busy: moving 13-17 (4) + photo 17-18 (1) + moving 22-26 (4) + photo 26-27 (1) = 10; the motion
    # in 28-29, after its last task, is not a task: idle 20 - 10 = 10
    assert m.robot_moving_s == pytest.approx(8.0) and m.robot_task_s == pytest.approx(2.0)
    assert m.robot_idle_s == pytest.approx(10.0) and m.robot_idle_pct == pytest.approx(50.0)
    assert (m.precedence_violations, m.simultaneous_work, m.simultaneous_work_s) == (0, 0, 0.0)
    robot_idle = [(iv.start_s, iv.end_s) for iv in intervals if iv.agent == "robot" and iv.kind in ("idle", "finished_early")]
    assert robot_idle == pytest.approx([(0.0, 3.0), (8.0, 12.0), (17.0, 20.0)])
    kinds = {(iv.agent, iv.kind) for iv in intervals}
    assert {("human", "task"), ("human", "wait"), ("human", "not_started"), ("robot", "moving"), ("robot", "task")} <= kinds


def test_the_robot_idles_alike_whoever_stops_it() -> None:
    """The same motion gives the same idle time: nothing reads /robot/stop (Algorithm 2 has none)."""
    log_a, log_b = SessionLog(2, 10.0, constraints=(ROBOT, HUMAN)), SessionLog(2, 10.0, constraints=(ROBOT, HUMAN))
    for log in (log_a, log_b):
        for t, kind, wp in EVENTS:
            log.human_event(t, kind, wp)
        for wp, t in DONE:
            log.robot_goal_done(t, wp)
        for t, xyz in zip(*ee_track(), strict=True):
            log.ee(t, xyz, UP)
    log_a.robot_stop(10.0, True)
    log_a.robot_stop(13.0, False)
    a, b = log_a.summary(40.0), log_b.summary(40.0)
    assert a.measures == b.measures and a.measures.robot_idle_s == pytest.approx(10.0)
    assert a.robot_stopped_s == pytest.approx(3.0) and b.robot_stopped_s == 0.0


def test_violations_simultaneous_work_and_giving_way_hand_computed() -> None:
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0),
              (20.0, "reach_started", 1), (21.0, "reach_abandoned", 1), (21.0, "reach_started", -1),
              (23.0, "reach_started", 1), (24.0, "task_started", 1)]
    # wp0 (robot constraint): photo 18-19 while the human works on it 12-20 -> violation, 1 s same-WP work.
    # wp1 (human constraint): the human starts at 24, before the robot's goal_done at 25 (photo 24-25) ->
    # violation, and 1 s same-WP work.
    m, _ = evaluate(timeline(events, [(0, 19.0), (1, 25.0)]), now=40.0)
    assert not m.complete and m.total_s == pytest.approx(30.0)   # wp1 never finished: runs to `now`
    assert m.precedence_violations == 2 and m.precedence_violation_wps == (0, 1)
    assert m.simultaneous_work_wps == (0, 1) and m.simultaneous_work_s == pytest.approx(2.0)
    # human idle: not started 10-11 (1) + gave way 21-23 (2)
    assert m.human_idle_s == pytest.approx(3.0)
    # Both WPs free: no precedence, the same-WP work stays.
    m, _ = evaluate(timeline(events, [(0, 19.0), (1, 25.0)], constraints=(FREE, FREE)), now=40.0)
    assert m.precedence_violations == 0 and m.simultaneous_work == 2
    # A robot-constraint photo without any human task there is a violation too.
    m, _ = evaluate(timeline([], [(0, 19.0)]), now=20.0)
    assert m.precedence_violation_wps == (0,)


def test_hand_ee_distances_true_and_tracked_hand_computed() -> None:
    true_hands = [(11.0, [0.0, 0.0, 1.0]), (21.0, [0.2, 0.3, 0.0])]          # EE at x 0 and 0.2: 1.0, 0.3
    tracked = [(10.05, [0.3, 0.4, 0.0]), (20.0, [0.2, 0.0, 0.2]), (31.0, [9.0, 9.0, 9.0])]   # 0.5, 0.2; 31 s: after the end
    m, _ = evaluate(timeline(EVENTS, DONE, true_hands=true_hands, tracked_hands=tracked), now=40.0)
    assert (m.hand_ee_true_mean_m, m.hand_ee_true_min_m, m.n_true_samples) == pytest.approx((0.65, 0.3, 2))
    assert (m.hand_ee_tracked_mean_m, m.hand_ee_tracked_min_m, m.n_tracked_samples) == pytest.approx((0.35, 0.2, 2))
    # Only against a recent EE sample: EE at 0 and 1 s, timeout 0.5 s.
    d = hand_ee_distances([0.2, 0.8, 1.2, -1.0], [[1, 0, 0]] * 4, [0.0, 1.0], [[0, 0, 0], [0, 0, 2]], 0.5, -5.0, 5.0)
    assert d.tolist() == pytest.approx([1.0, np.sqrt(5.0)])


def _late_robot_log() -> SessionLog:
    """EVENTS, but the robot finishes wp0 at 33 s, after the human (done at 30 s); /robot/stop 10-13 s;
    true hands at 11 s (1.0 m from the EE at x 0) and 21 s (0.3 m from the EE at x 0.2)."""
    log = SessionLog(2, 10.0, wp_names=("wp1", "wp2"), human_tasks=("fasten", "measure"),
                     robot_tasks=("photo", "photo"), constraints=(ROBOT, HUMAN))
    for t, kind, wp in EVENTS:
        log.human_event(t, kind, wp)
    for t, xyz in zip(*ee_track(), strict=True):
        log.ee(t, xyz, UP)
    log.hand(11.0, [0.0, 0.0, 1.0], truth=True)
    log.hand(21.0, [0.2, 0.3, 0.0], truth=True)
    log.robot_stop(10.0, True)
    log.robot_stop(13.0, False)
    log.robot_goal_done(18.0, 1)
    log.robot_goal_done(33.0, 0)
    return log


def test_session_log_summary_figures_of_a_hand_made_timeline() -> None:
    """The session monitor's printed summary (SessionSummary.table) against hand-computed figures.

    Total 10-33 s = 23 s. Human idle: not started 10-11 (1) + wait 20.5-25 (4.5) + finished before the robot
    30-33 (3) = 8.5 s = 36.96 %. Robot busy: moving 13-17, 22-26, 28-29 (9; before its last task at 33 s)
    + photos 17-18, 32-33 (2) = 11 s; idle 23 - 11 = 12 s = 52.17 %. Stop true 10-13: 3 s."""
    summary = _late_robot_log().summary(40.0)
    m = summary.measures
    assert m.complete and m.total_s == pytest.approx(23.0)
    assert m.human_idle_s == pytest.approx(8.5) and m.human_idle_pct == pytest.approx(100 * 8.5 / 23)
    assert m.robot_idle_s == pytest.approx(12.0) and m.robot_idle_pct == pytest.approx(100 * 12 / 23)
    assert (m.robot_moving_s, m.robot_task_s, summary.robot_stopped_s) == pytest.approx((9.0, 2.0, 3.0))
    finished_early = [(iv.start_s, iv.end_s) for iv in summary.intervals if iv.agent == "human" and iv.kind == "finished_early"]
    assert finished_early == pytest.approx([(20.0, 23.0)])
    lines = summary.table().splitlines()
    assert lines[1].split() == ["wp1", "fasten", "2.0", "10.0", "photo", "23.0"]
    assert lines[2].split() == ["wp2", "measure", "16.0", "20.0", "photo", "8.0"]
    assert "[   8.0 s] robot finished 'photo' on wp2" in lines
    assert "[  20.8 s] human done with all tasks" in lines
    assert "session complete: total 23.0 s" in lines
    assert ("robot idle 12.0 s (52.2 %; moving 9.0 s, tasks 2.0 s, stop true 3.0 s); human idle 8.5 s (37.0 %)"
            in lines)
    assert "hand-EE distance (true hand): min 0.300 m, mean 0.650 m (2 samples)" in lines
    assert "precedence violations 0, simultaneous work on one WP 0 (0.0 s)" in lines
    assert not any(line.startswith("hand-EE distance (tracked hand)") for line in lines)   # no tracked samples
    assert m.n_tracked_samples == 0 and m.hand_ee_tracked_mean_m is None


def test_session_log_printed_timeline_and_records_exactly() -> None:
    summary = _late_robot_log().summary(40.0)
    assert summary.complete is True and summary.total_s == 23.0
    assert [line for line in summary.table().splitlines() if line.startswith("[")] == [
        "[   2.0 s] human started 'fasten' on wp1", "[   8.0 s] robot finished 'photo' on wp2",
        "[  10.0 s] human finished 'fasten' on wp1", "[  10.5 s] human waits (no WP free)",
        "[  16.0 s] human started 'measure' on wp2", "[  20.0 s] human finished 'measure' on wp2",
        "[  20.8 s] human done with all tasks", "[  23.0 s] robot finished 'photo' on wp1"]
    log = SessionLog(2, 10.0)
    log.human_event(11.0, "reach_started", 1)
    log.human_event(12.5, "reach_abandoned", 1)
    assert summary_lines(log) == ["[   2.5 s] human gives way to the robot on wp2"]
    assert log.wp_names == ["wp1", "wp2"]
    doc = json.loads(summary.to_json())
    assert summary.to_json().splitlines()[1] == '  "complete": true,' and doc["total_s"] == 23.0
    broken = dataclasses.replace(summary, measures=dataclasses.replace(summary.measures, total_s=float("nan")))
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        broken.to_json()
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'robot_stopped_s'"):
        summary.robot_stopped_s = 0.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'human_end_s'"):
        summary.workpieces[0].human_end_s = 0.0  # type: ignore[misc]


def summary_lines(log: SessionLog) -> list[str]:
    return [line for line in log.summary(20.0).table().splitlines() if line.startswith("[")]


def test_session_log_inputs_defaults_order_and_completeness() -> None:
    with pytest.raises(InputError, match="need n_wp > 0 and a finite start time, got 0, 0.0"):
        SessionLog(0, 0.0)
    with pytest.raises(InputError, match="need n_wp > 0 and a finite start time, got 2, nan"):
        SessionLog(2, float("nan"))
    with pytest.raises(InputError, match="session log: human_tasks has 3 entries for 2 WPs"):
        SessionLog(2, 0.0, human_tasks=["a", "b", "c"])
    log = SessionLog(1, 0.0, params=MeasureParams(photo_hold_s=2.0))
    log.human_event(0.5, "wait_started")
    assert log.human_events[-1] == (0.5, "wait_started", -1)
    # EE samples out of order are dropped, one at the same time kept; the default orientation is identity.
    for t in (1.0, 2.0, 1.5, 2.0, 3.0):
        log.ee(t, [10.0 + t, 0.0, 0.0])
    for t in (1.0, 2.0, 1.5, 2.0):   # out of order: dropped; the same time again: kept
        log.hand(t, [0.0, 0.0, 0.0])
    log.hand(1.0, [1.0, 0.0, 0.0], truth=True)
    tl = log.timeline()
    assert tl.ee_t_s.tolist() == [1.0, 2.0, 2.0, 3.0] and tl.ee_xyz[:, 0].tolist() == [11.0, 12.0, 12.0, 13.0]
    np.testing.assert_array_equal(tl.ee_quat, np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)))
    assert tl.hand_tracked_t_s.tolist() == [1.0, 2.0, 2.0] and tl.hand_tracked_xyz.tolist() == [[0.0, 0.0, 0.0]] * 3
    assert tl.hand_true_t_s.tolist() == [1.0] and tl.hand_true_xyz.tolist() == [[1.0, 0.0, 0.0]]
    assert not log.human_complete and not log.robot_complete and not log.done
    log.robot_goal_done(4.0, 0)
    assert log.robot_complete and not log.done
    assert log.summary(5.0).measures.robot_task_s == pytest.approx(2.0)   # the log's own photo_hold_s


def test_stop_intervals_from_repeated_and_late_stops() -> None:
    # Repeated "go" is no stop; repeated "stop" is one interval; a stop after the robot's last goal (the human
    # still working) is not counted: EVENTS end at 30 s, the robot's last photo at 27 s.
    log = SessionLog(2, 10.0, constraints=(ROBOT, HUMAN))
    for t, kind, wp in EVENTS:
        log.human_event(t, kind, wp)
    for wp, t in DONE:
        log.robot_goal_done(t, wp)
    for t, stop in ((11.0, False), (12.0, False), (13.0, True), (15.0, True), (16.0, False), (28.0, True), (29.0, False)):
        log.robot_stop(t, stop)
    assert log.summary(40.0).robot_stopped_s == pytest.approx(3.0)


def test_session_log_keeps_no_hand_samples_after_the_session_ended() -> None:
    log = _late_robot_log()
    log.hand(32.0, [0.4, 0.0, 0.0], truth=True)     # before the end (33 s): kept
    log.hand(33.0, [0.4, 0.0, 0.0], truth=True)     # at the end: kept
    log.hand(34.0, [0.4, 0.0, 0.0], truth=True)     # after it: dropped
    log.hand(35.0, [0.4, 0.0, 0.0])
    tl = log.timeline()
    assert tl.hand_true_t_s.tolist() == [11.0, 21.0, 32.0, 33.0]
    assert tl.hand_tracked_t_s.size == 0


def test_hand_sample_exactly_ee_timeout_after_the_ee_sample_counts() -> None:
    # EE sample at 1.0 s; hand samples 0.5 s (= ee_timeout_s, counted) and 0.75 s (> timeout, not) later.
    d = hand_ee_distances([1.5, 1.75], [[3.0, 4.0, 0.0]] * 2, [1.0], [[0.0, 0.0, 0.0]], 0.5, 0.0, 5.0)
    assert d.tolist() == pytest.approx([5.0])


def test_moving_needs_the_speed_and_consecutive_samples() -> None:
    p = MeasureParams(moving_linear_mps=0.01, moving_angular_radps=0.1, max_sample_gap_s=0.5)
    t = [0.0, 0.1, 0.2, 0.3, 1.3, 1.4]
    xyz = [[0, 0, 0], [0.002, 0, 0], [0.004, 0, 0], [0.0045, 0, 0], [0.1, 0, 0], [0.1, 0, 0]]   # 2 cm/s, 2 cm/s, 0.5 cm/s
    quat = [UP] * 5 + [(0.0, 0.0, np.sin(0.01), np.cos(0.01))]   # 0.02 rad in 0.1 s = 0.2 rad/s
    # 0.3-1.3: 1 s apart > 0.5 s, no evidence; 1.3-1.4 moves by rotation alone.
    assert moving_intervals(t, xyz, quat, p) == pytest.approx([(0.0, 0.2), (1.3, 1.4)])
    assert union_length([(0, 2), (1, 3), (5, 6)]) == pytest.approx(4.0)


def test_closest_hand_is_the_trackers_rule_on_the_true_skeleton() -> None:
    joints = np.zeros((len(JOINT_NAMES), 3))
    joints[JOINT_INDEX["left_hand"]] = [0.5, 0.2, 0.1]
    joints[JOINT_INDEX["right_hand"]] = [0.9, -0.2, 0.1]
    assert closest_hand(joints).tolist() == [0.5, 0.2, 0.1]
    joints[JOINT_INDEX["left_hand"]] = np.nan
    assert closest_hand(joints).tolist() == [0.9, -0.2, 0.1]


def test_closest_hand_right_nearer_ties_and_no_hand() -> None:
    joints = np.zeros((len(JOINT_NAMES), 3))
    joints[JOINT_INDEX["left_hand"]] = [0.5, 0.0, 0.0]      # 0.5 m from the base, 1.12 m from (0, 0, 1)
    joints[JOINT_INDEX["right_hand"]] = [0.0, 0.0, 0.9]     # 0.9 m from the base, 0.1 m from (0, 0, 1)
    assert closest_hand(joints).tolist() == [0.5, 0.0, 0.0]
    assert closest_hand(joints, robot_xyz=(0.0, 0.0, 1.0)).tolist() == [0.0, 0.0, 0.9]
    joints[JOINT_INDEX["left_hand"]] = [0.0, 1.0, 0.0]      # from the base the right hand, from (0, 1, 0) the left
    assert closest_hand(joints).tolist() == [0.0, 0.0, 0.9]
    assert closest_hand(joints, robot_xyz=(0.0, 1.0, 0.0)).tolist() == [0.0, 1.0, 0.0]
    joints[JOINT_INDEX["left_hand"]] = [0.0, 0.9, 0.0]      # a tie (0.9 m each): the right hand, checked first
    assert closest_hand(joints).tolist() == [0.0, 0.0, 0.9]
    joints[JOINT_INDEX["left_hand"]] = joints[JOINT_INDEX["right_hand"]] = np.nan
    assert closest_hand(joints) is None


def test_intervals_of_the_hand_made_timeline_are_labelled_exactly() -> None:
    """Every interval behind the figures of test_session_log_summary_figures_of_a_hand_made_timeline, by hand
    (relative to the start at 10 s; WP -1 = not on a WP)."""
    summary = _late_robot_log().summary(40.0)
    expected = [
        Interval("human", "not_started", -1, 0.0, 1.0), Interval("robot", "idle", -1, 0.0, 3.0),
        Interval("human", "task", 0, 2.0, 10.0), Interval("robot", "moving", -1, 3.0, 7.0),
        Interval("robot", "task", 1, 7.0, 8.0), Interval("robot", "idle", -1, 8.0, 12.0),
        Interval("human", "wait", -1, 10.5, 15.0), Interval("robot", "moving", -1, 12.0, 16.0),
        Interval("human", "task", 1, 16.0, 20.0), Interval("robot", "idle", -1, 16.0, 18.0),
        Interval("robot", "moving", -1, 18.0, 19.0), Interval("robot", "idle", -1, 19.0, 22.0),
        Interval("human", "finished_early", -1, 20.0, 23.0), Interval("robot", "task", 0, 22.0, 23.0),
        Interval("robot", "finished_early", -1, 23.0, 23.0),   # the robot finishes last: an empty interval
    ]
    got = sorted(summary.intervals, key=lambda iv: (iv.start_s, iv.agent, iv.kind))
    assert [(iv.agent, iv.kind, iv.wp) for iv in got] == [(iv.agent, iv.kind, iv.wp) for iv in expected]
    assert [(iv.start_s, iv.end_s) for iv in got] == pytest.approx([(iv.start_s, iv.end_s) for iv in expected], abs=1e-9)


def test_a_wait_ends_at_the_next_reach_to_a_wp() -> None:
    # Waits 20.5 s, goes home (reach to no WP) at 22, reaches WP 1 at 25 and WP 0 again at 31: the wait is
    # 20.5-25 (a reach home is no work; the next reach, not the last one).
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0),
              (20.5, "wait_started", -1), (22.0, "reach_started", -1), (25.0, "reach_started", 1),
              (26.0, "task_started", 1), (30.0, "task_completed", 1), (31.0, "reach_started", 0)]
    m, intervals = evaluate(timeline(events, DONE), now=40.0)
    assert [(iv.start_s, iv.end_s) for iv in intervals if iv.kind == "wait"] == pytest.approx([(10.5, 15.0)])
    assert m.human_idle_s == pytest.approx(1.0 + 4.5)


def test_boundaries_of_violations_distances_and_motion() -> None:
    # The robot photo on WP 0 (robot constraint) starting exactly when the human task there ends: no violation.
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0)]
    m, _ = evaluate(timeline(events, [(0, 21.0)]), now=40.0)
    assert m.precedence_violations == 0
    # A hand sample exactly at the start is counted (start 10 s, EE sample at 10 s, 0.5 m away).
    d = hand_ee_distances([10.0], [[0.5, 0.0, 0.0]], [10.0], [[0.0, 0.0, 0.0]], 0.5, 10.0, 20.0)
    assert d.tolist() == pytest.approx([0.5])
    # Default timeouts (0.5 s): a hand sample 1 s after the last EE sample is not counted, and EE samples 1 s
    # apart are no evidence of motion.
    assert hand_ee_distances([11.0], [[0.5, 0.0, 0.0]], [10.0], [[0.0, 0.0, 0.0]], MeasureParams().ee_timeout_s,
                             0.0, 20.0).size == 0
    up = np.tile(UP, (2, 1))
    assert moving_intervals([10.0, 11.0], [[0, 0, 0], [0.1, 0, 0]], up, MeasureParams()) == []
    # Two samples are enough for one moving interval.
    assert moving_intervals([10.0, 10.1], [[0, 0, 0], [0.01, 0, 0]], up, MeasureParams()) == [(10.0, 10.1)]
    # merged() drops empty intervals and goes on.
    assert merged([(1.0, 1.0), (2.0, 3.0), (2.5, 4.0)]) == [(2.0, 4.0)]


def test_percentages_of_short_and_empty_sessions() -> None:
    # 0.5 s of session, the human not started throughout: 100 %; an empty session (now = start): 0 %.
    m, _ = evaluate(timeline([], []), now=10.5)
    assert m.total_s == pytest.approx(0.5) and m.human_idle_pct == pytest.approx(100.0)
    assert m.robot_idle_s == pytest.approx(0.5) and m.robot_idle_pct == pytest.approx(100.0)
    m, _ = evaluate(timeline([], []), now=10.0)
    assert m.total_s == 0.0 and m.human_idle_pct == 0.0 and m.robot_idle_pct == 0.0


def test_measure_params_intervals_and_timelines_are_immutable() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'ee_timeout_s'"):
        MeasureParams().ee_timeout_s = 1.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'end_s'"):
        Interval("human", "wait", -1, 1.0, 2.0).end_s = 3.0  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'start_s'"):
        timeline([], []).start_s = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="ee_timeout_s must be a positive number, got -1.0"):
        MeasureParams(ee_timeout_s=-1.0)


def test_labels_of_giving_way_and_of_the_robots_last_wait() -> None:
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0),
              (20.0, "reach_started", 1), (21.0, "reach_abandoned", 1), (23.0, "reach_started", 1)]
    _, intervals = evaluate(timeline(events, [(1, 18.0)]), now=40.0)   # the robot not done: idle to the end
    assert [(iv.wp, iv.start_s, iv.end_s) for iv in intervals if iv.kind == "gave_way"] == pytest.approx([(-1, 11.0, 13.0)])
    idle = [(iv.wp, iv.start_s, iv.end_s) for iv in intervals if iv.agent == "robot" and iv.kind == "idle"]
    assert idle[-1] == pytest.approx((-1, 19.0, 30.0))   # after its motion in 28-29 s, to `now`
    m, _ = evaluate(timeline(events, [(1, 18.0)]), now=40.0)
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'total_s'"):
        m.total_s = 0.0  # type: ignore[misc]


def test_union_of_negative_times_and_merge_into_a_longer_interval() -> None:
    assert union_length([(-2.0, -1.0)]) == pytest.approx(1.0)
    assert merged([(0.0, 1.0), (2.0, 5.0), (3.0, 4.0)]) == [(0.0, 1.0), (2.0, 5.0)]
    # Turning between the first two samples only: one interval, whatever the first sample's orientation.
    half = 0.5 * 0.01
    rot = (0.0, 0.0, np.sin(half), np.cos(half))
    assert moving_intervals([0.0, 0.1, 0.2], [[0, 0, 0]] * 3, [UP, rot, rot], MeasureParams()) == pytest.approx([(0.0, 0.1)])


def test_interval_duration() -> None:
    assert Interval("robot", "idle", -1, 2.0, 5.5).duration_s == 3.5


def test_without_constraints_every_wp_is_free() -> None:
    # The robot's photo on WP 0 during the human's task there: same-WP work, but no precedence to violate.
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0)]
    m, _ = evaluate(timeline(events, [(0, 19.0)], constraints=()), now=40.0)
    assert m.precedence_violations == 0 and m.simultaneous_work_wps == (0,)
    with pytest.raises(InputError, match="measures: 1 constraints for 2 WPs"):
        evaluate(timeline(events, [], constraints=(1,)), now=40.0)


def test_precedence_and_same_wp_work_at_their_boundaries() -> None:
    # Robot constraint on WP 0: a photo 19.5-20.5 while the human task ends at 20: it started before -> violation.
    events = [(11.0, "reach_started", 0), (12.0, "task_started", 0), (20.0, "task_completed", 0)]
    m, _ = evaluate(timeline(events, [(0, 20.5)]), now=40.0)
    assert m.precedence_violation_wps == (0,) and m.simultaneous_work_s == pytest.approx(0.5)
    # Human constraint on WP 1: the human task starting exactly at the robot's goal_done is no violation;
    # a photo ending 0.5 s before the human starts there is no same-WP work.
    events = [(21.0, "reach_started", 1), (22.0, "task_started", 1), (25.0, "task_completed", 1)]
    m, _ = evaluate(timeline(events, [(1, 22.0)]), now=40.0)
    assert m.precedence_violations == 0 and m.simultaneous_work == 0   # photo 21-22, human from 22: touching
    m, _ = evaluate(timeline(events, [(1, 21.5)]), now=40.0)
    assert m.simultaneous_work == 0 and m.simultaneous_work_s == 0.0


def test_hand_samples_only_inside_the_window() -> None:
    # Start 10, end 20; EE samples just before each hand sample. Before the start and after the end: not counted;
    # exactly at the end: counted.
    d = hand_ee_distances([9.95, 10.5, 20.0, 20.05], [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0], [4.0, 0.0, 0.0]],
                          [9.9, 10.4, 19.95, 20.01], [[0.0, 0.0, 0.0]] * 4, 0.5, 10.0, 20.0)
    assert d.tolist() == pytest.approx([2.0, 3.0])


def test_union_and_merge_of_nested_and_later_intervals() -> None:
    assert union_length([(0.0, 10.0), (2.0, 5.0), (12.0, 13.0)]) == pytest.approx(11.0)
    assert merged([(0.0, 10.0), (2.0, 5.0)]) == [(0.0, 10.0)]
    assert merged([(0.0, 1.0), (2.0, 3.0), (2.5, 4.0)]) == [(0.0, 1.0), (2.0, 4.0)]


def test_moving_at_exactly_the_speeds_and_by_rotation_alone() -> None:
    params = MeasureParams()
    # 2.5 mm in 0.5 s = exactly 0.005 m/s: moving.
    assert moving_intervals([0.0, 0.5], [[0, 0, 0], [0.0025, 0, 0]], np.tile(UP, (2, 1)), params) == [(0.0, 0.5)]
    # Still, then turning about z at 0.1 rad/s (> 0.02 rad/s by default) from 0.1 to 0.2 s only.
    half = 0.5 * 0.01
    quats = [UP, UP, (0.0, 0.0, np.sin(half), np.cos(half))]
    assert moving_intervals([0.0, 0.1, 0.2], [[0, 0, 0]] * 3, quats, params) == pytest.approx([(0.1, 0.2)])


def test_summary_json_keeps_the_measures_at_the_top_level() -> None:
    log = SessionLog(2, 10.0, ["a", "b"], ["screw", "measure"], ["photo", "photo"], constraints=(ROBOT, HUMAN))
    for t, kind, wp in EVENTS:
        log.human_event(t, kind, wp)
    log.human_event(20.0, "task_completed", 0)    # the same completion from human/task_done: ignored
    for wp, t in DONE:
        log.robot_goal_done(t, wp)
    for t, xyz in zip(*ee_track(), strict=True):
        log.ee(t, xyz, UP)
    log.hand(11.0, [0.0, 0.0, 1.0], truth=True)
    s = log.summary(now=30.0)
    doc = json.loads(s.to_json())
    assert doc["robot_idle_pct"] == pytest.approx(50.0) and doc["human_idle_pct"] == pytest.approx(27.5)
    assert doc["total_s"] == pytest.approx(20.0) and doc["precedence_violations"] == 0 and doc["simultaneous_work"] == 0
    assert doc["workpieces"][0]["name"] == "a" and doc["workpieces"][1]["robot_done_s"] == pytest.approx(8.0)
    table = s.table()
    assert "robot idle 10.0 s (50.0 %" in table and "human idle 5.5 s (27.5 %)" in table
    assert "hand-EE distance (true hand): min 1.000 m" in table


def test_bad_inputs_are_rejected() -> None:
    log = SessionLog(2, 0.0)
    with pytest.raises(InputError, match=r"human task_completed: index 5 out of range 0\.\.1"):
        log.human_event(1.0, "task_completed", 5)
    with pytest.raises(InputError, match="session log: unknown human event 'dancing'"):
        log.human_event(1.0, "dancing", 0)
    with pytest.raises(InputError, match=r"goal_done: index -1 out of range 0\.\.1"):
        log.robot_goal_done(1.0, -1)
    with pytest.raises(InputError, match="hand position: contains NaN or infinite values"):
        log.hand(1.0, [float("nan"), 0.0, 0.0])
    with pytest.raises(InputError, match="session log: wp_names has 1 entries for 2 WPs"):
        SessionLog(2, 0.0, wp_names=["only one"])
    with pytest.raises(InputError, match=r"constraints: unknown code\(s\) \[7\]"):
        SessionLog(2, 0.0, constraints=(1, 7))
    with pytest.raises(ValueError, match="photo_hold_s must be a positive number, got 0.0"):
        MeasureParams(photo_hold_s=0.0)


def test_the_console_summary_is_the_table_without_its_timeline() -> None:
    # session_monitor's console showed each event as it happened: its summary drops only the timeline block.
    summary = _late_robot_log().summary(40.0)
    full, short = summary.table().splitlines(), summary.table(timeline=False).splitlines()
    timeline = [line for line in full if line.startswith("[")]
    assert timeline and not any(line.startswith("[") for line in short)
    last = max(i for i, line in enumerate(full) if line.startswith("["))
    assert full[last + 1] == ""   # the blank line after the timeline goes with it
    assert short == [line for i, line in enumerate(full) if not line.startswith("[") and i != last + 1]
