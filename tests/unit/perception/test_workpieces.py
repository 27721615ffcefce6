"""WorkpieceEstimator, Image conversion and photo goal poses on hand-computed inputs (no renders)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hrc_common.geometry import matrix_to_quat, quat_to_matrix
from hrc_perception.detector import Detection, project_points
from hrc_perception.errors import PerceptionInputError
from hrc_perception.image import array_to_image_fields, image_to_array
from hrc_perception.tags import tag_corners_tag
from hrc_perception.workpieces import (
    EstimatorParams,
    PublishGate,
    WorkpieceEstimator,
    WorkpieceState,
    average_quat,
    models_from_scene,
    planar_tag_pose,
    quat_angle_deg,
)
from hrc_tool.robot import jaco2
from hrc_tool.robot.goal_poses import GoalPoseParams, jaco2_ik, photo_candidates, reachable_goal_poses, swung_home_joints
from hrc_tool.sim.render import CameraSpec, intrinsics

K = intrinsics(CameraSpec(width=1280, height=720, fov_y_deg=45.0))
TAG_M = 0.05
WP_SIZE = (0.3, 0.07, 0.04)
# Camera 1 m above the table origin looking straight down; optical x = base x, optical y = base -y.
T_BASE_CAMERA = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 1.0], [0, 0, 0, 1.0]])


def rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def scene_of(*xy_yaw_id):
    wps = [SimpleNamespace(name=f"wp{i + 1}", size_m=np.array(WP_SIZE), position_m=np.array([x, y, 0.02]), yaw_rad=yaw,
                           tag_id=tag, tag_size_m=TAG_M) for i, (x, y, yaw, tag) in enumerate(xy_yaw_id)]
    return SimpleNamespace(workpieces=wps)


def detection(tag_id: int, T_base_tag: np.ndarray, T_base_camera: np.ndarray = T_BASE_CAMERA,
              pixel_noise: np.ndarray | None = None) -> Detection:
    """A perfect detection of a tag at T_base_tag (the detector's output for an ideal image)."""
    T_camera_tag = np.linalg.inv(T_base_camera) @ T_base_tag
    corners = project_points(T_camera_tag, tag_corners_tag(TAG_M), K)
    if pixel_noise is not None:
        corners = corners + pixel_noise
    return Detection(id=tag_id, corners_px=corners, T_camera_tag=T_camera_tag, reprojection_error_px=0.0, tag_size_m=TAG_M)


def T_tag(x: float, y: float, z: float = 0.04, yaw: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rz(yaw)
    T[:3, 3] = [x, y, z]
    return T


# --- geometry ---------------------------------------------------------------------------------


def test_quaternion_round_trip_and_average():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_to_matrix(q)
        np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(R)), R, atol=1e-9)
    np.testing.assert_allclose(matrix_to_quat(np.diag([1.0, -1.0, -1.0])), [1.0, 0.0, 0.0, 0.0], atol=1e-12)
    # Average of +-10 degrees about z (one of them sign-flipped) is the identity.
    qa = matrix_to_quat(rz(math.radians(10)))
    qb = -matrix_to_quat(rz(math.radians(-10)))
    np.testing.assert_allclose(average_quat(np.array([qa, qb])), [0, 0, 0, 1], atol=1e-12)


def test_planar_pose_recovers_a_hand_placed_tag_exactly():
    T_true = T_tag(0.12, -0.07, 0.04, math.radians(30))
    det = detection(5, T_true)
    T, misfit = planar_tag_pose(det.corners_px, TAG_M, 0.04, K, np.zeros(0), T_BASE_CAMERA)
    assert misfit < 1e-9
    np.testing.assert_allclose(T, T_true, atol=1e-9)


def test_planar_pose_misses_plane_behind_camera():
    det = detection(5, T_tag(0.0, 0.0))
    T, misfit = planar_tag_pose(det.corners_px, TAG_M, 1.5, K, np.zeros(0), T_BASE_CAMERA)
    assert T is None and misfit == math.inf


# --- estimator --------------------------------------------------------------------------------


