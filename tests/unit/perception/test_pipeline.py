"""The perception pipeline (estimator -> nominal fallback -> publish gate) on hand-made detections."""

from __future__ import annotations

import numpy as np
import pytest
from test_workpieces import T_BASE_CAMERA, K, T_tag, detection, scene_of

from hrc_common.geometry import matrix_to_quat
from hrc_perception.pipeline import WorkpiecePipeline
from hrc_perception.workpieces import PublishGate, WorkpieceEstimator, models_from_scene, quat_angle_deg

NOMINAL_XYZ = np.array([[0.1, 0.2, 0.02], [0.1, -0.2, 0.02]])
NOMINAL_QUAT = np.array([[0.0, 0.0, 0.0, 1.0]] * 2)


def pipeline(after_s: float) -> WorkpiecePipeline:
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))))
    return WorkpiecePipeline(est, PublishGate(0.002, 1.0), NOMINAL_XYZ, NOMINAL_QUAT, after_s)


def test_nothing_is_published_until_every_wp_is_seen_without_a_fallback():
    p = pipeline(0.0)
    for k in range(100):   # 20 s at 5 Hz, WP2's tag never detected
        r = p.frame(0.2 * k, [detection(1, T_tag(0.1, 0.2))], K, None, T_BASE_CAMERA)
        assert not r.publish and not r.nominal
    r = p.frame(20.0, [detection(1, T_tag(0.1, 0.2)), detection(2, T_tag(0.1, -0.2))], K, None, T_BASE_CAMERA)
    assert r.publish and all(s.seen and not s.nominal for s in r.states)


def test_the_fallback_publishes_the_nominal_pose_after_the_delay_then_the_measurement_replaces_it():
    p = pipeline(1.0)
    seen = [detection(1, T_tag(0.1, 0.2))]
    assert not p.frame(10.0, seen, K, None, T_BASE_CAMERA).publish      # first frame at 10 s
    assert not p.frame(10.8, seen, K, None, T_BASE_CAMERA).publish
    r = p.frame(11.0, seen, K, None, T_BASE_CAMERA)
    assert r.publish and r.nominal == [r.states[1].name] and r.states[1].nominal
    np.testing.assert_allclose(r.states[1].position_m, NOMINAL_XYZ[1])
    r = p.frame(11.2, seen, K, None, T_BASE_CAMERA)
    assert not r.publish and not r.nominal    # nothing moved
    # WP2 seen 1 cm off its nominal place: replaced at once and re-published (moved > 2 mm).
    r = p.frame(11.4, [*seen, detection(2, T_tag(0.11, -0.2))], K, None, T_BASE_CAMERA)
    assert r.publish and not r.states[1].nominal
    np.testing.assert_allclose(r.states[1].position_m, [0.11, -0.2, 0.02], atol=1e-6)


def test_a_non_finite_delay_is_refused():
    with pytest.raises(ValueError, match=r"nominal_after_s must be finite \(<= 0 = never\), got nan"):
        pipeline(float("nan"))


def test_a_moved_wp_is_republished_at_the_third_frame_at_rest():
    # Moved 5 cm (5x outlier_m), the WP's measurements are outliers to its estimate; the default
    # moved_after = 3 takes the new place at the 3rd frame there and the gate re-publishes it at once.
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))))
    assert est.params.moved_after == 3
    p = WorkpiecePipeline(est, PublishGate(0.002, 1.0), NOMINAL_XYZ, NOMINAL_QUAT, 0.0)
    both = [detection(1, T_tag(0.1, 0.2)), detection(2, T_tag(0.1, -0.2))]
    assert p.frame(0.0, both, K, None, T_BASE_CAMERA).publish
    moved = [detection(1, T_tag(0.1, 0.2)), detection(2, T_tag(0.15, -0.2))]
    publish = [p.frame(0.2 * k, moved, K, None, T_BASE_CAMERA) for k in range(1, 5)]
    assert [r.publish for r in publish] == [False, False, True, False]
    np.testing.assert_allclose(publish[1].states[1].position_m, [0.1, -0.2, 0.02], atol=1e-6)   # kept at frame 2
    np.testing.assert_allclose(publish[2].states[1].position_m, [0.15, -0.2, 0.02], atol=1e-6)  # new at frame 3
    np.testing.assert_allclose(publish[2].states[0].position_m, [0.1, 0.2, 0.02], atol=1e-6)    # WP1 untouched
    # At rest at the new place: accepted, nothing new to publish.
    assert not p.frame(2.0, moved, K, None, T_BASE_CAMERA).publish


def test_a_wp_slid_across_frames_publishes_nothing_on_the_way_and_its_rest_pose_at_the_third_frame_at_rest():
    # 5 cm along x and 10 deg of yaw over 8 frames (1.6 s at 5 Hz, constant speed: 6.25 mm and 1.25 deg a
    # frame, more than rest_m 3 mm apart); then at rest. Every intermediate measurement after the first is
    # > outlier_m (1 cm) from the old estimate; no three of them agree within rest_m, so none is taken.
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))))
    p = WorkpiecePipeline(est, PublishGate(0.002, 1.0), NOMINAL_XYZ, NOMINAL_QUAT, 0.0)
    wp1 = detection(1, T_tag(0.1, 0.2))

    def frame(k: int, x: float, yaw_deg: float):
        return p.frame(0.2 * k, [wp1, detection(2, T_tag(x, -0.2, yaw=np.radians(yaw_deg)))], K, None, T_BASE_CAMERA)

    assert frame(-10, 0.1, 0.0).publish
    for k in range(-9, 1):   # 2 s at rest: 11 measurements in the history
        assert not frame(k, 0.1, 0.0).publish
    on_the_way = [frame(k, 0.1 + 0.05 * k / 8, 10.0 * k / 8) for k in range(1, 8)]
    assert not any(r.publish for r in on_the_way)
    for r in on_the_way:   # the kept pose: the old one (the first step, 6 mm / 1.25 deg, joined its median of 12)
        assert np.linalg.norm(r.states[1].position_m - [0.1, -0.2, 0.02]) < 1e-6
    at_rest = [frame(k, 0.15, 10.0) for k in range(8, 12)]
    assert [r.publish for r in at_rest] == [False, False, True, False]
    s = at_rest[2].states[1]
    np.testing.assert_allclose(s.position_m, [0.15, -0.2, 0.02], atol=1e-6)
    assert quat_angle_deg(s.quat_xyzw, matrix_to_quat(T_tag(0, 0, yaw=np.radians(10.0))[:3, :3])) < 1e-4
    assert s.n_samples == 3


def test_a_wp_lifted_and_put_back_in_place_keeps_its_pose_and_publishes_nothing():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1))))
    p = WorkpiecePipeline(est, PublishGate(0.002, 1.0), NOMINAL_XYZ[:1], NOMINAL_QUAT[:1], 0.0)
    assert p.frame(0.0, [detection(1, T_tag(0.1, 0.2))], K, None, T_BASE_CAMERA).publish
    # Lifted 10 cm for two frames (the planar fit misses: 6-DOF measurements 10 cm from the estimate, rejected,
    # two agreeing ones are not moved_after 3), then back where it was (accepted: the rejections are forgotten).
    for k, z in ((1, 0.14), (2, 0.14), (3, 0.04), (4, 0.14), (5, 0.14), (6, 0.04)):
        r = p.frame(0.2 * k, [detection(1, T_tag(0.1, 0.2, z=z))], K, None, T_BASE_CAMERA)
        assert not r.publish
        np.testing.assert_allclose(r.states[0].position_m, [0.1, 0.2, 0.02], atol=1e-6)
