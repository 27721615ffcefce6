"""Tag detector against pybullet renders with exact ground truth (ROS-free).

Renders are made once per module (TinyRenderer, 2x supersampled so edges are anti-aliased like a
real sensor's); each test only runs the detector on them.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
import pupil_apriltags
import pytest
import yaml
from box_layouts import random_boxes, row_of_boxes

from hrc_perception.camera_info import CameraIntrinsics, camera_intrinsics_from_dict, load_camera_info_yaml
from hrc_perception.detector import PerceptionInputError, TagDetector, project_points, solve_tag_pose
from hrc_perception.tags import BLACK_CELLS, aruco_dictionary, official_tag_cells, tag_corners_tag, tag_image
from hrc_tool.sim.render import BoxSpec, CameraSpec, TagScene, intrinsics

REPO = Path(__file__).resolve().parents[3]
TABLE1_TAG_M = 0.03
SIDE_TAG_M = 0.056
WIDTH, HEIGHT = 1280, 720
# Camera ~1 m from the row, 50 degrees above the table (the 30 mm tags fail to decode at 1.5 m; see perception/README.md).
TABLE1_CAMERA = CameraSpec(width=WIDTH, height=HEIGHT, eye_m=(0.15, -0.62, 0.07 + 0.77), target_m=(0.0, 0.0, 0.07))


@contextmanager
def apriltag_library_detector() -> Iterator[pupil_apriltags.Detector]:
    """The AprilTag C library's detector for tag36h11, destroyed in the library's own order.

    pupil_apriltags 1.0.4's ``Detector.__del__`` frees its tag family first and the detector second, and the
    detector's destroy (``apriltag_detector_clear_families`` -> ``quick_decode_uninit``) then reads and writes
    the freed family (a use after free). CI stop 26 died of it: an abort in the next malloc, inside OpenCV, in
    this module's test. Reproduced with freed memory poisoned: under MALLOC_PERTURB_=165 a loop of 200
    ``pupil_apriltags.Detector(families="tag36h11").detect(image)`` on an image of one tag crashed (bus error)
    in every run from a shell, the same loop through this helper in none. Whether a use after free crashes
    depends on the heap's layout, though (the family-first order did not crash inside a pytest process), so
    no test rests on it. So the detector goes first here and ``__del__`` is left nothing to do.
    """
    det = pupil_apriltags.Detector(families="tag36h11")
    try:
        yield det
    finally:
        ptr, families = det.tag_detector_ptr, list(det.tag_families.values())
        det.tag_detector_ptr = None
        det.libc.apriltag_detector_destroy.restype = None
        det.libc.apriltag_detector_destroy(ptr)
        det.libc.tag36h11_destroy.restype = None
        for family in families:
            det.libc.tag36h11_destroy(family)


def rotation_error_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


def errors(render, detections):
    """(position errors mm, orientation errors deg) of detections against the render's ground truth."""
    pos, rot = [], []
    for d in detections:
        T_gt = render.T_camera_tag[d.id]
        pos.append(1000.0 * np.linalg.norm(d.T_camera_tag[:3, 3] - T_gt[:3, 3]))
        rot.append(rotation_error_deg(d.T_camera_tag[:3, :3], T_gt[:3, :3]))
    return np.array(pos), np.array(rot)


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("tag_cache")


@pytest.fixture(scope="module")
def table1_render(cache_dir):
    with TagScene(row_of_boxes(4, tag_size_m=TABLE1_TAG_M, first_tag_id=1), cache_dir) as scene:
        return scene.render(TABLE1_CAMERA, supersample=2)


