"""Why a WP is stale (hrc_perception.health), the restart record and its recorder (hrc_perception.restart),
the estimator's restore and the CameraInfo wait, on hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_workpieces import T_BASE_CAMERA, K, T_tag, detection, scene_of

from hrc_perception.camera_info import CameraInfoWait
from hrc_perception.health import (
    FRAMES_REFUSED,
    FRAMES_TOO_SLOW,
    NO_FRAMES,
    NO_TAGS,
    NOMINAL,
    NOT_DETECTED,
    OCCLUDED_ARM,
    OCCLUDED_HUMAN,
    OUTSIDE_IMAGE,
    REJECTED,
    STATION_EVENTS,
    TOO_SMALL,
    CameraView,
    FrameLog,
    HealthParams,
    Occluders,
    occlusion,
    sight_blocked,
    stale_cause,
    stale_causes,
    tag_corners_base,
    tag_in_image,
    tag_side_px,
)
from hrc_perception.restart import VERSION, RestartRecorder, parse_restart_state, restart_state, restore, scene_key
from hrc_perception.workpieces import EstimatorParams, WorkpieceEstimator, WorkpieceModel, WorkpieceState, models_from_scene

# A 100 x 100 px camera, f = 100 px, principal point (49.5, 49.5): at 1 m one pixel is 1 cm.
K100 = np.array([[100.0, 0.0, 49.5], [0.0, 100.0, 49.5], [0.0, 0.0, 1.0]])
T_WP_TAG = np.eye(4)


def wp_at(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, y, z]
    return T


@pytest.mark.parametrize(("xyz", "inside"), [
    ((0.0, 0.0, 1.0), True),       # centre: corners at 49.5 +- 2.5 px
    ((0.47, 0.0, 1.0), True),      # right corners at 49.5 + 47 + 2.5 = 99.0 px <= 99.5
    ((0.48, 0.0, 1.0), False),     # right corners at 100.0 px: past the last pixel's edge (99.5)
    ((0.0, -0.47, 1.0), True),     # top corners at 0.0 px >= -0.5
    ((0.0, -0.48, 1.0), False),    # top corners at -1.0 px
    ((0.0, 0.0, -1.0), False),     # behind the camera (would project inside, mirrored)
    ((2.0, 0.0, 1.0), False),      # far outside
])
def test_tag_in_image_by_its_corners(xyz, inside):
    # Camera = base frame (optical axes), tag face-on 1 m in front: the 50 mm tag spans 5 px.
    assert tag_in_image(wp_at(*xyz), T_WP_TAG, 0.05, np.eye(4), K100, None, 100, 100) is inside


def test_tag_in_image_margin():
    # Right corners at 99.0 px: 0.5 px inside the border; a 2 px margin puts them outside.
    assert tag_in_image(wp_at(0.47, 0.0, 1.0), T_WP_TAG, 0.05, np.eye(4), K100, None, 100, 100, margin_px=0.4)
    assert not tag_in_image(wp_at(0.47, 0.0, 1.0), T_WP_TAG, 0.05, np.eye(4), K100, None, 100, 100, margin_px=2.0)


def log_of(received, processed) -> FrameLog:
    log = FrameLog(horizon_s=10.0)
    for t in received:
        log.received(t)
    for t, ids in processed:
        log.processed(t, ids)
    return log


# Now t = 10 s, window 2 s: frames at t > 8 count. Tag 1 is the stale WP's, tag 0 another WP's.
@pytest.mark.parametrize(("received", "processed", "in_image", "detected_age_s", "cause"), [
    ([], [], True, math.inf, NO_FRAMES),                                           # nothing at all
    ([7.0, 7.9], [(7.0, {0, 1}), (7.9, {0, 1})], True, 2.1, NO_FRAMES),             # only before the window
    ([8.5, 9.0, 9.5], [], True, 3.0, FRAMES_REFUSED),                                # images, none usable
    ([5.0, 8.5, 9.5], [(8.5, {0}), (9.5, {0})], True, 3.0, FRAMES_TOO_SLOW),         # 2 < min_frames 3
    ([8.5, 9.0, 9.5], [(8.5, {0}), (9.0, {0}), (9.5, {0})], False, 3.0, OUTSIDE_IMAGE),
    ([8.5, 9.0, 9.5], [(8.5, {0, 1}), (9.0, {0, 1}), (9.5, {0, 1})], True, 0.5, REJECTED),  # seen, not accepted
    ([8.5, 9.0, 9.5], [(8.5, {0}), (9.0, {0}), (9.5, {0})], True, 3.0, NOT_DETECTED),  # others seen: occluded
    ([8.5, 9.0, 9.5], [(8.5, set()), (9.0, set()), (9.5, {0})], True, 3.0, NOT_DETECTED),
    ([8.5, 9.0, 9.5], [(8.5, set()), (9.0, set()), (9.5, set())], True, 3.0, NO_TAGS),  # no tag at all
    ([8.5, 9.0, 9.5], [(8.5, {1}), (9.0, set()), (9.5, set())], True, math.inf, REJECTED),
])
def test_stale_cause_hand_computed(received, processed, in_image, detected_age_s, cause):
    log = log_of(received, processed)
    assert stale_cause(10.0, 2.0, log, 1, in_image, detected_age_s, min_frames=3) == cause


def test_frames_too_slow_asks_for_fewer_frames_while_the_node_has_just_started():
    # First image at t = 9.4: 0.6 s of a 2 s window covered, floor(3 * 0.3) = 0 -> one frame is enough.
    log = log_of([9.4], [(9.4, {0})])
    assert stale_cause(10.0, 2.0, log, 1, True, math.inf, 3) == NOT_DETECTED
    # First image at t = 8.4 (1.6 s covered): floor(3 * 0.8) = 2 frames needed.
    log = log_of([8.4], [(8.4, {0})])
    assert stale_cause(10.0, 2.0, log, 1, True, math.inf, 3) == FRAMES_TOO_SLOW
    log.received(9.0)
    log.processed(9.0, {0})
    assert stale_cause(10.0, 2.0, log, 1, True, math.inf, 3) == NOT_DETECTED


def test_frame_log_forgets_beyond_its_horizon_and_frame_checks_come_first():
    log = log_of([0.0, 1.0, 10.5], [(0.0, {0}), (1.0, {0}), (10.5, {0})])
    assert log.n_received(-1.0) == 2 and len(log.processed_since(-1.0)) == 2   # t = 0 dropped at t = 10.5
    assert log.last_processed() == 10.5
    # A WP outside the image, but the frames themselves are the problem: the frame cause wins.
    assert stale_cause(20.0, 2.0, log, 1, False, math.inf, 3) == NO_FRAMES


# --- occlusion: camera 1 m above a 50 mm tag lying face up at the origin ------------------------------------
CAMERA = np.array([0.0, 0.0, 1.0])
CORNERS = tag_corners_base(np.eye(4), np.eye(4), 0.05)           # (+-0.025, +-0.025, 0)


def bar(x: float, z: float) -> np.ndarray:
    """A 1 m bar along y at (x, z): its distance to a sight line is its distance in the xz plane."""
    return np.array([[[x, -0.5, z], [x, 0.5, z]]])


def test_tag_corners_base_are_the_tag_square_in_the_base_frame():
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.1, 0.04]
    np.testing.assert_allclose(np.sort(tag_corners_base(T, np.eye(4), 0.05)[:, 0]), [0.275, 0.275, 0.325, 0.325])
    np.testing.assert_allclose(tag_corners_base(T, np.eye(4), 0.05)[:, 2], 0.04)


@pytest.mark.parametrize(("x", "z", "radius", "blocked"), [
    # Sight line to a +x corner: x = 0.025 s, z = 1 - s; a bar at (0.0525, 0.5) is |0.5 * 0.025 - 0.0525| /
    # sqrt(1 + 0.025^2) = 0.039988 m from it (the -x corners: 0.065 / 1.0003 = 0.06498 m).
    (0.0525, 0.5, 0.05, True),
    (0.0525, 0.5, 0.0399, False),
    (0.0525, 0.5, 0.0400, True),
    (-0.0525, 0.5, 0.05, True),       # mirrored: the -x corners' lines
    (0.0525, -0.2, 0.05, False),      # under the table, beyond the tag: sqrt(0.0275^2 + 0.2^2) = 0.202 m from a corner
    (0.0525, 1.3, 0.05, False),       # behind the camera: sqrt(0.0525^2 + 0.3^2) = 0.305 m from its centre
])
def test_sight_blocked_hand_computed(x, z, radius, blocked):
    assert sight_blocked(CAMERA, CORNERS, Occluders(bar(x, z), radius, 0.0)) is blocked


def test_occlusion_arm_first_then_human_only_with_fresh_data():
    arm = Occluders(bar(0.0525, 0.5), 0.05, stamp_s=9.8)
    human = Occluders(bar(0.0, 0.3), 0.05, stamp_s=9.9)
    nothing = Occluders(np.zeros((0, 2, 3)), 0.05, stamp_s=10.0)
    assert occlusion(10.0, CAMERA, CORNERS, arm, human, max_age_s=0.5) == OCCLUDED_ARM
    assert occlusion(10.0, CAMERA, CORNERS, nothing, human, max_age_s=0.5) == OCCLUDED_HUMAN
    assert occlusion(10.0, CAMERA, CORNERS, None, None, max_age_s=0.5) == ""
    assert occlusion(10.0, CAMERA, CORNERS, nothing, nothing, max_age_s=0.5) == ""
    # The arm's joint states 0.2 s old, the skeleton 0.1 s: with max_age_s 0.15 only the skeleton counts.
    assert occlusion(10.0, CAMERA, CORNERS, arm, human, max_age_s=0.15) == OCCLUDED_HUMAN
    assert occlusion(10.0, CAMERA, CORNERS, arm, human, max_age_s=0.05) == ""
    # The bar 0.1 m aside of every sight line: nothing in the way.
    assert occlusion(10.0, CAMERA, CORNERS, Occluders(bar(0.2, 0.5), 0.05, 10.0), None, 0.5) == ""


def test_stale_cause_says_occluded_only_for_a_tag_not_detected():
    log = log_of([8.5, 9.0, 9.5], [(8.5, {0}), (9.0, {0}), (9.5, {0})])
    assert stale_cause(10.0, 2.0, log, 1, True, 3.0, 3, occluded=OCCLUDED_ARM) == OCCLUDED_ARM
    assert stale_cause(10.0, 2.0, log, 1, True, 3.0, 3, occluded=OCCLUDED_HUMAN) == OCCLUDED_HUMAN
    assert stale_cause(10.0, 2.0, log, 1, True, 3.0, 3, occluded="") == NOT_DETECTED
    assert stale_cause(10.0, 2.0, log, 1, False, 3.0, 3, occluded=OCCLUDED_ARM) == OUTSIDE_IMAGE
    # Detected but rejected: the tag is visible, whatever is near its sight lines.
    assert stale_cause(10.0, 2.0, log, 1, True, 0.5, 3, occluded=OCCLUDED_ARM) == REJECTED
    # No tag at all, but the arm is known to cover this one: the arm is the better answer for it.
    empty = log_of([8.5, 9.0, 9.5], [(8.5, set()), (9.0, set()), (9.5, set())])
    assert stale_cause(10.0, 2.0, empty, 1, True, 3.0, 3, occluded=OCCLUDED_ARM) == OCCLUDED_ARM


@pytest.mark.parametrize(("change", "match"), [({"min_frames": 0}, "min_frames must be >= 1, got 0"),
                                               ({"arm_radius_m": 0.0}, "arm_radius_m must be a positive number, got 0.0"),
                                               ({"occluder_max_age_s": math.nan}, "occluder_max_age_s must be a positive number, got nan"),
                                               ({"image_margin_px": -1.0}, "image_margin_px must be a number >= 0, got -1.0"),
                                               ({"image_margin_px": math.nan}, "image_margin_px must be a number >= 0, got nan")])
def test_bad_health_params_are_refused(change, match):
    with pytest.raises(ValueError, match=match):
        HealthParams(**change)


# --- restart record ---------------------------------------------------------------------------

KEY = scene_key("table1", ["wp1", "wp2"], [0, 1])
POS = np.array([[0.45, -0.3, 0.02], [0.45, -0.1, 0.02]])
QUAT = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, math.sin(0.1), math.cos(0.1)]])


def test_restart_record_round_trip():
    rec = restart_state(KEY, POS, QUAT, [4.0, 5.0], 5.5)
    assert rec["version"] == VERSION and all(isinstance(v, float) for v in rec["positions_m"][0])
    poses, why = parse_restart_state(rec, KEY, now=6.0)
    assert why == "" and poses is not None
    assert [p.name for p in poses] == ["wp1", "wp2"] and [p.last_seen_s for p in poses] == [4.0, 5.0]
    np.testing.assert_array_equal([p.position_m for p in poses], POS)
    np.testing.assert_allclose([p.quat_xyzw for p in poses], QUAT, atol=1e-15)


@pytest.mark.parametrize(("mutate", "why"), [
    (lambda r: r.update(scene="row6"), "scene"),
    (lambda r: r.update(names=["wp1", "wpX"]), "names"),
    (lambda r: r.update(tag_ids=[0, 7]), "tag_ids"),
    (lambda r: r.update(version=0), "version"),
    (lambda r: r.update(stamp_s=60.0), "later than now"),
    (lambda r: r.update(last_seen_s=[4.0, 61.0]), "later than now"),
    (lambda r: r.update(positions_m=[[0.0, 0.0, 0.0]]), "shapes"),
    (lambda r: r.update(quats_xyzw=[[0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]]), "norms"),
    (lambda r: r.update(positions_m=[[math.nan, 0.0, 0.0], [0.0, 0.0, 0.0]]), "NaN"),
    (lambda r: r.pop("stamp_s"), "malformed"),
])
def test_restart_record_of_another_scene_or_session_is_not_used(mutate, why):
    rec = restart_state(KEY, POS, QUAT, [4.0, 5.0], 5.5)
    mutate(rec)
    poses, reason = parse_restart_state(rec, KEY, now=10.0)
    assert poses is None and why in reason
    assert parse_restart_state("junk", KEY, 10.0)[0] is None


def test_estimator_restore_then_first_measurement_replaces_it_and_far_ones_count_as_moved():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))),
                             EstimatorParams(moved_after=5))
    est.restore(0, [0.1, 0.2, 0.02], [0.0, 0.0, 0.0, 1.0], last_seen_s=3.0)
    est.restore(1, [0.1, -0.2, 0.02], [0.0, 0.0, 0.0, 1.0], last_seen_s=4.0)
    s1, s2 = est.states(5.5)
    assert s1.seen and s1.restored and s1.method == "restored" and s1.n_samples == 0
    assert s1.age_s == pytest.approx(2.5) and s1.stale and s2.age_s == pytest.approx(1.5) and not s2.stale
    assert s1.detected_age_s == math.inf
    with pytest.raises(ValueError, match="wp1: already has an estimate, not restoring over it"):
        est.restore(0, [0.1, 0.2, 0.02], [0.0, 0.0, 0.0, 1.0], 3.0)
    # WP1 seen where it was (3 mm off): accepted, fresh, no longer restored. WP2 seen 5 cm away: rejected
    # moved_after - 1 = 4 times (restored pose kept, detected but not accepted), the 5th replaces it.
    s1, s2 = est.update(6.0, [detection(1, T_tag(0.103, 0.2)), detection(2, T_tag(0.15, -0.2))], K, None, T_BASE_CAMERA)
    assert not s1.restored and s1.method == "planar" and s1.age_s == 0.0
    np.testing.assert_allclose(s1.position_m, [0.103, 0.2, 0.02], atol=1e-6)
    for k in range(1, 4):
        s1, s2 = est.update(6.0 + k, [detection(2, T_tag(0.15, -0.2))], K, None, T_BASE_CAMERA)
    assert s2.restored and s2.detected_age_s == 0.0 and s2.age_s == pytest.approx(5.0)
    np.testing.assert_allclose(s2.position_m, [0.1, -0.2, 0.02])
    s1, s2 = est.update(10.0, [detection(2, T_tag(0.15, -0.2))], K, None, T_BASE_CAMERA)
    assert not s2.restored and s2.age_s == 0.0
    np.testing.assert_allclose(s2.position_m, [0.15, -0.2, 0.02], atol=1e-6)


def test_estimator_refuses_an_invalid_restored_pose():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1))))
    with pytest.raises(ValueError, match="wp1: invalid restored pose"):
        est.restore(0, [0.1, math.nan, 0.02], [0.0, 0.0, 0.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="wp1: invalid restored pose"):
        est.restore(0, [0.1, 0.2, 0.02], [0.0, 0.0, 0.5, 0.5], 1.0)


def test_estimator_nominal_pose_is_replaced_by_the_first_measurement_even_far_from_it():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.1, 0.2, 0.0, 1), (0.1, -0.2, 0.0, 2))))
    est.update(1.0, [detection(1, T_tag(0.1, 0.2))], K, None, T_BASE_CAMERA)
    assert [s.seen for s in est.states(1.0)] == [True, False]
    with pytest.raises(ValueError, match="wp1: already has an estimate, not assuming the nominal pose over it"):
        est.assume_nominal(0, [0.1, 0.2, 0.02], [0.0, 0.0, 0.0, 1.0], 6.0)
    est.assume_nominal(1, [0.1, -0.2, 0.02], [0.0, 0.0, 0.0, 1.0], 6.0)
    s2 = est.states(9.0)[1]
    assert s2.seen and s2.nominal and s2.method == "nominal" and not s2.restored and s2.n_samples == 0
    assert s2.age_s == pytest.approx(3.0) and s2.stale and s2.detected_age_s == math.inf
    # Seen 4 cm from the nominal pose (4x outlier_m): a restored pose would need moved_after rejections,
    # the nominal one was never measured and is replaced at once.
    s2 = est.update(9.5, [detection(2, T_tag(0.14, -0.2))], K, None, T_BASE_CAMERA)[1]
    assert not s2.nominal and s2.method == "planar" and s2.n_samples == 1 and s2.age_s == 0.0
    np.testing.assert_allclose(s2.position_m, [0.14, -0.2, 0.02], atol=1e-6)


def test_tag_side_and_the_too_small_cause():
    # Face-on 50 mm tag at 1 m with f = 100 px: 5 px a side; at 0.25 m 20 px; turned 60 deg about x: 5 * cos 60 = 2.5 px.
    assert tag_side_px(wp_at(0.0, 0.0, 1.0), T_WP_TAG, 0.05, np.eye(4), K100, None) == pytest.approx(5.0)
    assert tag_side_px(wp_at(0.0, 0.0, 0.25), T_WP_TAG, 0.05, np.eye(4), K100, None) == pytest.approx(20.0)
    tilted = wp_at(0.0, 0.0, 1.0)
    c, s = math.cos(math.radians(60.0)), math.sin(math.radians(60.0))
    tilted[:3, :3] = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    assert tag_side_px(tilted, T_WP_TAG, 0.05, np.eye(4), K100, None) == pytest.approx(2.5, abs=0.05)
    assert tag_side_px(wp_at(0.0, 0.0, -1.0), T_WP_TAG, 0.05, np.eye(4), K100, None) == 0.0
    others = log_of([8.5, 9.0, 9.5], [(8.5, {0}), (9.0, {0}), (9.5, {0})])
    assert stale_cause(10.0, 2.0, others, 1, True, 3.0, 3, side_px=5.0, min_side_px=10.0) == TOO_SMALL
    assert stale_cause(10.0, 2.0, others, 1, True, 3.0, 3, side_px=20.0, min_side_px=10.0) == NOT_DETECTED
    # Detected (and rejected) in the window: not too small to see, whatever its size.
    seen = log_of([8.5, 9.0, 9.5], [(8.5, {0, 1}), (9.0, {0, 1}), (9.5, {0, 1})])
    assert stale_cause(10.0, 2.0, seen, 1, True, 0.5, 3, side_px=5.0, min_side_px=10.0) == REJECTED


# --- the node's per-WP diagnosis, restart recorder and CameraInfo wait -------------------------------------


def _state(name: str, tag_id: int, xyz=None, stale: bool = True, nominal: bool = False) -> WorkpieceState:
    seen = xyz is not None
    return WorkpieceState(name, tag_id, seen, None if xyz is None else np.array(xyz, dtype=float),
                          None if xyz is None else np.array([0.0, 0.0, 0.0, 1.0]), 3.0 if seen else math.inf,
                          stale, 1 if seen else 0, "nominal" if nominal else ("planar" if seen else ""), False, math.inf,
                          nominal)


def test_stale_causes_per_wp_hand_computed():
    # Camera = base frame (optical axes), K100 and 100 x 100 px; tags face-on (T_wp_tag = I), 50 mm.
    models = [WorkpieceModel(f"wp{i}", i, 0.05, np.eye(4), 0.0) for i in range(6)]
    states = [_state("wp0", 0, (0.0, 0.1, 1.0), stale=False),   # fresh: no cause
              _state("wp1", 1),                                 # never seen: no cause
              _state("wp2", 2, (0.1, 0.0, 1.0), nominal=True),  # on the scene file's pose
              _state("wp3", 3, (0.0, 0.0, 1.0)),                # in view (49.5 +- 2.5 px), 5 px a side, not detected
              _state("wp4", 4, (2.0, 0.0, 1.0)),                # 200 px right of the centre: outside
              _state("wp5", 5, (0.1, 0.0, 10.0))]               # at 10 m: 0.5 px a side < 4 px
    log = log_of([8.5, 9.0, 9.5], [(8.5, {0}), (9.0, {0}), (9.5, {0})])   # only wp0's tag seen in the window
    params = HealthParams(min_tag_side_px=4.0)
    view = CameraView(np.eye(4), K100, None, 100, 100)
    assert stale_causes(10.0, states, models, log, 2.0, params, view, None, None) == [
        "", "", NOMINAL, NOT_DETECTED, OUTSIDE_IMAGE, TOO_SMALL]
    # A forearm across wp3's sight lines at z = 0.5 m (0.0125 m from the nearest, radius 0.06 m), 0.1 s old:
    # occluded by the human; as the arm (checked first) it is the arm's; 0.6 s old (> 0.5 s): not used.
    forearm = np.array([[[0.0, -0.5, 0.5], [0.0, 0.5, 0.5]]])
    human = Occluders(forearm, 0.06, 9.9)
    assert stale_causes(10.0, states, models, log, 2.0, params, view, None, human)[3] == OCCLUDED_HUMAN
    assert stale_causes(10.0, states, models, log, 2.0, params, view, Occluders(forearm, 0.04, 9.9), human)[3] == OCCLUDED_ARM
    assert stale_causes(10.0, states, models, log, 2.0, params, view, None, Occluders(forearm, 0.06, 9.4))[3] == NOT_DETECTED
    # No CameraInfo yet: every tag counts as in view and large enough, the frame checks decide.
    assert stale_causes(10.0, states, models, log, 2.0, params, CameraView(np.eye(4)), None, None) == [
        "", "", NOMINAL, NOT_DETECTED, NOT_DETECTED, NOT_DETECTED]
    assert stale_causes(10.0, states, models, log_of([], []), 2.0, params, view, None, None)[3:] == [NO_FRAMES] * 3


def test_station_events_are_the_causes_a_moving_human_or_arm_makes():
    assert STATION_EVENTS == {OCCLUDED_ARM, OCCLUDED_HUMAN, NOT_DETECTED, REJECTED}
    assert {NO_FRAMES, FRAMES_REFUSED, FRAMES_TOO_SLOW, OUTSIDE_IMAGE, TOO_SMALL, NO_TAGS, NOMINAL}.isdisjoint(STATION_EVENTS)


def test_restart_recorder_stores_each_publication_and_refreshes_changed_last_seen_times_at_most_once_a_period():
    est = WorkpieceEstimator(models_from_scene(scene_of((0.45, -0.3, 0.0, 0), (0.45, -0.1, 0.0, 1))))
    est.restore(0, POS[0], QUAT[0], 4.0)
    est.restore(1, POS[1], QUAT[1], 5.0)
    published = [(POS[0], QUAT[0]), (POS[1], QUAT[1])]
    rec = RestartRecorder(KEY, period_s=1.0)
    assert rec.refresh(9.0, published, est) is None          # nothing stored yet: nothing to refresh
    assert rec.published(5.5, None, est) is None              # nothing published
    first = rec.published(5.5, published, est)
    assert first == restart_state(KEY, POS, QUAT, [4.0, 5.0], 5.5)
    rec.stored(first, 5.5)
    assert rec.refresh(9.0, published, est) is None          # last-seen times unchanged: no write
    est._last_seen[1] = 6.0                                   # WP 2 measured again at 6.0 s (same pose)
    assert rec.refresh(6.4, published, est) is None           # 0.9 s after the last store: not yet
    second = rec.refresh(6.5, published, est)                 # 1.0 s after: due
    assert second is not None and second["last_seen_s"] == [4.0, 6.0] and second["stamp_s"] == 5.5
    assert rec.refresh(6.6, published, est) is not None       # not stored (master down): made again
    rec.stored(second, 6.6)
    assert rec.refresh(9.0, published, est) is None
    # A WP with no estimate (never measured) counts as seen at the publication.
    empty = WorkpieceEstimator(models_from_scene(scene_of((0.45, -0.3, 0.0, 0), (0.45, -0.1, 0.0, 1))))
    assert rec.published(7.0, published, empty)["last_seen_s"] == [7.0, 7.0]


def test_restore_seeds_the_estimator_with_a_valid_record_only():
    rec = restart_state(KEY, POS, QUAT, [4.0, 5.0], 5.5)
    est = WorkpieceEstimator(models_from_scene(scene_of((0.45, -0.3, 0.0, 0), (0.45, -0.1, 0.0, 1))))
    poses, why = restore(est, rec, KEY, now=6.0)
    assert why == "" and poses is not None
    s1, s2 = est.states(6.0)
    assert s1.restored and s2.restored and s1.age_s == pytest.approx(2.0) and s2.age_s == pytest.approx(1.0)
    np.testing.assert_array_equal(s1.position_m, POS[0])
    other = WorkpieceEstimator(models_from_scene(scene_of((0.45, -0.3, 0.0, 0), (0.45, -0.1, 0.0, 1))))
    poses, why = restore(other, rec, KEY, now=5.0)            # stored later than now: a new session
    assert poses is None and "later than now" in why and not any(s.seen for s in other.states(5.0))


def test_camera_info_wait_is_quiet_for_its_wait_then_overdue():
    wait = CameraInfoWait(wait_s=5.0)
    assert CameraInfoWait().wait_s == 5.0
    assert not wait.overdue(100.0)          # the first image without a CameraInfo starts the wait
    assert not wait.overdue(104.9)
    assert wait.overdue(105.0) and wait.overdue(200.0)
