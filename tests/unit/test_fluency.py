"""The measures of fluency and the contact exposure on hand-made timelines, against hand-computed values
(hrc_tool.experiment.measures, session_log, safety_measures)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hrc_common.errors import InputError
from hrc_tool.experiment.measures import (
    FROZEN_CAUSES,
    RobotStatus,
    evaluate,
    frozen_cause,
    twist_hold_cause,
)
from hrc_tool.experiment.measures import human_at_wp as measures_human_at_wp
from hrc_tool.experiment.safety_measures import ContactExposure, closest_parameters
from hrc_tool.experiment.session_log import SessionLog
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS
from hrc_tool.tool.core import NO_TARGET
from tests.unit.test_measures import DONE, EVENTS, HUMAN, ROBOT, UP, ee_track, timeline

S = RobotStatus


def test_twist_reasons_are_told_apart() -> None:
    assert twist_hold_cause("") == ""
    assert twist_hold_cause("stopped: the only possible goal is the human's") == "stop"
    assert twist_hold_cause(NO_TARGET) == "policy"
    assert twist_hold_cause("waiting for the announced completion of the human task on WP 2") == "policy"
    assert twist_hold_cause("retreat: no possible robot goal") == "policy"
    assert twist_hold_cause("no robot/ee_pose yet") == "other"
    assert twist_hold_cause("robot/ee_pose stale (0.31 s old > 0.2 s)") == "other"
    assert twist_hold_cause("invalid input: robot_twist: computed a non-finite twist") == "other"


@pytest.mark.parametrize(("status", "cause"), [
    (S(0.0, (1,), stop=True, safety_reason="protective_stop", safety_scale=0.0, photo_blocked=True), "stop"),
    (S(0.0, (1,), twist_reason="stopped: x"), "stop"),
    (S(0.0, (1,), photo_blocked=True, twist_small=True, safety_reason="protective_stop", safety_scale=0.0), "photo_guard"),
    (S(0.0, (1,), twist_reason=NO_TARGET, safety_reason="protective_stop", safety_scale=0.0), "policy"),
    (S(0.0, (1,), twist_small=True, safety_reason="scaled", safety_scale=0.0), "policy"),
    (S(0.0, (1,), safety_reason="protective_stop", safety_scale=0.0), "ssm"),
    (S(0.0, (1,), safety_reason="scaled", safety_scale=0.1), "ssm"),       # at frozen_scale: held
    (S(0.0, (1,), safety_reason="scaled", safety_scale=0.11), "other"),    # above: the arm was free to move
    (S(0.0, (1,), safety_reason="pfl_limited", safety_scale=0.05), "pfl"),
    (S(0.0, (1,), safety_reason="clamp_guard", safety_scale=0.0), "pfl"),
    # the live /safety/status reason names the binding region in pfl and hybrid
    (S(0.0, (1,), safety_reason="protective_stop:trunk", safety_scale=0.0), "ssm"),
    (S(0.0, (1,), safety_reason="clamp_guard:hand", safety_scale=0.0), "pfl"),
    (S(0.0, (1,), safety_reason="pfl_limited:forearm", safety_scale=0.2), "other"),
    (S(0.0, (1,), safety_reason="no_human", safety_scale=0.0), "other"),
    (S(0.0, (1,), twist_reason="robot/ee_pose stale (0.3 s old > 0.2 s)", twist_small=True), "other"),
])
def test_the_first_stage_that_holds_the_arm_is_charged(status: RobotStatus, cause: str) -> None:
    assert frozen_cause(status, 0.1) == cause


# The EE track of test_measures: still 10-13, moving 13-17, photo wp1 17-18, still 18-22, moving 22-26, photo
# wp0 26-27 (its last task). Statuses by hand: nothing possible 10-11 (idle, not frozen), then one second each of
# stop, SSM (protective stop, 12-13; 13-18 the robot works), policy (no target), SSM (scaled to 5 %), PFL, the
# photo guard, then free.
STATUS = (S(10.0, ()), S(11.0, (1,), stop=True), S(12.0, (1,), safety_reason="protective_stop", safety_scale=0.0),
          S(18.0, (0,), twist_reason=NO_TARGET), S(19.0, (0,), safety_reason="scaled", safety_scale=0.05),
          S(20.0, (0,), safety_reason="pfl_limited", safety_scale=0.0), S(21.0, (0,), photo_blocked=True),
          S(22.0, (0,)))


def with_status(tl, status=STATUS):
    return dataclasses.replace(tl, status=status)


def test_frozen_time_by_cause_hand_computed() -> None:
    m, _ = evaluate(with_status(timeline(EVENTS, DONE)), now=40.0)
    assert m.total_s == pytest.approx(20.0) and m.robot_idle_s == pytest.approx(10.0)
    # idle 10-13 and 18-22 before the last task; 10-11 has no possible goal; the idle after 27 is not "frozen"
    assert m.frozen_s == pytest.approx(6.0) and m.frozen_pct == pytest.approx(30.0)
    assert m.frozen_by_cause_s == pytest.approx({"stop": 1.0, "photo_guard": 1.0, "policy": 1.0, "ssm": 2.0, "pfl": 1.0,
                                                 "other": 0.0})
    assert tuple(m.frozen_by_cause_s) == FROZEN_CAUSES


def test_frozen_while_a_goal_on_another_wp_is_open_leaves_out_the_humans_own_wp() -> None:
    # The human is at wp0 from its reach at 11 s to its task_completed at 20 s. Frozen 6 s (above): 11-13 with
    # wp1 possible (counts), 18-20 with only wp0 possible while the human is there (left out), 20-22 with only wp0
    # possible after the human left it (counts): 4 s, 20 % of the 20 s session.
    m, _ = evaluate(with_status(timeline(EVENTS, DONE)), now=40.0)
    assert m.frozen_s == pytest.approx(6.0)
    assert m.frozen_other_wp_s == pytest.approx(4.0) and m.frozen_other_wp_pct == pytest.approx(20.0)
    # With wp1 possible too from 18 s, a goal elsewhere is open throughout: all 6 s count.
    status = tuple(st._replace(possible=(0, 1)) if st.possible == (0,) else st for st in STATUS)
    m, _ = evaluate(with_status(timeline(EVENTS, DONE), status), now=40.0)
    assert m.frozen_s == pytest.approx(6.0) and m.frozen_other_wp_s == pytest.approx(6.0)
    # Where the human is: a reach abandoned ends its stay; the reach home at 20 s and at 30 s end the others.
    events = [(11.0, "reach_started", 0), (11.5, "reach_abandoned", 0), (12.0, "reach_started", 0)] + EVENTS[1:]
    at = measures_human_at_wp(events, 40.0)
    assert at[0] == pytest.approx([(11.0, 11.5), (12.0, 20.0)]) and at[1] == pytest.approx([(25.0, 30.0)])


def test_without_status_there_is_no_frozen_figure() -> None:
    m, _ = evaluate(timeline(EVENTS, DONE), now=40.0)
    assert m.frozen_s is None and m.frozen_by_cause_s is None and m.frozen_pct is None
    assert m.frozen_other_wp_s is None and m.frozen_other_wp_pct is None


def test_concurrent_activity_hand_computed() -> None:
    # human tasks wp0 12-20, wp1 26-30; robot working: moving 13-17 and 22-26 (a goal open), photos 17-18, 26-27
    # -> overlap 13-18 (5 s) + 26-27 (1 s)
    m, _ = evaluate(with_status(timeline(EVENTS, DONE)), now=40.0)
    assert m.concurrent_s == pytest.approx(6.0) and m.concurrent_pct == pytest.approx(30.0)
    # motion while no goal is open is no work: nothing possible from 15 s on cuts 15-17 and 22-26
    status = (S(10.0, (1,)), S(15.0, ()))
    m, _ = evaluate(with_status(timeline(EVENTS, DONE), status), now=40.0)
    assert m.concurrent_s == pytest.approx(2.0 + 1.0 + 1.0)   # 13-15, photo 17-18, photo 26-27
    # a goal open but the twist retreating to the waiting pose from 14 s: no work either (13-14, photos)
    status = (S(10.0, (1,)), S(14.0, (1,), twist_reason="retreat: no allowed target under the most likely hypothesis"))
    m, _ = evaluate(with_status(timeline(EVENTS, DONE), status), now=40.0)
    assert m.concurrent_s == pytest.approx(1.0 + 1.0 + 1.0)


def test_the_human_waits_for_a_photo_on_a_human_constraint_wp() -> None:
    # wp1 (human constraint) photographed at 24 s, during the wait 20.5-25 that ends in the reach to wp1: 4.5 s
    m, _ = evaluate(timeline(EVENTS, [(1, 24.0), (0, 27.0)]), now=40.0)
    assert m.human_wait_hc_s == pytest.approx(4.5) and m.human_wait_hc_pct == pytest.approx(22.5)
    # photographed before the wait (18 s): the human waited for something else
    m, _ = evaluate(timeline(EVENTS, DONE), now=40.0)
    assert m.human_wait_hc_s == 0.0
    # a wait that never ends while wp1 lacks its photo: counted to now (an unfinished trial)
    events = [e for e in EVENTS if e[0] <= 20.5]
    m, _ = evaluate(timeline(events, [(0, 27.0)]), now=33.0)
    assert not m.complete and m.human_wait_hc_s == pytest.approx(33.0 - 20.5)
    # the same wait with wp1 free (code 3): not a wait for a photo
    m, _ = evaluate(timeline(events, [(0, 27.0)], constraints=(ROBOT, 3)), now=33.0)
    assert m.human_wait_hc_s == 0.0


def test_session_log_status_changes_and_the_photo_guard_check() -> None:
    log = SessionLog(2, 10.0, constraints=(ROBOT, HUMAN))
    goal = (np.array([[0.4, 0.0, 0.2]]), np.array([UP]))
    log.goal_poses([goal, (np.array([[0.4, 0.3, 0.2]]), np.array([UP]))])
    log.ee(10.0, [0.4, 0.0, 0.2], UP)
    log.ee(10.1, [0.4, 0.0, 0.2], UP)                    # standing at wp0's goal pose
    log.status(10.1, possible=[0], twist=np.zeros(6), safety_reason="free", safety_scale=1.0, blocked=[])
    log.status(10.2, twist=np.full(6, 1e-4))             # still small: no new status
    log.status(10.3, blocked=[0])                        # the guard blocks wp0: at its goal pose
    log.status(10.4, blocked=[1])                        # wp1 blocked: not where the EE is
    status = log.timeline().status
    assert [s.t_s for s in status] == [10.1, 10.3, 10.4]
    assert [s.photo_blocked for s in status] == [False, True, False]
    assert status[0].twist_small and status[0].possible == (0,)
    with pytest.raises(InputError, match="twist must be 6 finite"):
        log.status(10.5, twist=[0.0, math.nan, 0, 0, 0, 0])
    # the status is plain data (a JSON array), as the lockstep digest writes it
    assert json.loads(json.dumps(status[1]))[0] == 10.3


def test_a_log_without_possible_goals_reports_no_frozen_time() -> None:
    log = SessionLog(2, 10.0, constraints=(ROBOT, HUMAN))
    for t, xyz in zip(*ee_track(), strict=True):
        log.ee(t, xyz, UP)
    log.robot_stop(11.0, True)
    assert log.timeline().status == () and log.summary(20.0).measures.frozen_s is None


def test_closest_parameters_by_hand() -> None:
    z = np.zeros(3)
    # crossing segments: x-axis 0..1 and a y-parallel one at x = 0.25, z = 1
    s, t = closest_parameters(z, np.array([1.0, 0, 0]), np.array([0.25, -1.0, 1.0]), np.array([0.25, 1.0, 1.0]))
    assert (s, t) == pytest.approx((0.25, 0.5))
    # a point against a segment: its foot, clamped
    assert closest_parameters(np.array([2.0, 1, 0]), np.array([2.0, 1, 0]), z, np.array([1.0, 0, 0])) == (0.0, 1.0)


def skeleton(hand, elbow) -> np.ndarray:
    joints = np.full((N_JOINTS, 3), np.nan)
    joints[JOINT_INDEX["right_hand"]] = hand
    joints[JOINT_INDEX["right_elbow"]] = elbow
    return joints


def test_contact_exposure_hand_computed() -> None:
    """One vertical arm link at x = q[0] (0 to 0.5 m high) against a forearm along x at 0.25 m high, hand at
    x = 0.5: separation 0.5 - a - 0.1 (radii 0.05 each); the hand's end is nearest."""
    def one_link(q):
        a = float(q[0])
        return np.array([[[a, 0.0, 0.0], [a, 0.0, 0.5]]])

    c = ContactExposure(link_radius_m=0.05, forearm_radius_m=0.05, zone_m=0.3, near_hand_m=0.3,
                        pfl_limit=lambda region, q: 0.1, segments=one_link)
    body = skeleton([0.5, 0.0, 0.25], [0.8, 0.0, 0.25])
    for t, a in ((0.0, 0.0), (0.1, 0.02), (0.2, 0.15), (0.3, 0.15), (0.4, 0.17), (0.5, 0.185), (0.6, 0.185)):
        c.add(t, np.array([a, 0, 0, 0, 0, 0]), body)
    m = c.measures()
    # speeds 0.2, 1.3, 0, 0.2, 0.15, 0 m/s at separations 0.38, 0.25, 0.25, 0.23, 0.215, 0.215 m
    assert m.min_separation_m == pytest.approx(0.215) and m.speed_at_min_mps == pytest.approx(0.15)
    assert m.region_at_min == "hand" and m.pfl_limit_at_min_mps == 0.1
    # inside the 0.3 m zone faster than 0.1 m/s: at 0.2 (one sample), then 0.4-0.5 (two): two episodes, 0.3 s
    assert m.pfl_exceedances == 2 and m.pfl_exceedance_s == pytest.approx(0.3)
    # the hand within 0.3 m of the link's surface (a >= 0.15): the fastest there is 1.3 m/s
    assert m.max_speed_near_hand_mps == pytest.approx(1.3)


def test_contact_on_the_forearm_and_without_a_pfl_model() -> None:
    def one_link(q):
        return np.array([[[0.65, 0.0, 0.3], [0.65, 0.0, 0.8]]])   # above the forearm's middle, 5 cm up

    c = ContactExposure(pfl_limit=None, segments=one_link)
    body = skeleton([0.5, 0.0, 0.25], [0.8, 0.0, 0.25])
    c.add(0.0, np.zeros(6), body)
    c.add(0.1, np.zeros(6), body)
    m = c.measures()
    assert m.min_separation_m == pytest.approx(0.0) and m.region_at_min == "lower_arm"   # 0.15 m from the hand
    assert m.pfl_limit_at_min_mps is None and m.pfl_exceedances is None and m.speed_at_min_mps == 0.0
    assert ContactExposure().measures().min_separation_m is None   # nothing measured