@pytest.fixture(scope="module")
def side_layout_renders(cache_dir):
    """6 WPs lying on their 0.3 x 0.07 side (56 mm tags), random seeded layout, camera at 1.5 m."""
    boxes = random_boxes(np.random.default_rng(7), 6, tag_size_m=SIDE_TAG_M, size_xyz_m=(0.07, 0.3, 0.04),
                         extent_m=0.3, min_gap_m=0.12)
    renders = []
    with TagScene(boxes, cache_dir) as scene:
        for az_deg in (-20.0, 15.0):
            a, e = math.radians(az_deg - 90.0), math.radians(50.0)
            eye = (1.5 * math.cos(e) * math.cos(a), 1.5 * math.cos(e) * math.sin(a), 0.04 + 1.5 * math.sin(e))
            renders.append(scene.render(CameraSpec(width=WIDTH, height=HEIGHT, eye_m=eye, target_m=(0, 0, 0.04)),
                                        supersample=2))
    return renders


@pytest.fixture(scope="module")
def tag_free_render(cache_dir):
    boxes = [BoxSpec(center_xyz_m=b.center_xyz_m) for b in row_of_boxes(4)]
    with TagScene(boxes, cache_dir) as scene:
        return scene.render(TABLE1_CAMERA, supersample=2)


@pytest.fixture(scope="module")
def occluded_render(cache_dir):
    boxes = row_of_boxes(4, tag_size_m=TABLE1_TAG_M, first_tag_id=1)
    # A thin plate hovering 3 cm above the second tag, covering about half of it.
    occluder = BoxSpec(center_xyz_m=(boxes[1].center_xyz_m[0] - 0.02, 0.0, 0.1 + 0.005), size_xyz_m=(0.04, 0.06, 0.01),
                       rgba=(0.2, 0.3, 0.6, 1.0))
    with TagScene([*boxes, occluder], cache_dir) as scene:
        return scene.render(TABLE1_CAMERA, supersample=2)


# --- tag images and conventions ---------------------------------------------------------------


@pytest.mark.parametrize("tag_id", [0, 1, 42, 586])
def test_official_image_is_opencv_marker_rotated_180_with_white_border(tag_id):
    cells = official_tag_cells(tag_id)
    assert cells.shape == (10, 10)
    assert np.all(cells[0] == 255) and np.all(cells[-1] == 255) and np.all(cells[:, 0] == 255)
    assert np.all(cells[1, 1:-1] == 0)
    opencv = cv2.aruco.generateImageMarker(aruco_dictionary(), tag_id, BLACK_CELLS, borderBits=1)
    np.testing.assert_array_equal(cells[1:-1, 1:-1], np.rot90(opencv, 2))


@pytest.mark.parametrize("tag_id", [0, 7, 300])
def test_apriltag_library_reads_our_upright_image_with_first_corner_bottom_left(tag_id):
    # The AprilTag C library is the reference for the official orientation and its corner order.
    canvas = np.full((300, 300), 255, np.uint8)
    canvas[70:230, 70:230] = tag_image(tag_id, 16)
    with apriltag_library_detector() as library:
        (det,) = library.detect(canvas)
    assert det.tag_id == tag_id
    # Black square spans pixels 86..213: edges at 85.5 / 213.5 in OpenCV's pixel-centre convention.
    expected = np.array([[85.5, 213.5], [213.5, 213.5], [213.5, 85.5], [85.5, 85.5]])
    np.testing.assert_allclose(det.corners - 0.5, expected, atol=0.6)
    ours = TagDetector("accurate", tag_size_m=0.1).detect(canvas, intrinsics(CameraSpec(width=300, height=300)))
    assert [d.id for d in ours] == [tag_id]
    np.testing.assert_allclose(ours[0].corners_px, expected, atol=0.6)


