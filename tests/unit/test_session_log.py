"""Session log: idle times, timeline and hand-EE distances against hand-computed values."""

from __future__ import annotations

import json

import pytest

from hrc_common.errors import InputError
from hrc_tool.experiment.session_log import SessionLog


def two_wp_session() -> SessionLog:
    """Start 10 s. Human: reach 11, wp0 12-20, waits 20.5-25, wp1 26-30. Robot: stopped 10-13 and 22-24,
    wp1 done 18, wp0 done 27, stopped again from 27.5 (after its last goal)."""
    log = SessionLog(2, 10.0, ["a", "b"], ["screw", "measure"], ["photo", "photo"])
    log.robot_stop(10.0, True)
    log.ee(10.0, [0.0, 0.0, 0.0])
    log.hand(10.1, [0.3, 0.4, 0.0])      # 0.5 m from the EE
    log.human_event(11.0, "reach_started", 0)
    log.ee(11.0, [0.0, 0.0, 1.0])
    log.hand(11.2, [0.0, 0.0, 0.8])      # 0.2 m
    log.hand(12.0, [5.0, 5.0, 5.0])      # EE 1 s old > 0.5 s timeout: not counted
    log.human_event(12.0, "task_started", 0)
    log.robot_stop(13.0, False)
    log.robot_goal_done(18.0, 1)
    log.human_event(20.0, "task_completed", 0)
    log.human_event(20.0, "task_completed", 0)   # same completion from human/task_done: ignored
    log.human_event(20.5, "wait_started")
    log.robot_stop(22.0, True)
    log.robot_stop(24.0, False)
    log.human_event(25.0, "reach_started", 1)
    log.human_event(26.0, "task_started", 1)
    log.robot_goal_done(27.0, 0)
    log.robot_stop(27.5, True)
    log.human_event(30.0, "task_completed", 1)
    return log


def test_idle_times_hand_computed() -> None:
    log = two_wp_session()
    assert log.done
    s = log.summary(now=35.0)                    # ends when both are done (30 s), not at `now`
    assert s.complete
    assert s.total_s == pytest.approx(20.0)
    # human: not started 10-11 (1) + wait 20.5-25 (4.5) + finished early 30-30 (0)
    assert s.human_idle_s == pytest.approx(5.5)
    assert s.human_idle_pct == pytest.approx(27.5)
    # robot: stopped 10-13 (3) + 22-24 (2); the stop after its last goal is not double counted;
    # finished early 27-30 (3)
    assert s.robot_stopped_s == pytest.approx(5.0)
    assert s.robot_idle_s == pytest.approx(8.0)
    assert s.robot_idle_pct == pytest.approx(40.0)


def test_distances_and_records_hand_computed() -> None:
    s = two_wp_session().summary(now=30.0)
    assert s.n_distance_samples == 2
    assert s.min_hand_ee_m == pytest.approx(0.2)
    assert s.mean_hand_ee_m == pytest.approx(0.35)
    a, b = s.workpieces
    assert (a.human_start_s, a.human_end_s, a.robot_done_s) == pytest.approx((2.0, 10.0, 17.0))
    assert (b.human_start_s, b.human_end_s, b.robot_done_s) == pytest.approx((16.0, 20.0, 8.0))
    texts = [text for _, text in s.timeline]
    assert texts.count("human finished 'screw' on a") == 1
    assert [t for t, _ in s.timeline] == sorted(t for t, _ in s.timeline)
    kinds = {(iv.agent, iv.kind) for iv in s.intervals}
    assert {("human", "task"), ("human", "wait"), ("robot", "stopped"), ("robot", "finished_early")} <= kinds


def test_incomplete_session_runs_to_now() -> None:
    log = two_wp_session()
    partial = SessionLog(2, 10.0)
    for t, kind, wp in log.human_events:
        if t <= 15.0:
            partial.human_event(t, kind, wp)
    partial.robot_stop(10.0, True)
    partial.robot_stop(13.0, False)
    partial.robot_stop(14.0, True)            # still stopped at `now`
    s = partial.summary(now=15.0)
    assert not s.complete
    assert s.total_s == pytest.approx(5.0)
    assert s.human_idle_s == pytest.approx(1.0)   # only "not started" 10-11
    assert s.robot_idle_s == pytest.approx(4.0)   # 10-13 and the open stop 14-15
    assert s.robot_idle_pct == pytest.approx(80.0)


def test_summary_serialises_and_prints() -> None:
    s = two_wp_session().summary(now=30.0)
    doc = json.loads(s.to_json())
    assert doc["robot_idle_pct"] == pytest.approx(40.0)
    assert doc["workpieces"][0]["name"] == "a"
    table = s.table()
    assert "robot idle 8.0 s (40.0 %)" in table
    assert "human idle 5.5 s (27.5 %)" in table


def test_bad_inputs_are_rejected() -> None:
    log = SessionLog(2, 0.0)
    with pytest.raises(InputError):
        log.human_event(1.0, "task_completed", 5)
    with pytest.raises(InputError):
        log.human_event(1.0, "dancing", 0)
    with pytest.raises(InputError):
        log.robot_goal_done(1.0, -1)
    with pytest.raises(InputError):
        log.hand(1.0, [float("nan"), 0.0, 0.0])
    with pytest.raises(InputError):
        SessionLog(2, 0.0, wp_names=["only one"])
