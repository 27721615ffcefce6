"""Core of skeleton_playback: playback and participant sources, closest hand in robot_base, configs,
the lockstep robot stand-in and the committed regression session."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.errors import InputError
from hrc_common.geometry import invert_transform, quat_to_matrix, transform_points
from hrc_common.scene import load_scene
from hrc_common.validation import HUMAN_CONSTRAINT, ROBOT_CONSTRAINT
from hrc_tool.experiment.lockstep import LockstepRobot, record_lockstep
from hrc_tool.human.participant import run_until_done
from hrc_tool.human.participant_params import TASK_COMPLETED, TASK_STARTED, ParticipantPopulation
from hrc_tool.human.playback import ParticipantSource, PlaybackSource
from hrc_tool.human.population import make_participant, participant_scene, population_from_config, scale_task_times
from hrc_tool.human.session_file import SkeletonSession
from hrc_tool.human.skeleton import JOINT_INDEX, LEFT_HAND, N_JOINTS, NOT_TRACKED, RIGHT_HAND, TRACKED, SkeletonFrame
from hrc_tool.human.tracking import forearm_quaternion, process_frame, track_frame

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "catkin_ws/src/hrc_tool"
SCENE = load_scene(PKG / "config/scenes/table1.yaml")
EXTRINSICS = load_extrinsics(ROOT / "catkin_ws/src/hrc_tool/config/extrinsics/sim_tracker.yaml")
T_BASE_TRACKER = EXTRINSICS.T_parent_child
RECORDED = ROOT / "tests/data/participant_seed7_short.npz"


def pscene(scale: float = 1.0):
    s = participant_scene(SCENE, T_BASE_TRACKER, EXTRINSICS.child_frame)
    return s if scale == 1.0 else scale_task_times(s, scale)


def frame_with_hands(left_base, right_base, left_state=TRACKED, right_state=TRACKED, t: float = 0.0) -> SkeletonFrame:
    """A frame whose hands are at the given robot_base points (other joints near the participant)."""
    base = np.tile([1.1, 0.0, 0.3], (N_JOINTS, 1))
    base[LEFT_HAND], base[RIGHT_HAND] = left_base, right_base
    base[JOINT_INDEX["right_elbow"]] = np.asarray(right_base) + [0.3, 0.0, 0.0]
    base[JOINT_INDEX["left_elbow"]] = np.asarray(left_base) + [0.0, 0.3, 0.0]
    tracking = np.full(N_JOINTS, TRACKED, dtype=np.int8)
    tracking[LEFT_HAND], tracking[RIGHT_HAND] = left_state, right_state
    return SkeletonFrame(t, transform_points(invert_transform(T_BASE_TRACKER), base), tracking)


# --- closest hand in robot_base ---------------------------------------------------------------


def test_closest_hand_in_robot_base_hand_computed() -> None:
    # left 0.5 m from the base, right 0.6 m: left wins; its forearm points -y -> yaw -90 deg.
    frame = frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0])
    joints, hand, quat, problems = process_frame(frame, T_BASE_TRACKER)
    assert hand is not None and hand.side == "left"
    assert hand.distance_m == pytest.approx(0.5)
    np.testing.assert_allclose(hand.xyz_base, [0.3, 0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(joints[RIGHT_HAND], [0.6, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(quat)[:, 0], [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(quat)[:, 2], [0.0, 0.0, 1.0], atol=1e-12)
    assert problems == ()
    # measured from another robot point (the right hand is closer to x = 1)
    _, hand, _, _ = process_frame(frame, T_BASE_TRACKER, robot_xyz=[1.0, 0.0, 0.0])
    assert hand is not None and hand.side == "right"


def test_lost_hands_give_no_hand_and_nan_joints() -> None:
    frame = frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0], left_state=NOT_TRACKED)
    joints, hand, _, problems = process_frame(frame, T_BASE_TRACKER)
    assert hand is not None and hand.side == "right"          # the other hand is still usable
    assert np.all(np.isnan(joints[LEFT_HAND]))
    assert "left_hand" in problems[0]
    positions = frame.positions_m.copy()
    positions[RIGHT_HAND] = np.nan
    both_lost = SkeletonFrame(0.0, positions, frame.tracking)
    _, hand, quat, problems = process_frame(both_lost, T_BASE_TRACKER)
    assert hand is None
    np.testing.assert_array_equal(quat, [0.0, 0.0, 0.0, 1.0])
    assert any("NaN" in p for p in problems)


def test_track_frame_is_process_frame_without_orientation_and_problems() -> None:
    for frame in (frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0]),
                  frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0], left_state=NOT_TRACKED)):
        joints, hand = track_frame(frame, T_BASE_TRACKER, robot_xyz=[1.0, 0.0, 0.0])
        joints_ref, hand_ref, _, _ = process_frame(frame, T_BASE_TRACKER, robot_xyz=[1.0, 0.0, 0.0])
        np.testing.assert_array_equal(joints, joints_ref)
        assert hand is not None and hand_ref is not None and hand.side == hand_ref.side == "right"
        np.testing.assert_array_equal(hand.xyz_base, hand_ref.xyz_base)


def test_forearm_quaternion() -> None:
    np.testing.assert_allclose(forearm_quaternion(np.zeros(3), np.array([2.0, 0.0, 0.0])), [0, 0, 0, 1], atol=1e-12)
    np.testing.assert_array_equal(forearm_quaternion(np.zeros(3), np.array([np.nan, 0.0, 0.0])), [0, 0, 0, 1])
    q = forearm_quaternion(np.zeros(3), np.array([0.0, 0.0, -1.0]))  # pointing straight down
    np.testing.assert_allclose(quat_to_matrix(q)[:, 0], [0.0, 0.0, -1.0], atol=1e-12)


# --- playback -------------------------------------------------------------------------------------


def test_playback_of_committed_session_timing_and_content() -> None:
    session = SkeletonSession.load(RECORDED)
    source = PlaybackSource(session, T_BASE_TRACKER, start_time_s=100.0)
    ticks = np.arange(100.0, 100.0 + session.duration_s + 0.1, 0.007)  # a clock not aligned with the frames
    out = [(tick, f) for tick in ticks for f in source.step(float(tick))]
    assert source.finished and source.next_due_s is None
    assert len(out) == len(session)
    expected_t = 100.0 + session.times_s - session.times_s[0]
    np.testing.assert_allclose([f.time_s for _, f in out], expected_t, atol=1e-9)
    assert all(f.time_s <= tick + 1e-9 and tick - f.time_s < 0.007 + 1e-9 for tick, f in out)  # never early, no lag
    for i, (_, f) in enumerate(out):
        pos = session.positions_m[i]
        hands = [transform_points(T_BASE_TRACKER, pos[j]) for j in (RIGHT_HAND, LEFT_HAND)
                 if session.tracking[i, j] >= 1 and np.all(np.isfinite(pos[j]))]
        if not hands:
            assert f.hand is None
            continue
        best = min(hands, key=np.linalg.norm)
        np.testing.assert_allclose(f.hand.xyz_base, best, atol=1e-12)


def test_playback_skips_lost_frames_and_continues() -> None:
    frames = [frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0], t=i / 30) for i in range(6)]
    lost = frames[2].positions_m.copy()
    lost[:] = np.nan
    frames[2] = SkeletonFrame(frames[2].time_s, lost, np.zeros(N_JOINTS, dtype=np.int8))
    frames[4] = frame_with_hands([0.3, 0.4, 0.0], [0.6, 0.0, 0.0], NOT_TRACKED, NOT_TRACKED, t=4 / 30)
    source = PlaybackSource(SkeletonSession.from_frames(frames), T_BASE_TRACKER, 0.0)
    out = source.step(1.0)
    assert [f.hand is None for f in out] == [False, False, True, False, True, False]
    assert out[2].problems == ("no joint tracked (body lost)",)


# --- participant source --------------------------------------------------------------------------


def test_participant_source_frame_times_do_not_depend_on_the_ticks() -> None:
    """Frames at start + k/30 whatever the caller's tick pattern; same seed, same frames."""
    scene = pscene(0.1)
    a = ParticipantSource(make_participant(scene, 4), start_time_s=50.0)
    b = ParticipantSource(make_participant(scene, 4), start_time_s=50.0)
    fa = [f for k in range(1, 301) for f in a.step(50.0 + k / 30.0 + 0.004)]
    rng = np.random.default_rng(0)
    fb = []
    t = 50.0
    while len(fb) < len(fa):
        t += float(rng.uniform(0.0, 0.2))  # stalls of up to 6 frames
        fb.extend(b.step(t))
    fb = fb[: len(fa)]
    np.testing.assert_allclose([f.time_s for f in fa], 50.0 + np.arange(len(fa)) / 30.0, atol=1e-9)
    assert [f.frame for f in fa] == [f.frame for f in fb]
    assert all(np.array_equal(x.true_joints_base, y.true_joints_base) for x, y in zip(fa, fb, strict=True))