def test_wp_centre_is_half_its_height_below_the_tag_in_scene_order():
    scene = scene_of((0.1, 0.2, 0.0, 7), (-0.1, 0.0, math.radians(90), 3))
    for planar in (True, False):
        est = WorkpieceEstimator(models_from_scene(scene), EstimatorParams(planar_prior=planar))
        # Detections in id order (3 before 7) and one unknown tag: scene order and ids decide.
        dets = [detection(3, T_tag(-0.1, 0.0, yaw=math.radians(90))), detection(7, T_tag(0.1, 0.2)),
                detection(99, T_tag(0.0, -0.2))]
        states = est.update(1.0, dets, K, None, T_BASE_CAMERA)
        assert [s.name for s in states] == ["wp1", "wp2"]
        np.testing.assert_allclose(states[0].position_m, [0.1, 0.2, 0.02], atol=1e-9)
        np.testing.assert_allclose(states[1].position_m, [-0.1, 0.0, 0.02], atol=1e-9)
        np.testing.assert_allclose(quat_to_matrix(states[1].quat_xyzw), rz(math.radians(90)), atol=1e-9)
        assert [s.method for s in states] == (["planar"] * 2 if planar else ["6dof"] * 2)


def test_never_seen_wp_has_no_pose_and_seen_one_ages():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))))
    states = est.states(0.0)
    assert not any(s.seen for s in states) and all(s.position_m is None and s.age_s == math.inf for s in states)
    est.update(10.0, [detection(1, T_tag(0.1, 0.2))], K, None, T_BASE_CAMERA)
    s1, s2 = est.states(13.5)
    assert s1.seen and s1.age_s == pytest.approx(3.5) and s1.stale          # stale_after_s = 2
    assert not s2.seen and s2.position_m is None
    assert not est.all_seen()
    assert not est.states(11.0)[0].stale


def test_smoothing_median_rejects_outliers_and_follows_a_moved_wp():
    params = EstimatorParams(window=9, outlier_m=0.01, moved_after=3)
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1))), params)
    rng = np.random.default_rng(1)
    for k in range(9):
        est.update(k, [detection(1, T_tag(0.1, 0.2), pixel_noise=rng.normal(0, 0.3, (4, 2)))], K, None, T_BASE_CAMERA)
    (s,) = est.states(9.0)
    assert np.linalg.norm(s.position_m - [0.1, 0.2, 0.02]) < 0.001
    # Two wild measurements 5 cm away are rejected ...
    for k in range(2):
        (s,) = est.update(10.0 + k, [detection(1, T_tag(0.15, 0.2))], K, None, T_BASE_CAMERA)
    assert np.linalg.norm(s.position_m - [0.1, 0.2, 0.02]) < 0.001
    assert s.age_s == pytest.approx(3.0)  # rejected measurements do not refresh the age (last accepted at t=8)
    # ... a third one in a row means the WP was moved: the history restarts there.
    (s,) = est.update(12.0, [detection(1, T_tag(0.15, 0.2))], K, None, T_BASE_CAMERA)
    np.testing.assert_allclose(s.position_m, [0.15, 0.2, 0.02], atol=1e-6)
    assert s.n_samples == 3 and s.age_s == 0.0   # the three agreeing measurements start the new history


def test_wp_lifted_off_the_table_falls_back_to_the_6dof_pose():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1))))
    (s,) = est.update(0.0, [detection(1, T_tag(0.1, 0.2, z=0.14))], K, None, T_BASE_CAMERA)
    assert s.method == "6dof"
    np.testing.assert_allclose(s.position_m, [0.1, 0.2, 0.12], atol=1e-6)


@pytest.mark.parametrize(("change", "match"), [({"window": 0}, "window and moved_after must be >= 1, got 0, 3"),
                                               ({"outlier_m": 0.0}, "outlier_m must be a positive number, got 0.0"),
                                               ({"stale_after_s": -1.0}, "stale_after_s must be a positive number, got -1.0"),
                                               ({"tag_lift_m": math.nan}, "tag_lift_m must be a finite number, got nan")])
def test_bad_estimator_params_are_refused(change, match):
    with pytest.raises(ValueError, match=match):
        EstimatorParams(**change)


def test_duplicate_tag_ids_are_refused():
    with pytest.raises(ValueError, match="duplicate"):
        WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 1))))


# --- sensor_msgs/Image conversion -------------------------------------------------------------