def test_tag_corners_follow_documented_order():
    s = 0.04
    np.testing.assert_allclose(tag_corners_tag(s)[:, :2], [[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])


def test_fronto_parallel_square_gets_exact_pose():
    # IPPE square alone returns a wrong rotation for exactly this case.
    K = intrinsics(CameraSpec(width=640, height=480))
    T_true = np.eye(4)
    T_true[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T_true[:3, 3] = [0.01, 0.0, 0.5]
    corners = project_points(T_true, tag_corners_tag(0.1), K)
    T, err = solve_tag_pose(corners, 0.1, K, np.zeros(0))
    assert err < 1e-6
    np.testing.assert_allclose(T, T_true, atol=1e-9)


def test_exactly_symmetric_trapezoid_gets_a_pose_where_ippe_square_gives_nan():
    # Corners the detector measured on the station camera's 1280x720 frame at 1.0 m (the nearest tag,
    # straight ahead of the level camera): mirror-symmetric about cx to the last bit.
    K = np.array([[869.1168824543142, 0.0, 639.5], [0.0, 869.1168824543142, 359.5], [0.0, 0.0, 1.0]])
    corners = np.array([[611.8826435629563, 630.2452614921744], [667.1173564370437, 630.2452614921744],
                        [666.033986731051, 579.398059545118], [612.966013268949, 579.398059545118]])
    obj, order = tag_corners_tag(0.05), [3, 2, 1, 0]
    _, _, _, errs = cv2.solvePnPGeneric(obj[order], corners[order], K, np.zeros(0), flags=cv2.SOLVEPNP_IPPE_SQUARE)
    assert np.all(np.isnan(errs))
    _, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj[order], corners[order], K, np.zeros(0), flags=cv2.SOLVEPNP_SQPNP)
    T, err = solve_tag_pose(corners, 0.05, K, np.zeros(0))
    assert T is not None and err < 0.05     # px
    np.testing.assert_allclose(T[:3, 3], tvecs[0].ravel(), atol=1e-4)     # m: two solvers, the same pose to 0.1 mm
    np.testing.assert_allclose(cv2.Rodrigues(T[:3, :3])[0].ravel(), rvecs[0].ravel(), atol=1e-3)     # rad


def test_render_intrinsics_follow_pybullet_fov():
    K = intrinsics(CameraSpec(width=1280, height=720, fov_y_deg=54.0))
    fy = 720 / (2 * math.tan(math.radians(27.0)))
    np.testing.assert_allclose(K, [[fy, 0, 639.5], [0, fy, 359.5], [0, 0, 1]])


def test_render_camera_pose_looks_at_target(table1_render):
    T = table1_render.T_world_camera
    forward = np.subtract(TABLE1_CAMERA.target_m, TABLE1_CAMERA.eye_m)
    np.testing.assert_allclose(T[:3, 3], TABLE1_CAMERA.eye_m, atol=1e-6)
    np.testing.assert_allclose(T[:3, 2], forward / np.linalg.norm(forward), atol=1e-6)
    assert T[2, 1] < 0.0  # optical y (image down) points down in the world


# --- detection on renders ---------------------------------------------------------------------


def test_table1_every_tag_found_with_accurate_pose(table1_render):
    r = table1_render
    detections = TagDetector("accurate", tag_size_m=TABLE1_TAG_M).detect(r.rgb, r.K, r.dist)
    assert [d.id for d in detections] == [1, 2, 3, 4]
    pos_mm, rot_deg = errors(r, detections)
    assert np.median(pos_mm) <= 3.0, pos_mm
    assert np.median(rot_deg) <= 1.0, rot_deg
    assert all(d.reprojection_error_px < 0.5 for d in detections)


def test_table1_fast_mode_finds_most_tags_with_accurate_pose(table1_render):
    # The fast mode's native-resolution proposal pass loses some of these ~20 px tags (see perception/README.md).
    r = table1_render
    detections = TagDetector("fast", tag_size_m=TABLE1_TAG_M).detect(r.rgb, r.K, r.dist)
    ids = [d.id for d in detections]
    assert set(ids) <= {1, 2, 3, 4} and len(ids) >= 3
    pos_mm, rot_deg = errors(r, detections)
    assert np.median(pos_mm) <= 3.0, pos_mm
    assert np.median(rot_deg) <= 1.0, rot_deg


@pytest.mark.parametrize("mode", ["accurate", "fast"])
def test_projected_ground_truth_corners_match_detected(table1_render, side_layout_renders, mode):
    for r in [table1_render, *side_layout_renders]:
        detector = TagDetector(mode, tag_size_m=TABLE1_TAG_M, tag_sizes_m=r.tag_sizes_m)
        for d in detector.detect(r.rgb, r.K, r.dist):
            gt = project_points(r.T_camera_tag[d.id], tag_corners_tag(r.tag_sizes_m[d.id]), r.K)
            assert np.abs(d.corners_px - gt).max() < 1.0, (d.id, d.corners_px - gt)


def test_random_side_layout_at_1_5_m(side_layout_renders):
    pos, rot = [], []
    for r in side_layout_renders:
        detections = TagDetector("accurate", tag_size_m=SIDE_TAG_M).detect(r.rgb, r.K, r.dist)
        assert sorted(d.id for d in detections) == sorted(r.T_camera_tag)
        p_mm, r_deg = errors(r, detections)
        pos += list(p_mm)
        rot += list(r_deg)
    # Measured 3.2 mm median here (two tags seen edge-on at 11-12 mm); 1.3 mm on other layouts at 1.5 m.
    # Depth is the weak axis: 3 mm at 1.5 m needs corners to ~0.05 px on a 26 px tag.
    assert np.median(pos) <= 4.0, pos
    assert np.median(rot) <= 1.0, rot


@pytest.mark.parametrize("mode", ["accurate", "fast"])
def test_no_detections_without_tags(tag_free_render, mode):
    r = tag_free_render
    assert TagDetector(mode).detect(r.rgb, r.K, r.dist) == []
    noise = np.random.default_rng(3).integers(0, 256, size=(HEIGHT, WIDTH, 3), dtype=np.uint8)
    assert TagDetector(mode).detect(noise, r.K) == []


def test_partial_occlusion_keeps_the_others_right(occluded_render):
    r = occluded_render
    detections = {d.id: d for d in TagDetector("accurate", tag_size_m=TABLE1_TAG_M).detect(r.rgb, r.K, r.dist)}
    assert {1, 3, 4} <= set(detections)
    assert set(detections) <= {1, 2, 3, 4}
    pos_mm, rot_deg = errors(r, [detections[i] for i in (1, 3, 4)])
    assert np.max(pos_mm) <= 5.0 and np.max(rot_deg) <= 2.0
    if 2 in detections:  # a half-hidden tag may be lost, but must never get a made-up pose
        (p2,), _ = errors(r, [detections[2]])
        assert p2 <= 10.0


def test_ids_filter_and_per_id_sizes(table1_render):
    r = table1_render
    detections = TagDetector("accurate", tag_size_m=0.5, tag_sizes_m={2: TABLE1_TAG_M, 3: TABLE1_TAG_M},
                             ids={2, 3}).detect(r.rgb, r.K, r.dist)
    assert [d.id for d in detections] == [2, 3]
    assert np.max(errors(r, detections)[0]) <= 5.0


def test_bgr_and_mono_inputs_match_rgb(table1_render):
    r = table1_render
    det = TagDetector("accurate", tag_size_m=TABLE1_TAG_M)
    ref = det.detect(r.rgb, r.K)
    bgr = det.detect(np.ascontiguousarray(r.rgb[..., ::-1]), r.K, encoding="bgr8")
    mono = det.detect(cv2.cvtColor(r.rgb, cv2.COLOR_RGB2GRAY), r.K)
    for other in (bgr, mono):
        assert [d.id for d in other] == [d.id for d in ref]
        for a, b in zip(ref, other, strict=True):
            assert np.abs(a.corners_px - b.corners_px).max() < 0.05


# --- bad input ----------------------------------------------------------------------------------

K_OK = intrinsics(CameraSpec(width=64, height=48))
IMG_OK = np.zeros((48, 64, 3), np.uint8)


@pytest.mark.parametrize(
    ("image", "K", "kwargs", "message"),
    [
        (np.zeros((0, 0, 3), np.uint8), K_OK, {}, "empty"),
        (None, K_OK, {}, "numpy array"),
        ("garbage", K_OK, {}, "numpy array"),
        (np.zeros(100, np.uint8), K_OK, {}, "HxW"),
        (np.zeros((48, 64, 3), np.float32), K_OK, {}, "uint8"),
        (np.zeros((48, 64, 3), np.uint16), K_OK, {}, "uint8"),
        (np.zeros((48, 64, 2), np.uint8), K_OK, {}, "channels"),
        (IMG_OK, K_OK, {"encoding": "mono8"}, "channels"),
        (IMG_OK, K_OK, {"encoding": "yuv422"}, "encoding"),
        (np.zeros((4, 4), np.uint8), K_OK, {}, "too small"),
        (IMG_OK, np.zeros((3, 3)), {}, "focal length"),
        (IMG_OK, np.diag([0.0, 500.0, 1.0]), {}, "focal length"),
        (IMG_OK, np.eye(2), {}, "3x3"),
        (IMG_OK, np.full((3, 3), np.nan), {}, "NaN"),
        (IMG_OK, K_OK, {"dist": np.zeros(3)}, "distortion"),
        (IMG_OK, K_OK, {"dist": [np.nan] * 5}, "distortion"),
    ],
)
def test_bad_input_raises_clear_error(image, K, kwargs, message):
    with pytest.raises(PerceptionInputError, match=message):
        TagDetector().detect(image, K, **kwargs)
    assert issubclass(PerceptionInputError, ValueError)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"image_width": 0}, "image_width"),
        ({"camera_matrix": {"rows": 3, "cols": 3, "data": [0.0] * 9}}, "focal length"),
        ({"camera_matrix": {"rows": 3, "cols": 3, "data": [1.0] * 4}}, "says 3x3"),
        ({"camera_matrix": None}, "camera_matrix"),
        ({"distortion_model": "equidistant"}, "distortion_model"),
    ],
)
def test_bad_camera_info_raises_clear_error(change, message):
    doc = CameraIntrinsics(640, 480, intrinsics(CameraSpec(width=640, height=480)), np.zeros(5)).to_yaml_dict()
    doc.update(change)
    with pytest.raises(PerceptionInputError, match=message):
        camera_intrinsics_from_dict(doc)