def test_goal_done_between_frames_is_not_lost() -> None:
    source = ParticipantSource(make_participant(pscene(), 1), start_time_s=0.0)
    source.step(0.0)
    wp = SCENE.n_wp - 2
    assert source.step(0.01, goal_done=[wp]) == []  # no frame due yet
    source.step(1 / 30)
    assert source.participant.robot_done[wp]
    with pytest.raises(InputError, match="participant source: time is not finite"):
        source.step(float("nan"))


def test_participant_waits_for_goal_done_of_human_constraint_wp() -> None:
    """With the lockstep robot, no participant (10 seeds) starts a human-constraint WP before its goal_done."""
    scene = pscene(0.1)
    human_wp = [i for i, c in enumerate(scene.constraints) if c == HUMAN_CONSTRAINT]
    robot_wp = [i for i, c in enumerate(scene.constraints) if c == ROBOT_CONSTRAINT]
    for seed in range(10):
        participant, robot, steps = record_lockstep(scene, seed, max_duration_s=120.0)
        assert steps[-1].finished
        done_at = dict(robot.done)
        started = {e.wp: e.time_s for s in steps for e in s.events if e.kind == TASK_STARTED}
        completed = {e.wp: e.time_s for s in steps for e in s.events if e.kind == TASK_COMPLETED}
        for wp in human_wp:
            assert started[wp] >= done_at[wp]
        for wp in robot_wp:  # and the robot stand-in honours the robot constraints
            if wp in done_at:
                assert done_at[wp] >= completed[wp]