def msg(**fields):
    return SimpleNamespace(**fields)


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "mono8", "rgba8", "bgra8"])
def test_image_round_trip_with_row_padding(encoding):
    channels = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}[encoding]
    rng = np.random.default_rng(2)
    shape = (5, 7) if channels == 1 else (5, 7, channels)
    a = rng.integers(0, 256, size=shape, dtype=np.uint8)
    f = array_to_image_fields(a, encoding)
    back, enc = image_to_array(msg(**f))
    np.testing.assert_array_equal(back, a)
    assert enc == encoding
    # Each row padded with 3 bytes: the padding is dropped.
    row = 7 * channels
    padded = b"".join(f["data"][i * row:(i + 1) * row] + b"\xff\xff\xff" for i in range(5))
    back, _ = image_to_array(msg(**{**f, "step": row + 3, "data": padded}))
    np.testing.assert_array_equal(back, a)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"encoding": "16UC1"}, "encoding"),
        ({"encoding": "yuv422"}, "encoding"),
        ({"height": 0, "width": 0, "step": 0, "data": b""}, "empty"),
        ({"step": 5}, "step"),
        ({"data": b"\x00" * 10}, "bytes"),
    ],
)
def test_bad_image_messages_raise_clear_errors(fields, message):
    base = {"height": 4, "width": 6, "encoding": "rgb8", "step": 18, "data": b"\x00" * 72}
    with pytest.raises(PerceptionInputError, match=message):
        image_to_array(msg(**{**base, **fields}))


def test_not_an_image_message():
    with pytest.raises(PerceptionInputError, match="not an Image"):
        image_to_array(object())


# --- photo goal poses -------------------------------------------------------------------------


def test_candidates_look_at_the_wp_top_from_the_standoff():
    params = GoalPoseParams(standoff_m=0.15, yaw_step_deg=90.0, tilt_step_deg=11.25, max_tilt_steps=2)
    T_wp = np.eye(4)
    T_wp[:3, :3] = rz(math.radians(30))
    T_wp[:3, 3] = [0.45, -0.1, 0.02]
    cands = photo_candidates(T_wp, WP_SIZE, params)
    assert len(cands) == 4 * (1 + 4 * 2)
    top = np.array([0.45, -0.1, 0.04])
    for c in cands:
        R = quat_to_matrix(c.quat_xyzw)
        to_top = top - c.position_m
        assert np.linalg.norm(to_top) == pytest.approx(0.15)
        np.testing.assert_allclose(R[:, 2], to_top / 0.15, atol=1e-12)   # EE +z (camera) points at the top centre
        assert math.degrees(math.acos(min(1.0, -R[2, 2]))) == pytest.approx(abs(math.degrees(c.tilt_rad)), abs=1e-6)
    scores = [c.score for c in cands]
    assert scores == sorted(scores, reverse=True)
    straight = [c for c in cands if not c.tilt_axis]
    for c in straight:  # at the same yaw, straight down beats every tilt
        assert c.score > max(d.score for d in cands if d.tilt_axis and d.yaw_rad == c.yaw_rad)
    # Straight-down, yaw 0: the camera x axis is the WP x axis.
    (c0,) = [c for c in straight if c.yaw_rad == 0.0]
    np.testing.assert_allclose(quat_to_matrix(c0.quat_xyzw)[:, 0], T_wp[:3, 0], atol=1e-12)


def test_reachable_goal_poses_are_reached_by_the_jaco2_and_far_wps_get_none():
    q_home = np.radians([168.8, 184.3, 73.5, -23.5, 82.0, 145.3])
    R_home = jaco2.fk(q_home)[:3, :3]
    params = GoalPoseParams(max_per_wp=6)
    T_wp = np.eye(4)
    T_wp[:3, 3] = [0.45, 0.3, 0.02]
    kept = reachable_goal_poses(T_wp, WP_SIZE, params, q_home, jaco2_ik(), R_home)
    assert 1 <= len(kept) <= 6
    for c in kept:
        T = jaco2.fk(c.joints_rad)
        np.testing.assert_allclose(T[:3, 3], c.position_m, atol=2e-4)
        assert quat_angle_deg(matrix_to_quat(T[:3, :3]), c.quat_xyzw) < 0.1
        assert jaco2.within_limits(c.joints_rad)
    # Best first: straight down, at the home EE yaw (no wrist turn).
    assert kept[0].tilt_axis == "" and kept[0].score == pytest.approx(1.0, abs=1e-3)
    T_far = np.eye(4)
    T_far[:3, 3] = [1.6, 0.0, 0.02]
    assert reachable_goal_poses(T_far, WP_SIZE, GoalPoseParams(max_tilt_steps=0, yaw_step_deg=180.0), q_home,
                                jaco2_ik(), R_home) == []