def test_camera_info_yaml_round_trip(tmp_path):
    cam = CameraIntrinsics(640, 480, intrinsics(CameraSpec(width=640, height=480)), np.zeros(5))
    path = tmp_path / "camera.yaml"
    path.write_text(yaml.safe_dump(cam.to_yaml_dict()))
    loaded = load_camera_info_yaml(path)
    np.testing.assert_allclose(loaded.K, cam.K)
    assert (loaded.width, loaded.height) == (640, 480)
    with pytest.raises(PerceptionInputError, match="480"):
        loaded.check_image(np.zeros((720, 1280), np.uint8))


# --- command line -----------------------------------------------------------------------------


def test_detect_tags_cli_on_rendered_png(table1_render, tmp_path):
    r = table1_render
    png = tmp_path / "frame.png"
    cv2.imwrite(str(png), r.rgb[..., ::-1])
    info = tmp_path / "camera.yaml"
    info.write_text(yaml.safe_dump(CameraIntrinsics(WIDTH, HEIGHT, r.K, r.dist).to_yaml_dict()))
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "detect_tags"), str(png), "--camera-info", str(info),
                          "--tag-size", str(TABLE1_TAG_M), "--mode", "accurate"],
                         capture_output=True, text=True, timeout=60, check=True)
    result = json.loads(out.stdout)
    (image,) = result["images"]
    tags = {t["id"]: t for t in image["tags"]}
    assert sorted(tags) == [1, 2, 3, 4]
    for tag_id, tag in tags.items():
        T_gt = r.T_camera_tag[tag_id]
        assert np.linalg.norm(np.array(tag["position_m"]) - T_gt[:3, 3]) < 0.005
        x, y, z, w = tag["orientation_xyzw"]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert rotation_error_deg(R, T_gt[:3, :3]) < 2.0
        assert np.array(tag["corners_px"]).shape == (4, 2)


