"""WP poses in robot_base from renders of tool scenes (Table 1, shuffled, randomised) against the
simulator's ground truth. Renders are made once per module at the scene camera's 1280x720."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.geometry import quat_to_matrix
from hrc_common.scene import load_scene
from hrc_perception.detector import TagDetector, project_points
from hrc_perception.tags import PRINTED_PER_TAG_SIZE, tag_corners_tag
from hrc_perception.workpieces import EstimatorParams, WorkpieceEstimator, models_from_scene
from hrc_tool.sim.render import TagScene
from hrc_tool.sim.scene_render import T_base_box, boxes_from_scene, camera_from_scene

REPO = Path(__file__).resolve().parents[3]
SCENE = load_scene(REPO / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml")
T_BASE_CAMERA = load_extrinsics(REPO / "catkin_ws/src/hrc_tool/config/extrinsics/sim_table1_camera.yaml").T_parent_child


def yaw_error_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


def render(boxes, cache_dir):
    with TagScene(boxes, cache_dir) as ts:
        return ts.render(camera_from_scene(SCENE), supersample=2)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("scene_tags")


@pytest.fixture(scope="module")
def table1(cache_dir):
    boxes = boxes_from_scene(SCENE)
    return boxes, render(boxes, cache_dir)


@pytest.fixture(scope="module")
def shuffled(cache_dir):
    order = [2, 0, 3, 1]   # WP i stands where WP order[i] stood
    positions = [SCENE.workpieces[j].position_m for j in order]
    boxes = boxes_from_scene(SCENE, positions_m=positions)
    return boxes, render(boxes, cache_dir)


@pytest.fixture(scope="module")
def randomised(cache_dir):
    """Two seeded layouts: the row jittered by up to 4 cm, yawed up to 25 degrees, in a random order."""
    out = []
    for seed in (11, 12):
        rng = np.random.default_rng(seed)
        slots = rng.permutation(4)
        positions = [[0.45 + rng.uniform(-0.1, 0.1), -0.3 + 0.2 * s + rng.uniform(-0.04, 0.04), 0.02] for s in slots]
        yaws = rng.uniform(-math.radians(25), math.radians(25), size=4)
        boxes = boxes_from_scene(SCENE, positions_m=positions, yaws_rad=yaws)
        out.append((boxes, render(boxes, cache_dir)))
    return out


def estimate(r, mode="accurate", planar=True):
    est = WorkpieceEstimator(models_from_scene(SCENE), EstimatorParams(planar_prior=planar))
    detector = TagDetector(mode, tag_sizes_m=est.tag_sizes_m(), ids=est.tag_ids)
    detections = detector.detect(r.rgb, r.K, r.dist)
    return est.update(0.0, detections, r.K, r.dist, T_BASE_CAMERA), detections


def wp_errors(states, boxes):
    pos, rot = [], []
    for s, b in zip(states, boxes, strict=True):
        assert s.seen, s.name
        T = T_base_box(b)
        pos.append(1000.0 * np.linalg.norm(s.position_m - T[:3, 3]))
        rot.append(yaw_error_deg(quat_to_matrix(s.quat_xyzw), T[:3, :3]))
    return np.array(pos), np.array(rot)


def test_sim_extrinsics_file_is_the_render_camera(table1):
    _, r = table1
    np.testing.assert_allclose(T_BASE_CAMERA, r.T_world_camera, atol=1e-9)


@pytest.mark.parametrize("mode", ["accurate", "fast"])
def test_table1_wp_poses_within_3_mm_and_1_degree(table1, mode):
    boxes, r = table1
    states, detections = estimate(r, mode)
    assert [d.id for d in detections] == [0, 1, 2, 3]
    pos_mm, rot_deg = wp_errors(states, boxes)
    assert np.max(pos_mm) <= 3.0, pos_mm
    assert np.max(rot_deg) <= 1.0, rot_deg
    assert all(s.method == "planar" for s in states)


def test_table1_free_6dof_tag_pose_is_worse_than_the_planar_prior(table1):
    # Why the prior is the default: the same corners give several mm along the viewing ray at 1.5 m.
    boxes, r = table1
    free_mm, _ = wp_errors(estimate(r, planar=False)[0], boxes)
    planar_mm, _ = wp_errors(estimate(r)[0], boxes)
    assert np.median(planar_mm) < np.median(free_mm)


def test_shuffled_positions_keep_scene_order_and_ids(shuffled):
    boxes, r = shuffled
    states, _ = estimate(r)
    assert [s.name for s in states] == [w.name for w in SCENE.workpieces]
    assert [s.tag_id for s in states] == [w.tag_id for w in SCENE.workpieces]
    pos_mm, _ = wp_errors(states, boxes)
    assert np.max(pos_mm) <= 3.0, pos_mm
    # WP 1 now stands where WP 3 stood in the scene file.
    np.testing.assert_allclose(states[0].position_m, SCENE.workpieces[2].position_m, atol=0.003)


def test_randomised_layouts_every_tag_found_median_within_3_mm_1_degree(randomised):
    pos, rot = [], []
    for boxes, r in randomised:
        states, detections = estimate(r)
        assert sorted(d.id for d in detections) == [0, 1, 2, 3]
        p_mm, r_deg = wp_errors(states, boxes)
        pos += list(p_mm)
        rot += list(r_deg)
    assert np.median(pos) <= 3.0 and np.max(pos) <= 5.0, pos
    assert np.median(rot) <= 1.0, rot


def test_one_tag_hidden_keeps_the_others_right_and_that_wp_unseen(table1):
    boxes, r = table1
    hidden = boxes[1]
    outline = project_points(r.T_camera_tag[hidden.tag_id],
                             tag_corners_tag(hidden.tag_size_m * PRINTED_PER_TAG_SIZE * 0.6), r.K)
    rgb = r.rgb.copy()
    # Cover the left 60 % of the tag's centre region (a hand over it): the tag cannot decode.
    cv2.fillConvexPoly(rgb, np.round(outline).astype(np.int32), (200, 170, 140))
    occluded = type(r)(rgb=rgb, K=r.K, dist=r.dist, T_camera_tag=r.T_camera_tag, T_world_camera=r.T_world_camera)
    states, detections = estimate(occluded)
    assert 1 not in [d.id for d in detections]
    assert not states[1].seen and states[1].position_m is None
    seen = [i for i in range(4) if i != 1]
    pos_mm, rot_deg = wp_errors([states[i] for i in seen], [boxes[i] for i in seen])
    assert np.max(pos_mm) <= 3.0 and np.max(rot_deg) <= 1.0


@pytest.mark.parametrize("mode", ["accurate", "fast"])
def test_tag_free_table_gives_no_wp(cache_dir, mode):
    boxes = [type(b)(center_xyz_m=b.center_xyz_m, size_xyz_m=b.size_xyz_m) for b in boxes_from_scene(SCENE)]
    r = render(boxes, cache_dir)
    states, detections = estimate(r, mode)
    assert detections == [] and not any(s.seen for s in states)