def test_lockstep_robot_gives_way_and_respects_constraints() -> None:
    wp_xyz = np.array([[0.45, -0.1, 0.02], [0.45, 0.1, 0.02]])
    robot = LockstepRobot(wp_xyz, (ROBOT_CONSTRAINT, 3), speed_mps=1.0, photo_s=0.5)
    for k in range(60):  # 2 s: WP 1 is free, WP 0 waits for the human
        done, ee = robot(k / 30, None)
    assert [wp for wp, _ in robot.done] == [1]
    np.testing.assert_allclose(ee, robot.home_xyz, atol=1e-9)  # nothing allowed: back home
    assert not robot.finished


# --- configuration -------------------------------------------------------------------------------


def test_human_yaml_documents_the_default_population() -> None:
    doc = yaml.safe_load((PKG / "config/human.yaml").read_text())
    assert population_from_config(doc["population"]) == ParticipantPopulation()
    assert population_from_config({}) == ParticipantPopulation()
    changed = population_from_config({"noise": {"sigma_m": 0.02}, "base": {"reach_duration_s": [0.6, 1.2]}})
    assert changed.noise.sigma_m == 0.02 and changed.base.reach_duration_s == (0.6, 1.2)


@pytest.mark.parametrize(("bad", "match"), [
    ({"speed": 1.0}, r"population: unknown key\(s\) \['speed'\]"), ({"noise": {"sigma": 0.1}}, r"population.noise: unknown key\(s\) \['sigma'\]"),
    ({"base": {"handedness": "both"}}, "handedness must be 'left' or 'right', got 'both'"),
    ({"speed_factor_range": 3}, "population.speed_factor_range: expected a list, got 3"),
    ({"noise": 5}, "population.noise: expected a mapping, got 5")])
