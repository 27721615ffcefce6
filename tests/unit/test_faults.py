"""The fault campaign's ROS-free side (hrc_tool.experiment.faults): catalogue, online measures, verdict, table."""

from __future__ import annotations

import math

import pytest

from hrc_tool.experiment.faults import (
    CATALOGUE,
    Fault,
    SpeedTrack,
    StaleTracker,
    log_class,
    log_volume,
    max_in,
    precedence_early,
    respawns,
    select,
    table,
    verdict,
)


def test_the_catalogue_covers_the_issue_and_prefixes_select():
    kills = {f.target for f in select(["kill"])}
    assert kills == {"human_goal_prediction", "robot_goal", "robot_stop", "robot_twist", "safety", "perception",
                     "skeleton_playback", "robot_sim"}
    assert {f.kind for f in CATALOGUE.values()} == {"kill", "freeze", "dropout", "flood", "malformed", "master_restart",
                                                   "clock_back"}
    assert [f.name for f in select(["flood", "kill robot_goal", "flood 10x"])] == ["flood 10x", "kill robot_goal"]
    with pytest.raises(ValueError, match=r"unknown fault 'nope'"):
        select(["nope"])
    with pytest.raises(ValueError, match=r"cannot kill 'rviz'"):
        Fault("x", "kill", target="rviz")
    with pytest.raises(ValueError, match=r"kind 'melt' is not one of"):
        Fault("x", "melt")


def test_dropout_windows_are_5_s_apart():
    f = CATALOGUE["dropouts 0.3-2 s"]
    assert f.windows() == [(10.0, 10.3), (15.0, 16.0), (20.0, 22.0)]
    assert CATALOGUE["flood 10x"].windows() == [(10.0, 15.0)]


def test_stale_tracker_gaps_open_end_duplicates_and_clock_jump_back():
    tr = StaleTracker(0.2)
    for t in (0.0, 0.1, 0.2, 0.7, 0.8):     # a 0.5 s gap: stale from 0.4 to 0.7
        tr.arrival(t)
    assert tr.periods == [(pytest.approx(0.4), 0.7)]
    tr.arrival(0.75)                         # a duplicate or a late copy: nothing changes
    assert tr.last == 0.8
    assert tr.close(1.2) == [(pytest.approx(0.4), 0.7), (pytest.approx(1.0), 1.2)]   # open at the end
    tr.arrival(1.3)
    tr.arrival(0.5)                          # one message after a /clock jump back ...
    tr.arrival(1.4)                          # ... and the clock goes on: no gap
    assert tr.periods == [(pytest.approx(0.4), 0.7), (pytest.approx(1.0), 1.3)] and tr.last == 1.4


def test_speed_track_hand_computed_and_skips_backward_and_nan():
    sp = SpeedTrack(min_dt_s=0.05)
    sp.pose(0.0, 0.0, 0.0, 0.0)
    sp.pose(0.02, 0.5, 0.0, 0.0)            # under min_dt: no sample
    sp.pose(0.1, 0.003, 0.004, 0.0)         # 5 mm in 0.1 s
    sp.pose(float("nan"), 0.0, 0.0, 0.0)
    sp.pose(0.05, 0.0, 0.0, 0.0)            # back in time (a /clock jump of one message): ignored
    sp.pose(0.2, 0.003, 0.004, 0.01)        # 10 mm in 0.1 s from the 0.1 s sample
    assert sp.samples == [(0.1, pytest.approx(0.05)), (0.2, pytest.approx(0.1))]


def test_max_in_periods_with_grace():
    samples = [(0.1, 1.0), (0.5, 2.0), (1.0, 3.0), (2.0, 4.0)]
    assert max_in(samples, [(0.0, 1.0)]) == 3.0
    assert max_in(samples, [(0.0, 1.0)], grace_s=0.6) == 3.0
    assert max_in(samples, [(0.0, 0.9)], grace_s=0.6) is None
    assert max_in(samples, []) is None


def test_precedence_early_both_directions():
    summary = {"workpieces": [
        {"wp": 0, "robot_done_s": 20.0, "human_start_s": 5.0},     # robot constraint, T_min 12: fine (17 s)
        {"wp": 1, "robot_done_s": 10.0, "human_start_s": 5.0},     # robot constraint, done 5 s after: early
        {"wp": 2, "robot_done_s": 30.0, "human_start_s": 25.0},    # human constraint, started before the robot: early
        {"wp": 3, "robot_done_s": 3.0, "human_start_s": None},     # free
    ]}
    early = precedence_early(summary, [1, 1, 2, 3], [12.0, 12.0, 12.0, 12.0])
    assert early == ["WP 1 robot goal at 10.0 s, human started 5.0 s, T_min 12.0 s",
                     "WP 2 human started at 25.0 s before the robot goal (30.0)"]
    assert precedence_early(summary, None, None) == []


def test_respawns_from_roslaunch_output():
    log = "[robot_goal-5] restarting process\nxx\n[robot_goal-5] restarting process\n[perception-8] restarting process\n"
    assert respawns(log) == {"robot_goal": 2, "perception": 1}