def test_a_swung_camera_looks_at_the_wp_top_from_the_robot_side():
    # WP top centre at (0.45, 0.3, 0.04): the base-to-WP direction d = (0.45, 0.3) / 0.5408. Swung 30 deg with a
    # 0.15 m standoff, the camera sits 0.15 sin 30 = 0.075 m from the top's vertical towards the base and
    # 0.15 cos 30 = 0.1299 m above the top, and looks along (0.5 d, -cos 30) at the top.
    T_wp = np.eye(4)
    T_wp[:3, 3] = [0.45, 0.3, 0.02]
    top = np.array([0.45, 0.3, 0.04])
    d = np.array([0.45, 0.3]) / math.hypot(0.45, 0.3)
    cands = photo_candidates(T_wp, WP_SIZE, GoalPoseParams(standoff_m=0.15, yaw_step_deg=90.0, tilt_toward_robot_deg=30.0))
    assert len(cands) == 4
    for c in cands:
        np.testing.assert_allclose(c.position_m[:2], top[:2] - 0.075 * d, atol=1e-12)
        assert c.position_m[2] == pytest.approx(0.04 + 0.15 * math.cos(math.radians(30.0)), abs=1e-12)
        np.testing.assert_allclose(quat_to_matrix(c.quat_xyzw)[:, 2], [0.5 * d[0], 0.5 * d[1], -math.cos(math.radians(30.0))],
                                   atol=1e-12)
    # None (outside a scene) and 0 are straight down.
    for tilt in (None, 0.0):
        (c,) = photo_candidates(T_wp, WP_SIZE, GoalPoseParams(standoff_m=0.15, yaw_step_deg=360.0, tilt_toward_robot_deg=tilt))
        np.testing.assert_allclose(c.position_m, top + [0.0, 0.0, 0.15], atol=1e-12)


def test_a_swung_home_lies_on_the_other_side_of_the_wrist_singularity_and_reaches_swung_photo_poses():
    q_home = np.radians([168.8, 184.3, 73.5, -23.5, 82.0, 145.3])   # table1: EE (0.30, 0, 0.35), straight down
    q, tilt = swung_home_joints(q_home, 35.0)
    assert tilt in (35.0, 30.0, 25.0)   # the largest swing at least 30 deg from the singularity (30 for this home)
    T, T0 = jaco2.fk(q), jaco2.fk(q_home)
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3], atol=2e-4)                    # the same home position ...
    axis = T[:3, 2]
    assert math.degrees(math.acos(-axis[2])) == pytest.approx(tilt, abs=0.1)   # ... its camera swung by ``tilt`` ...
    assert axis[0] > 0.0 and abs(axis[1]) < 1e-3                              # ... towards the base (at azimuth 0)
    assert q[4] < -math.radians(30.0) < 0.0 < q_home[4]                        # joint 5 of the other sign
    assert jaco2.within_limits(q)
    T_wp = np.eye(4)
    T_wp[:3, 3] = [0.45, 0.3, 0.02]
    kept = reachable_goal_poses(T_wp, WP_SIZE, GoalPoseParams(tilt_toward_robot_deg=35.0, max_per_wp=4), q, jaco2_ik(), T[:3, :3])
    assert kept
    for c in kept:   # swung 35 deg towards the base, reached by the arm
        np.testing.assert_allclose(jaco2.fk(c.joints_rad)[:3, 3], c.position_m, atol=2e-4)
        assert math.degrees(math.acos(-quat_to_matrix(c.quat_xyzw)[2, 2])) == pytest.approx(35.0, abs=1e-6)
        assert jaco2.within_limits(c.joints_rad)


@pytest.mark.parametrize(("change", "match"), [
    ({"tilt_toward_robot_deg": 90.0}, r"tilt_toward_robot_deg must be None or in \[0, 90\) degrees, got 90.0"),
    ({"yaw_step_deg": 0.0}, r"yaw_step_deg must be in \(0, 360\] degrees, got 0.0"),
    ({"max_per_wp": 0}, "max_tilt_steps must be >= 0, max_per_wp and ik_max_iter >= 1"),
    ({"yaw_weight": -1.0}, "standoff_m must be finite, yaw_weight finite and >= 0")])
def test_bad_goal_params_are_refused(change, match):
    with pytest.raises(ValueError, match=match):
        GoalPoseParams(**change)


def _state(name: str, xyz, yaw_deg: float = 0.0, seen: bool = True):
    half = np.radians(yaw_deg) / 2.0
    return WorkpieceState(name, 0, seen, np.array(xyz, float) if seen else None,
                          np.array([0.0, 0.0, np.sin(half), np.cos(half)]) if seen else None,
                          0.0 if seen else float("inf"), False, 1 if seen else 0, "planar" if seen else "")