def test_bad_population_config_is_rejected(bad: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        population_from_config(bad)


def test_participant_scene_from_table1() -> None:
    s = pscene()
    np.testing.assert_allclose(s.wp_xyz[:, 1], [-0.3, -0.1, 0.1, 0.3])
    assert s.constraints == (1, 3, 2, 1)
    assert [t.min_s for t in s.task_times] == [12.0, 8.0, 10.0, 12.0]
    assert s.floor_z_m == pytest.approx(-0.75)
    assert [t.min_s for t in scale_task_times(s, 0.5).task_times] == [6.0, 4.0, 5.0, 6.0]


def test_seeds_give_different_participants_reproducibly() -> None:
    scene = pscene()
    params = [make_participant(scene, seed).params for seed in range(40)]
    assert params[3] == make_participant(scene, 3).params
    assert len({p.speed_factor for p in params}) == 40
    assert {p.handedness for p in params} == {"left", "right"}
    assert len({p.order_preference for p in params}) > 3
    with pytest.raises(InputError, match="participant seed must be a non-negative integer, got -1"):
        make_participant(scene, -1)


def test_tracker_sees_the_participant_from_the_front() -> None:
    """The sim tracker is 1.3-2.5 m from the participant's joints, all in front of it (z > 0), torso near the centre."""
    participant = make_participant(pscene(), 0)
    step = run_until_done(participant, max_duration_s=0.1)[0]
    in_tracker = transform_points(invert_transform(T_BASE_TRACKER), step.true_joints_xyz)
    assert np.all(in_tracker[:, 2] > 0)
    assert 1.3 < np.linalg.norm(in_tracker[JOINT_INDEX["torso"]]) < 2.5
    x, y, z = in_tracker[JOINT_INDEX["torso"]]
    assert abs(x / z) < 0.3 and abs(y / z) < 0.3  # inside a Kinect v2 depth field of view (70 x 60 deg)


def test_committed_session_is_reproduced_by_the_recorder(tmp_path: Path) -> None:
    """Regression: seed 7 with task times x0.1 regenerates tests/data/participant_seed7_short.npz.

    Events (tracking states, frame count) must match exactly; positions and times within 1e-9 (m, s): numpy
    does not promise bit-identical transcendental functions across CPUs (1.3e-15 m differences seen on
    another machine), while any real change of the model moves positions by millimetres."""
    committed = SkeletonSession.load(RECORDED)
    participant, _, steps = record_lockstep(pscene(0.1), 7)
    regenerated = participant.session()
    assert steps[-1].finished
    assert regenerated.positions_m.shape == committed.positions_m.shape
    np.testing.assert_allclose(regenerated.times_s, committed.times_s, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(regenerated.positions_m, committed.positions_m, rtol=0.0, atol=1e-9)
    np.testing.assert_array_equal(regenerated.tracking, committed.tracking)
    assert committed.metadata["seed"] == 7
    path = regenerated.save(tmp_path / "again.csv")
    assert dataclasses.replace(SkeletonSession.load(path), metadata={}) == dataclasses.replace(regenerated, metadata={})


# --- the hard participant's reach shape and smooth tracker noise ----------------------------------


def test_skewed_fraction_is_min_jerk_at_order_4_and_peaks_where_asked() -> None:
    from hrc_tool.human.motion import min_jerk_fraction, skewed_fraction

    tau = np.linspace(0.0, 1.0, 201)
    np.testing.assert_allclose(skewed_fraction(tau, 0.5, 4.0), min_jerk_fraction(tau), atol=1e-5)
    for peak, order in ((0.45, 5.0), (0.38, 3.0), (0.6, 4.0)):
        s = skewed_fraction(tau, peak, order)
        assert s[0] == 0.0 and s[-1] == pytest.approx(1.0) and np.all(np.diff(s) >= 0)
        speed = np.diff(s)
        assert (np.argmax(speed) + 0.5) / 200 == pytest.approx(peak, abs=0.01)
    with pytest.raises(ValueError, match="speed profile: need 0 < peak_fraction < 1"):
        skewed_fraction(tau, 1.0, 4.0)


def test_reach_shape_ends_exactly_and_bows_sideways_and_up() -> None:
    from hrc_tool.human.motion import ReachShape, min_jerk

    start, end = np.array([0.9, 0.0, 0.15]), np.array([0.45, -0.3, 0.1])
    shape = ReachShape(bow_m=0.05, lift_m=0.03, peak_fraction=0.45, order=5.0)
    t = np.linspace(0.0, 1.5, 301)
    xyz = shape.positions(start, end, 1.5, t)
    np.testing.assert_allclose(xyz[0], start, atol=1e-12)
    np.testing.assert_allclose(xyz[-1], end, atol=1e-12)
    chord = end - start
    u = chord / np.linalg.norm(chord)
    rel = xyz - start
    perp = rel - np.outer(rel @ u, u)
    assert np.linalg.norm(perp, axis=1).max() == pytest.approx(np.hypot(0.05, 0.03 * np.linalg.norm(
        np.cross(u, np.cross([0, 0, 1.0], u)))), rel=0.02)
    path = np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum()
    assert 0.9 < np.linalg.norm(chord) / path < 0.99
    np.testing.assert_allclose(ReachShape().positions(start, end, 1.5, t), min_jerk(start, end, 1.5, t), atol=1e-5)


def test_smooth_noise_has_its_sd_and_correlation_time() -> None:
    from hrc_tool.human.motion import SmoothNoise

    rng = np.random.default_rng(0)
    noise = SmoothNoise(0.002, 0.2, 15)
    dt = 0.05
    x = np.array([noise.sample(rng, k * dt) for k in range(4000)])   # (T, 15, 3)
    assert np.std(x) == pytest.approx(0.002, rel=0.1)
    a = x[:-1].ravel()
    b = x[1:].ravel()
    assert np.corrcoef(a, b)[0, 1] == pytest.approx(np.exp(-dt / 0.2), abs=0.03)
    again = SmoothNoise(0.002, 0.2, 15)
    rng2 = np.random.default_rng(0)
    np.testing.assert_array_equal(np.array([again.sample(rng2, k * dt) for k in range(10)]), x[:10])