def test_log_class_strips_node_and_suppressed_suffix():
    a = "/safety: rejecting robot/twist: twist must be 6 finite numbers, got [0.1, 0.0]: zero twist"
    b = a.replace("[0.1, 0.0]", "[nan, 2.0, 3.0]") + " [41 more 'rejecting robot/twist' line(s) suppressed in the last 5 s]"
    assert log_class("/safety", a).startswith("rejecting robot/twist: twist must be # finite numbers")
    assert log_class("/safety", b) == log_class("/safety", a).replace("[#, #]", "[#, #, #]")


def test_log_volume_bound_one_per_period_plus_summary():
    lines = [(10.0 + 0.1 * k, "/robot_goal", f"/robot_goal: ignoring robot/goal_done: index {k} out of range") for k in range(4)]
    v = log_volume(lines, (10.0, 15.0), 5.0)
    # window 10..20 s (5 s held + one period): floor(10 / 5) + 1 = 3 lines, + 1 summary = 4
    assert v["bound"] == 4 and v["max_per_class"] == 4 and v["ok"] and v["per_node"] == {"/robot_goal": 4}
    v = log_volume(lines + [(12.0, "/robot_goal", "/robot_goal: ignoring robot/goal_done: index 9 out of range")],
                   (10.0, 15.0), 5.0)
    assert not v["ok"] and v["worst"] == ["/robot_goal", "ignoring robot/goal_done: index # out of range"]
    assert log_volume([(30.0, "/a", "x")], (10.0, 15.0), 5.0)["lines"] == 0


def _session(**inject) -> dict:
    base = {"held": [[20.0, 25.0]], "held_wall": [100.0, 103.0], "stale": [], "speeds": [[21.0, 0.05], [30.0, 0.2]],
            "rosout": [], "violations": 0, "constraints": [1, 3, 2, 1], "t_min": [12.0] * 4, "log_period_s": 5.0}
    base.update(inject)
    return {"summary": {"complete": True, "total_s": 101.5, "workpieces": []}, "inject": base, "launch_log": ""}


def test_verdict_ok_and_each_failure():
    f = CATALOGUE["flood 10x"]
    v = verdict(f, 0, _session())
    assert v.ok and v.completed and v.total_s == 101.5 and v.max_speed_fault == 0.05 and v.max_speed_stale is None
    moving = verdict(f, 0, _session(stale=[[20.0, 22.0, "/human/skeleton"]], speeds=[[20.2, 0.3], [21.0, 0.004]]))
    assert not moving.ok and moving.max_speed_stale == 0.004 and "robot moved 4.0 mm/s with a stale input" in moving.notes
    assert "/human/skeleton stale 20.00-22.00 s: robot at 4.0 mm/s" in moving.notes
    still = verdict(f, 0, _session(stale=[[20.0, 22.0]], speeds=[[20.2, 0.3], [21.0, 0.0005]]))
    assert still.ok and still.max_speed_stale == 0.0005          # the 0.3 m/s sample is in the 0.5 s grace
    assert not verdict(f, 0, _session(violations=1)).ok
    loop = _session()
    loop["launch_log"] = "[safety-2] restarting process\n" * 4
    assert verdict(f, 0, loop).crash_loop == ["safety x4"] and not verdict(f, 0, loop).ok
    kill = CATALOGUE["kill safety"]
    assert verdict(kill, 0, loop).crash_loop == [] and verdict(kill, 0, loop).ok   # one of the 4 is the kill: 3 beyond
    loop["launch_log"] = "[safety-2] restarting process\n" * 5
    assert verdict(kill, 0, loop).crash_loop == ["safety x5"]


def test_incomplete_session_is_ok_only_with_a_reason_it_cannot_complete():
    f = CATALOGUE["kill skeleton_playback"]
    s = _session()
    s["summary"] = {"complete": False, "total_s": 160.0, "workpieces": []}
    v = verdict(f, 0, s)
    assert not v.ok and v.reason == "not complete when session_monitor's timeout ended it (160.0 s after ready)"
    stalled = dict(s, inject=dict(s["inject"], stalled=[0]))
    assert verdict(f, 0, stalled).reason.startswith("WP 0 stalled (Algorithm I: a robot constraint the human left")
    s_none = dict(s, summary=None)
    assert verdict(f, 0, s_none).reason == "did not complete (no reason known)"
    s["inject"].update(cannot_complete=True, reason="/skeleton_playback is not respawned (respawn=false)")
    v = verdict(f, 0, s)
    assert v.ok and not v.completed and v.total_s is None and v.reason.startswith("/skeleton_playback is not respawned")


def test_table_pools_seeds():
    f = CATALOGUE["flood 10x"]
    a, b = verdict(f, 0, _session()), verdict(f, 1, _session(speeds=[[22.0, 0.08]]))
    text = table([a, b])
    lines = text.splitlines()
    assert lines[0].startswith("| fault | sessions | completed |") and len(lines) == 3
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[:6] == ["flood 10x", "2", "2/2", "101.5", "0", "80.0"] and cells[9] == "ok"
    assert math.isclose(float(cells[5]), 80.0)