def test_publish_gate_waits_for_every_wp_then_republishes_only_on_change():
    gate = PublishGate(republish_m=0.002, republish_deg=1.0)
    a, b_unseen = _state("wp1", [0.45, -0.3, 0.02]), _state("wp2", None, seen=False)
    assert gate.never_seen([a, b_unseen]) == ["wp2"]
    assert not gate.should_publish([a, b_unseen]) and gate.published is None
    b = _state("wp2", [0.45, -0.1, 0.02])
    assert gate.should_publish([a, b])
    assert not gate.should_publish([_state("wp1", [0.4515, -0.3, 0.02]), b])       # 1.5 mm < 2 mm
    assert not gate.should_publish([a, _state("wp2", [0.45, -0.1, 0.02], 0.9)])      # 0.9 deg < 1 deg
    assert gate.should_publish([a, _state("wp2", [0.45, -0.1, 0.02], 1.2)])          # 1.2 deg
    assert gate.should_publish([_state("wp1", [0.45, -0.3, 0.0225]), _state("wp2", [0.45, -0.1, 0.02], 1.2)])  # 2.5 mm
    np.testing.assert_allclose(gate.published[0][0], [0.45, -0.3, 0.0225])


def test_state_pose_matrix():
    s = _state("wp1", [0.45, -0.3, 0.02], 90.0)
    np.testing.assert_allclose(s.T_base_wp, [[0, -1, 0, 0.45], [1, 0, 0, -0.3], [0, 0, 1, 0.02], [0, 0, 0, 1]], atol=1e-12)
    with pytest.raises(ValueError, match="never seen"):
        _ = _state("wp2", None, seen=False).T_base_wp


def test_scene_goal_poser_resolves_the_standoff_against_the_scene_and_places_each_wp_straight_down():
    from dataclasses import replace

    from hrc_tool.robot.goal_poses import SceneGoalPoser, scene_goal_poses, workpiece_pose_matrix

    q_home = (168.8, 184.3, 73.5, -23.5, 82.0, 145.3)
    wps = [SimpleNamespace(name=f"wp{i}", size_m=np.array(WP_SIZE), position_m=np.array([0.45, y, 0.02]), yaw_rad=0.0)
           for i, y in enumerate((-0.1, 0.1))]
    scene = SimpleNamespace(name="two", workpieces=wps, n_wp=2, photo_standoff_m=0.2, photo_tilt_deg=0.0,
                            robot_home_joints_rad=tuple(math.radians(a) for a in q_home))
    poser = SceneGoalPoser(scene, GoalPoseParams(standoff_m=-1.0, yaw_step_deg=180.0, max_per_wp=2))
    assert poser.params.standoff_m == 0.2                 # < 0: the scene's photo standoff
    assert SceneGoalPoser(scene, GoalPoseParams(standoff_m=0.12)).params.standoff_m == 0.12
    np.testing.assert_allclose(poser.R_home, jaco2.fk(np.radians(q_home))[:3, :3])
    T_moved = workpiece_pose_matrix(wps[1])
    T_moved[:3, 3] = [0.5, 0.15, 0.02]                    # a perceived pose, not the scene's
    for cands, top in zip(poser.all([workpiece_pose_matrix(wps[0]), T_moved]), ([0.45, -0.1, 0.04], [0.5, 0.15, 0.04]),
                          strict=True):
        assert 1 <= len(cands) <= 2
        for c in cands:   # straight down: on the WP top centre's vertical, 0.02 + 0.04 / 2 + 0.2 m high
            np.testing.assert_allclose(c.position_m, [top[0], top[1], 0.24], atol=1e-12)
            np.testing.assert_allclose(quat_to_matrix(c.quat_xyzw)[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
    # The scene's own poses by default: the same as scene_goal_poses (its default standoff: the scene's).
    mine = [[(c.position_m.tolist(), c.quat_xyzw.tolist()) for c in cs] for cs in poser.all()]
    shared = scene_goal_poses(scene, replace(poser.params, standoff_m=-1.0))
    assert mine == [[(c.position_m.tolist(), c.quat_xyzw.tolist()) for c in cs] for cs in shared]
    with pytest.raises(ValueError, match="1 WP poses for the 2 WPs of scene 'two'"):
        poser.all([T_moved])
