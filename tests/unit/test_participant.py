"""Simulated participant: reaching profile, constraints, waiting for the robot, determinism, playback."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_common.geometry import camera_looking_at, transform_points
from hrc_tool.human.body import elbow_position
from hrc_tool.human.motion import TrackerNoise, min_jerk
from hrc_tool.human.participant import ParticipantStep, SimulatedParticipant, run_until_done
from hrc_tool.human.participant_params import (
    FINISHED,
    HOME,
    IDLE,
    REACH_ABANDONED,
    REACH_STARTED,
    TASK_COMPLETED,
    TASK_STARTED,
    WAIT_STARTED,
    ParticipantParams,
    ParticipantScene,
    TaskTime,
    draw_participant_params,
    min_task_times,
)
from hrc_tool.human.playback import PlaybackSchedule
from hrc_tool.human.session_file import SkeletonSession
from hrc_tool.human.skeleton import JOINT_INDEX, NOT_TRACKED, closest_hand

# Table 1-like station (robot_base, m): four WPs in a row, constraints robot, free, human, robot.
WP_XYZ = np.array([[0.45, y, 0.035] for y in (-0.3, -0.1, 0.1, 0.3)])
CONSTRAINTS = (1, 3, 2, 1)
HUMAN_CONSTRAINED_WP = 2
HOME_HAND = np.array([0.9, 0.0, 0.15])
FASTEN, MEASURE, UNFASTEN = TaskTime(18.0, 3.0, 12.0), TaskTime(12.0, 2.0, 8.0), TaskTime(15.0, 3.0, 10.0)
TABLE1_TIMES = (FASTEN, MEASURE, UNFASTEN, FASTEN)
SHORT_TIMES = (TaskTime(2.0, 0.5, 1.0),) * 4  # keeps the property tests fast
T_BASE_TRACKER = camera_looking_at([2.4, 0.0, 0.8], [0.7, 0.0, 0.1])
FAR_EE = np.array([0.15, 0.0, 0.5])  # robot EE parked near its base, on no WP
RATE_HZ = 30.0
QUIET = dataclasses.replace(
    ParticipantParams(), noise=TrackerNoise(0.0, 0.0, 0.0, 0.0), frame_dropout_probability=0.0, latency_s=0.0
)


def scene(task_times: Sequence[TaskTime] = TABLE1_TIMES, constraints: Sequence[int] = CONSTRAINTS,
          wp_xyz: np.ndarray = WP_XYZ) -> ParticipantScene:
    return ParticipantScene(wp_xyz, tuple(constraints), tuple(task_times), HOME_HAND, T_BASE_TRACKER)


class FakeRobot:
    """Reports goal_done for each WP at a given time and holds its EE on WPs during given intervals."""

    def __init__(self, done_at: dict[int, float], visits: Sequence[tuple[int, float, float]] = ()):
        self.done_at = dict(done_at)
        self.visits = list(visits)
        self.reported: set[int] = set()
        self.ee_log: dict[float, np.ndarray] = {}

    def ee(self, now: float) -> np.ndarray:
        for wp, start, end in self.visits:
            if start <= now < end:
                return WP_XYZ[wp] + [0.0, 0.0, 0.2]
        return FAR_EE

    def __call__(self, now: float, previous: ParticipantStep | None) -> tuple[list[int], np.ndarray]:
        done = [wp for wp, t in self.done_at.items() if now >= t and wp not in self.reported]
        self.reported.update(done)
        ee = self.ee(now)
        self.ee_log[now] = ee
        return done, ee


def run(seed: int, task_times: Sequence[TaskTime] = TABLE1_TIMES, robot: FakeRobot | None = None,
        params: ParticipantParams | None = None, the_scene: ParticipantScene | None = None,
        max_s: float = 300.0) -> tuple[SimulatedParticipant, list[ParticipantStep]]:
    the_scene = the_scene or scene(task_times)
    params = params or draw_participant_params(seed, the_scene.n_wp)
    participant = SimulatedParticipant(the_scene, params, np.random.default_rng(seed))
    robot = robot if robot is not None else FakeRobot({HUMAN_CONSTRAINED_WP: 5.0})
    return participant, run_until_done(participant, max_duration_s=max_s, rate_hz=RATE_HZ, robot=robot)


def events(steps: list[ParticipantStep], kind: str | None = None) -> list:
    return [e for s in steps for e in s.events if kind is None or e.kind == kind]


# --- motion -----------------------------------------------------------------------------------


def test_min_jerk_profile_bell_shaped() -> None:
    duration = 0.9
    t = np.linspace(0.0, duration, 901)
    path = min_jerk(np.zeros(3), np.array([0.45, -0.3, 0.0]), duration, t)
    speed = np.linalg.norm(np.gradient(path, t, axis=0), axis=1)
    distance = np.hypot(0.45, 0.3)
    assert speed[0] == pytest.approx(0.0, abs=1e-3) and speed[-1] == pytest.approx(0.0, abs=1e-3)
    assert t[int(np.argmax(speed))] == pytest.approx(duration / 2, abs=0.002)
    assert speed.max() == pytest.approx(1.875 * distance / duration, rel=1e-3)  # 15/8 d/T at mid-time


def test_participant_reaches_are_minimum_jerk_at_30hz() -> None:
    _, steps = run(seed=1, task_times=SHORT_TIMES, params=QUIET)
    times = np.array([s.time_s for s in steps])
    hand = np.array([s.true_hand_xyz for s in steps])
    starts = events(steps, REACH_STARTED)
    ends = [e for e in events(steps) if e.kind in (TASK_STARTED, FINISHED)]
    assert len(starts) == len(ends) == 5
    for start, end in zip(starts, ends, strict=True):
        k0, k1 = int(np.searchsorted(times, start.time_s)), int(np.searchsorted(times, end.time_s))
        speed = np.linalg.norm(np.diff(hand[k0:k1 + 1], axis=0), axis=1) * RATE_HZ
        duration = end.time_s - start.time_s
        assert 0.5 - 1e-9 <= duration <= 1.5 + 1 / RATE_HZ
        assert speed[0] < 0.1 * speed.max() and speed[-1] < 0.15 * speed.max()
        peak_t = start.time_s + (int(np.argmax(speed)) + 0.5) / RATE_HZ
        assert peak_t - start.time_s == pytest.approx(duration / 2, abs=1.5 / RATE_HZ)
        assert 0.3 < speed.max() < 2.0  # m/s, human reaching range


# --- state machine ------------------------------------------------------------------------------


def test_full_session_does_every_task_once_and_returns_home() -> None:
    participant, steps = run(seed=7)
    assert steps[-1].finished and participant.finished
    started, completed = events(steps, TASK_STARTED), events(steps, TASK_COMPLETED)
    assert sorted(e.wp for e in started) == sorted(e.wp for e in completed) == [0, 1, 2, 3]
    for record in participant.completed_tasks:
        assert record.end_s - record.start_s >= TABLE1_TIMES[record.wp].min_s
    assert events(steps)[-1].kind == FINISHED
    np.testing.assert_array_equal(steps[-1].true_hand_xyz, HOME_HAND)
    assert all(s.target_wp == e.wp for s in steps for e in s.events if e.kind == TASK_STARTED)
    np.testing.assert_array_equal(min_task_times(TABLE1_TIMES), [12.0, 8.0, 10.0, 12.0])


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    done_at=st.floats(0.0, 25.0),
    visits=st.lists(st.tuples(st.integers(0, 3), st.floats(0.0, 20.0), st.floats(0.1, 6.0)), max_size=4),
)
def test_never_starts_human_constraint_wp_before_goal_done(seed: int, done_at: float,
                                                           visits: list[tuple[int, float, float]]) -> None:
    robot = FakeRobot({HUMAN_CONSTRAINED_WP: done_at}, [(wp, t, t + d) for wp, t, d in visits])
    participant, steps = run(seed, SHORT_TIMES, robot, max_s=120.0)
    assert participant.finished
    for event in events(steps, TASK_STARTED):
        if CONSTRAINTS[event.wp] == 2:
            assert event.time_s >= done_at
        assert not participant.robot_on_wp(robot.ee_log[event.time_s], event.wp)


def test_waits_while_robot_ee_is_at_the_wp() -> None:
    one_wp = scene(task_times=(TaskTime(3.0, 0.0, 3.0),), constraints=(3,), wp_xyz=WP_XYZ[:1])
    robot = FakeRobot({}, [(0, 0.0, 8.0)])
    participant, steps = run(seed=3, robot=robot, params=QUIET, the_scene=one_wp)
    (started,) = events(steps, TASK_STARTED)
    assert started.time_s >= 8.0
    waiting = [s for s in steps if s.time_s < 8.0]
    assert all(s.state == IDLE for s in waiting)
    assert any(e.kind == WAIT_STARTED for s in waiting for e in s.events)
    np.testing.assert_allclose([s.true_hand_xyz for s in waiting], np.tile(HOME_HAND, (len(waiting), 1)))
    assert participant.finished


def test_goes_elsewhere_while_robot_is_on_its_preferred_wp() -> None:
    params = dataclasses.replace(QUIET, order_preference=(1, 0, 2, 3), order_noise=0.0)
    robot = FakeRobot({HUMAN_CONSTRAINED_WP: 0.0}, [(1, 0.0, 10.0)])
    _, steps = run(seed=0, task_times=SHORT_TIMES, robot=robot, params=params)
    order = [e.wp for e in events(steps, TASK_STARTED)]
    assert order[0] == 0 and 1 in order


def test_withdraws_when_robot_arrives_during_the_reach() -> None:
    one_wp = scene(task_times=(TaskTime(2.0, 0.0, 2.0),), constraints=(3,), wp_xyz=WP_XYZ[:1])
    robot = FakeRobot({}, [(0, 1.3, 6.0)])  # reach starts at 1.0 s and lasts >= 0.5 s
    _, steps = run(seed=5, robot=robot, params=QUIET, the_scene=one_wp)
    kinds = [e.kind for e in events(steps)]
    assert kinds[:3] == [REACH_STARTED, REACH_ABANDONED, REACH_STARTED]
    abandoned = events(steps, REACH_ABANDONED)[0]
    assert abandoned.wp == 0
    assert events(steps, TASK_STARTED)[0].time_s >= 6.0


# --- skeleton output ------------------------------------------------------------------------------


def test_skeleton_is_plausible_and_working_hand_is_closest() -> None:
    participant, steps = run(seed=11, task_times=SHORT_TIMES, params=QUIET)
    b = participant.params.body
    j = JOINT_INDEX
    for s in steps:
        joints = s.true_joints_xyz
        for side in ("left", "right"):
            upper = np.linalg.norm(joints[j[f"{side}_elbow"]] - joints[j[f"{side}_shoulder"]])
            fore = np.linalg.norm(joints[j[f"{side}_hand"]] - joints[j[f"{side}_elbow"]])
            assert upper == pytest.approx(b.upper_arm_m * b.height_scale, abs=1e-6)
            assert fore == pytest.approx(b.forearm_m * b.height_scale, abs=1e-6)
        np.testing.assert_array_equal(joints[j[f"{s.hand_side}_hand"]], s.true_hand_xyz)
        assert joints[j["torso"], 0] > WP_XYZ[:, 0].max() + 0.1  # standing opposite the robot
        assert joints[j["head"], 2] > joints[j["torso"], 2] > joints[j["left_knee"], 2] > joints[j["left_foot"], 2]
        np.testing.assert_allclose(closest_hand(s.frame, T_BASE_TRACKER), s.true_hand_xyz, atol=1e-9)
    feet = np.array([s.true_joints_xyz[j["right_foot"]] for s in steps])
    assert np.ptp(feet, axis=0).max() == 0.0


def test_frame_is_in_tracker_frame_and_delayed_by_latency() -> None:
    params = dataclasses.replace(QUIET, latency_s=0.1)
    _, steps = run(seed=2, task_times=SHORT_TIMES, params=params)
    for k in range(3, len(steps)):
        in_base = transform_points(T_BASE_TRACKER, steps[k].frame.positions_m)
        np.testing.assert_allclose(in_base, steps[k - 3].true_joints_xyz, atol=1e-9)  # 0.1 s = 3 frames


def test_noise_and_dropouts() -> None:
    params = dataclasses.replace(draw_participant_params(4, 4), frame_dropout_probability=0.05)
    _, steps = run(seed=4, task_times=SHORT_TIMES, params=params)
    lost = [s for s in steps if np.all(s.frame.tracking == NOT_TRACKED)]
    assert 0 < len(lost) < 0.15 * len(steps)
    assert all(closest_hand(s.frame, T_BASE_TRACKER) is None for s in lost)
    assert all(np.all(np.isnan(s.frame.positions_m)) for s in lost)
    errors = [np.linalg.norm(h - s.true_hand_xyz) for s in steps[60:]
              if s.state == "working" and (h := closest_hand(s.frame, T_BASE_TRACKER)) is not None]
    assert 0.01 < float(np.median(errors)) < 0.05  # ~1.5 cm per axis


# --- determinism and recording ------------------------------------------------------------------


def test_same_seed_same_session() -> None:
    p1, steps1 = run(seed=42)
    p2, steps2 = run(seed=42)
    assert p1.params == p2.params
    assert events(steps1) == events(steps2)
    assert p1.session() == p2.session()
    np.testing.assert_array_equal([s.true_hand_xyz for s in steps1], [s.true_hand_xyz for s in steps2])


def test_different_seeds_differ() -> None:
    p1, steps1 = run(seed=1, task_times=SHORT_TIMES)
    p2, steps2 = run(seed=2, task_times=SHORT_TIMES)
    assert p1.params != p2.params
    assert p1.session() != p2.session()
    assert [(e.kind, e.wp, e.time_s) for e in events(steps1)] != [(e.kind, e.wp, e.time_s) for e in events(steps2)]
    drawn = {draw_participant_params(seed, 4).order_preference for seed in range(30)}
    assert len(drawn) > 3


def test_recorded_session_plays_back_identically(tmp_path: Path) -> None:
    participant, steps = run(seed=9, task_times=SHORT_TIMES)
    loaded = SkeletonSession.load(participant.session({"seed": 9}).save(tmp_path / "p.npz"))
    assert loaded.metadata["seed"] == 9 and loaded.metadata["source"] == "hrc_tool.participant"
    assert [t[0] for t in loaded.metadata["tasks"]] == [r.wp for r in participant.completed_tasks]
    schedule = PlaybackSchedule(loaded, start_time_s=steps[0].time_s)
    for step in steps:
        (frame,) = schedule.due_frames(step.time_s)
        assert frame == step.frame
        a, b = closest_hand(frame, T_BASE_TRACKER), closest_hand(step.frame, T_BASE_TRACKER)
        assert (a is None and b is None) or np.array_equal(a, b)
    assert schedule.finished


# --- bad input ---------------------------------------------------------------------------------


def test_bad_inputs_are_rejected() -> None:
    participant = SimulatedParticipant(scene(), QUIET, np.random.default_rng(0))
    participant.step(0.0)
    with pytest.raises(InputError, match="time must increase"):
        participant.step(0.0)
    with pytest.raises(InputError, match="goal_done"):
        participant.step(0.1, goal_done=[4])
    with pytest.raises(InputError, match="robot EE"):
        participant.step(0.2, robot_ee_xyz=[np.nan, 0.0, 0.0])
    with pytest.raises(InputError, match="task_times"):
        scene(task_times=TABLE1_TIMES[:3])
    with pytest.raises(InputError, match="constraints"):
        scene(constraints=(1, 2, 3, 4))
    with pytest.raises(InputError, match="permutation"):
        SimulatedParticipant(scene(), dataclasses.replace(QUIET, order_preference=(0, 0, 1, 2)),
                             np.random.default_rng(0))
    with pytest.raises(ValueError, match="handedness"):
        ParticipantParams(handedness="both")
    with pytest.raises(ValueError, match="reach_duration_s"):
        ParticipantParams(reach_duration_s=(1.5, 0.5))
    with pytest.raises(InputError, match="task time"):
        TaskTime(10.0, -1.0, 5.0)
    with pytest.raises(InputError, match="no frames"):
        SimulatedParticipant(scene(), QUIET, np.random.default_rng(0)).session()


def test_task_time_draws_respect_minimum() -> None:
    rng = np.random.default_rng(0)
    draws = np.array([FASTEN.draw(rng) for _ in range(2000)])
    assert draws.min() >= 12.0
    assert 17.5 < draws.mean() < 19.5
    assert np.mean([FASTEN.draw(rng, 1.2) for _ in range(500)]) > draws.mean() + 2.0


def test_elbow_ik_hand_computed() -> None:
    # Shoulder at origin, hand at (0.5, 0, 0), bones 0.3 and 0.4: a 3-4-5 triangle, elbow bent downward.
    elbow = elbow_position(np.zeros(3), np.array([0.5, 0.0, 0.0]), 0.3, 0.4, np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(elbow, [0.18, 0.0, -0.24], atol=1e-12)


def test_idle_at_start_then_reaches() -> None:
    participant = SimulatedParticipant(scene(), QUIET, np.random.default_rng(0))
    first = participant.step(10.0, robot_ee_xyz=FAR_EE)
    assert first.state == IDLE and first.target_wp == HOME and first.events == ()
    later = participant.step(10.0 + QUIET.start_delay_s, robot_ee_xyz=FAR_EE)
    assert [e.kind for e in later.events] == [REACH_STARTED]
    assert later.target_wp == 0 and later.state == "reaching"


def test_a_wp_moved_before_its_reach_is_reached_at_its_new_place() -> None:
    moved = WP_XYZ.copy()
    moved[1] += [0.12, 0.0, 0.0]      # wp2 slid 12 cm towards the person before any reach
    participant = SimulatedParticipant(scene(SHORT_TIMES), QUIET, np.random.default_rng(3))
    participant.move_workpieces(moved, np.zeros(4))
    steps = run_until_done(participant, max_duration_s=120.0, rate_hz=RATE_HZ, robot=FakeRobot({HUMAN_CONSTRAINED_WP: 1.0}))
    hand_at_start = {e.wp: s.true_hand_xyz for s in steps for e in s.events if e.kind == TASK_STARTED}
    assert sorted(hand_at_start) == [0, 1, 2, 3]
    to_new = np.linalg.norm(hand_at_start[1][:2] - moved[1, :2])
    to_old = np.linalg.norm(hand_at_start[1][:2] - WP_XYZ[1, :2])
    assert to_new < 0.03 and to_old > 0.09, (to_new, to_old)
    for wp in (0, 2, 3):   # the others where they were
        assert np.linalg.norm(hand_at_start[wp][:2] - WP_XYZ[wp, :2]) < 0.03
    with pytest.raises(InputError, match=r"participant: \(3, 3\) WP positions for a scene of \(4, 3\)"):
        participant.move_workpieces(moved[:3])
    with pytest.raises(InputError, match="workpiece positions"):
        participant.move_workpieces(np.full((4, 3), np.nan))
    np.testing.assert_allclose(participant.scene.wp_xyz, moved)   # a refused update changes nothing
