"""Hand-eye calibration of the sim station, in process: the board on the EE, the station's raster renderer,
the project's tag detector, every OpenCV method; then perception's WP estimate on the calibrated extrinsics.

In process rather than live (robot_sim + sim_camera + a collector over a roscore): the same world, renderer
and detector, ~15 s instead of a minute of node start-up and camera round trips.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_calibration.extrinsics import load_extrinsics, save_extrinsics
from hrc_calibration.handeye import MIN_ROTATION_DEG, CalibrationError, rotation_angle_deg, solve, transform_error
from hrc_calibration.intrinsics import calibrate as calibrate_intrinsics
from hrc_calibration.target import TagBoard
from hrc_common.geometry import quat_to_matrix
from hrc_common.scene import load_scene
from hrc_perception.detector import TagDetector
from hrc_perception.workpieces import WorkpieceEstimator, models_from_scene
from hrc_tool.robot import jaco2
from hrc_tool.sim import calibration as sc
from hrc_tool.sim.render import T_world_camera_from_view, intrinsics, view_matrix
from hrc_tool.sim.world import StationWorld, camera_spec

SCENES = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config/scenes"


@pytest.fixture(scope="module")
def table1_calibration(tmp_path_factory: pytest.TempPathFactory) -> sc.StationCalibration:
    return sc.calibrate_in_process(load_scene(SCENES / "table1.yaml"), tmp_path_factory.mktemp("cache"),
                                   n=30, n_verify=8, seed=0)


def test_pose_set_is_reachable_spread_and_in_view():
    scene = load_scene(SCENES / "table1.yaml")
    board = TagBoard()
    poses = sc.calibration_poses(scene, board, sc.board_mount(scene), 12, seed=3)
    assert len(poses) == 12
    for pose in poses:
        assert jaco2.within_limits(pose.q)
        np.testing.assert_allclose(jaco2.fk(pose.q), pose.T_base_ee, atol=1e-4)
    # rotations about several axes: the relative rotation axes span 3-D (smallest singular value well above 0)
    axes = []
    for a in poses[1:]:
        R = poses[0].T_base_ee[:3, :3].T @ a.T_base_ee[:3, :3]
        w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        axes.append(poses[0].T_base_ee[:3, :3] @ (w / np.linalg.norm(w)))
    s = np.linalg.svd(np.array(axes), compute_uv=False)
    assert s[2] / s[0] > 0.3
    # no near-parallel views: every two poses differ by more than the solver's pure-translation threshold
    for i, a in enumerate(poses):
        for b in poses[i + 1:]:
            assert rotation_angle_deg(a.T_base_ee[:3, :3].T @ b.T_base_ee[:3, :3]) > MIN_ROTATION_DEG
    # in view of the simulator's camera: the whole board outline inside the image (20 px margin), in front of
    # the camera, its face turned less than 60 deg away from it
    K = intrinsics(camera_spec(scene.camera))
    T_camera_base = np.linalg.inv(T_world_camera_from_view(view_matrix(camera_spec(scene.camera))))  # the renderer's
    for pose in poses:
        T = T_camera_base @ pose.T_base_ee @ sc.board_mount(scene)
        pts = board.outline_board() @ T[:3, :3].T + T[:3, 3]
        assert np.all(pts[:, 2] > 0.1)
        uv = pts[:, :2] / pts[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        assert np.all(uv >= 20.0) and np.all(uv <= [scene.camera.width - 20.0, scene.camera.height - 20.0]), uv
        assert T[:3, 2] @ (-T[:3, 3] / np.linalg.norm(T[:3, 3])) > np.cos(np.radians(60.0))


def test_sim_calibration_lands_within_2_mm_and_0_1_deg_of_the_true_camera(table1_calibration, tmp_path):
    cal = table1_calibration
    assert cal.result.n_samples >= 28          # the board is seen at (nearly) every pose
    assert {m.method for m in cal.result.results if m.T_base_camera is not None} == set(sc_methods())
    ext = cal.result.extrinsics()
    mm, deg = transform_error(ext.T_parent_child, cal.T_base_camera_true)
    assert mm < 2.0 and deg < 0.1, (cal.result.best.method, mm, deg)
    # verification on fresh poses: where the camera puts the board agrees with the kinematics
    assert cal.verification_samples >= 7
    assert cal.verification.rms_mm < 2.0 and cal.verification.rms_deg < 0.3
    path = save_extrinsics(ext, tmp_path / "cam.yaml")
    loaded = load_extrinsics(path)
    assert loaded.method.startswith("hand_eye_") and loaded.residual["translation_m"] > 0.0


def sc_methods() -> tuple[str, ...]:
    from hrc_calibration.handeye import METHODS
    return METHODS


def test_table1_wp_poses_from_the_calibrated_extrinsics_within_3_mm(table1_calibration, tmp_path):
    scene = load_scene(SCENES / "table1.yaml")
    T_base_camera = table1_calibration.result.extrinsics().T_parent_child
    est = WorkpieceEstimator(models_from_scene(scene))
    detector = TagDetector("accurate", tag_sizes_m=est.tag_sizes_m(), ids=est.tag_ids)
    with StationWorld(scene, tmp_path) as world:          # no board: the station as it runs
        frame = world.render_world_camera()
    detections = detector.detect(frame.rgb, frame.K)
    assert sorted(d.id for d in detections) == [0, 1, 2, 3]
    states = est.update(0.0, detections, frame.K, None, T_base_camera)
    for s, wp in zip(states, scene.workpieces, strict=True):
        assert s.seen
        assert 1000.0 * np.linalg.norm(s.position_m - wp.position_m) <= 3.0, wp.name
        R_err = quat_to_matrix(s.quat_xyzw).T @ quat_to_matrix(scene.wp_quaternions()[scene.workpieces.index(wp)])
        assert np.degrees(np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1, 1))) <= 1.0, wp.name


def test_board_hidden_from_the_camera_is_a_clear_error(tmp_path):
    scene = load_scene(SCENES / "table1.yaml")
    board = TagBoard()
    poses = sc.calibration_poses(scene, board, sc.board_mount(scene), 5, seed=4)
    with StationWorld(scene, tmp_path) as world:     # board never attached: the camera cannot see it
        robot, camera = sc.collect(world, sc.board_detector(board), board, poses)
    assert camera == [None] * 5
    with pytest.raises(CalibrationError, match=r"never seen in 5 poses.*mounted"):
        solve(robot, camera)


def test_sim_intrinsics_from_rendered_board_views(tmp_path):
    """The 4 x 6 tag board at 15 poses in front of the world camera: K within 1 px of the renderer's exact K."""
    scene = load_scene(SCENES / "table1.yaml")
    views, K_true = sc.render_intrinsics_views(scene, tmp_path, n=15, seed=0)
    assert len(views) >= 14
    result = calibrate_intrinsics(views, (scene.camera.width, scene.camera.height))
    assert result.rms_px < 0.3
    err = result.fx_fy_cx_cy - np.array([K_true[0, 0], K_true[1, 1], K_true[0, 2], K_true[1, 2]])
    assert np.max(np.abs(err)) < 1.0, err
    assert np.max(np.abs(result.dist)) < 0.01          # the renderer has no distortion