def test_detect_tags_cli_reports_bad_image(tmp_path):
    info = tmp_path / "camera.yaml"
    info.write_text(yaml.safe_dump(CameraIntrinsics(64, 48, K_OK, np.zeros(5)).to_yaml_dict()))
    bad = tmp_path / "not_an_image.png"
    bad.write_bytes(b"garbage")
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "detect_tags"), str(bad), "--camera-info", str(info)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "cannot read image" in json.loads(out.stdout)["images"][0]["error"]


# --- fast mode: tracking from the previous frame ------------------------------------------------


def test_tracking_reuses_previous_tags_and_matches_the_full_search(table1_render, tag_free_render):
    r = table1_render
    reference = TagDetector("fast", tag_size_m=TABLE1_TAG_M, track=False).detect(r.rgb, r.K)
    tracker = TagDetector("fast", tag_size_m=TABLE1_TAG_M, full_search_every=3)
    searches = []
    for _ in range(4):
        detections = tracker.detect(r.rgb, r.K)
        searches.append(tracker.last_search)
        assert [d.id for d in detections] == [d.id for d in reference]
        for a, b in zip(detections, reference, strict=True):
            np.testing.assert_allclose(a.corners_px, b.corners_px, atol=1e-9)
    # A full search every third frame, the previous frame's crops in between.
    assert searches == ["full", "tracked", "tracked", "full"]
    # A tracked tag that disappears forces a full search in the same frame: nothing is invented.
    assert tracker.detect(tag_free_render.rgb, r.K) == [] and tracker.last_search == "full"


def test_tracking_off_in_accurate_mode(table1_render):
    det = TagDetector("accurate", tag_size_m=TABLE1_TAG_M)
    det.detect(table1_render.rgb, table1_render.K)
    det.detect(table1_render.rgb, table1_render.K)
    assert det.last_search == "full"


def test_detect_tags_cli_scales_intrinsics_for_a_resized_image(table1_render, tmp_path):
    r = table1_render
    png = tmp_path / "half.png"
    cv2.imwrite(str(png), cv2.resize(r.rgb[..., ::-1], (WIDTH * 2, HEIGHT * 2), interpolation=cv2.INTER_CUBIC))
    info = tmp_path / "camera.yaml"
    info.write_text(yaml.safe_dump(CameraIntrinsics(WIDTH, HEIGHT, r.K, r.dist).to_yaml_dict()))
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "detect_tags"), str(png), "--camera-info", str(info),
                          "--tag-size", str(TABLE1_TAG_M)], capture_output=True, text=True, timeout=60, check=True)
    (image,) = json.loads(out.stdout)["images"]
    assert image["intrinsics_scaled_by"] == 2.0
    tags = {t["id"]: t for t in image["tags"]}
    assert sorted(tags) == [1, 2, 3, 4]
    for tag_id, tag in tags.items():
        # Ground-truth corners in the 2x image (pixel centres at integers: x2 + 0.5 = 2 (x + 0.5)).
        gt = 2.0 * (project_points(r.T_camera_tag[tag_id], tag_corners_tag(TABLE1_TAG_M), r.K) + 0.5) - 0.5
        assert np.abs(np.array(tag["corners_px"]) - gt).max() < 1.0
        # The interpolated image blurs the edges: depth is the weak axis (~0.5 % here).
        assert np.linalg.norm(np.array(tag["position_m"]) - r.T_camera_tag[tag_id][:3, 3]) < 0.01
    # Another aspect ratio is refused with both sizes named.
    cv2.imwrite(str(png), np.zeros((HEIGHT, WIDTH // 2, 3), np.uint8))
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "detect_tags"), str(png), "--camera-info", str(info)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "640x720" in json.loads(out.stdout)["images"][0]["error"]
