"""Edge refinement, the pybullet-free synthetic image set and duplicate tag ids (ROS-free).

The synthetic images have exact ground truth (homography of the official tag image), so the
tolerances below are on the detector alone; they are about 2x the medians measured with seed 3.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from hrc_perception import edges
from hrc_perception.camera_info import CameraIntrinsics
from hrc_perception.detector import Detection, TagDetector, pose_covariance
from hrc_perception.edges import refine_corners, refine_corners_many
from hrc_perception.synth import SynthParams, camera_matrix, synth_image

REPO = Path(__file__).resolve().parents[3]
SEED = 3   # not the benchmark's seed 0


@pytest.fixture(scope="module")
def images():
    return [synth_image(SEED, k) for k in range(3)]


def test_same_seed_same_scene_at_every_resolution():
    small = synth_image(SEED, 0, SynthParams(width=640, height=360))
    large = synth_image(SEED, 0, SynthParams(width=960, height=540))
    assert [t.id for t in small.tags] == [t.id for t in large.tags] and len(small.tags) == 5
    for a, b in zip(small.tags, large.tags, strict=True):
        np.testing.assert_allclose(a.T_camera_tag, b.T_camera_tag, atol=1e-12)
        # Same field of view, pixel centres at integers: x_960 + 0.5 = 1.5 (x_640 + 0.5).
        np.testing.assert_allclose(b.corners_px, 1.5 * (a.corners_px + 0.5) - 0.5, atol=1e-9)
    assert synth_image(SEED, 0, SynthParams(width=640, height=360)).gray.tobytes() == small.gray.tobytes()  # seeded
    assert synth_image(SEED, 1, SynthParams(width=640, height=360)).gray.tobytes() != small.gray.tobytes()


def test_camera_matrix_from_field_of_view():
    K = camera_matrix(1280, 720, 90.0)      # tan(45 deg) = 1: fx = half the width
    np.testing.assert_allclose(K, [[640.0, 0.0, 639.5], [0.0, 640.0, 359.5], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("mode", ["accurate", "fast"])
def test_every_tag_found_with_sub_millimetre_centre(images, mode):
    det = TagDetector(mode, tag_size_m=0.06, track=False)
    centre, corner = [], []
    for im in images:
        dets = det.detect(im.gray, im.K)
        assert [d.id for d in dets] == [t.id for t in im.tags]
        for d, t in zip(dets, im.tags, strict=True):
            centre.append(1000.0 * np.linalg.norm(d.T_camera_tag[:3, 3] - t.T_camera_tag[:3, 3]))
            corner.append(np.abs(d.corners_px - t.corners_px).max())
    assert np.median(corner) < 0.1, corner      # px; the contour pass alone is ~1 px off
    assert np.median(centre) < 0.4, centre      # mm


def test_refinement_recovers_from_a_pixel_off_and_gives_up_on_a_blank_image(images):
    im = images[0]
    rng = np.random.default_rng(1)
    for t in im.tags:
        coarse = t.corners_px + rng.uniform(-1.0, 1.0, (4, 2))
        refined = refine_corners(im.gray, coarse)
        assert refined is not None
        assert np.abs(refined - t.corners_px).max() < 0.25
    blank = np.full_like(im.gray, 128)
    assert refine_corners(blank, im.tags[0].corners_px) is None
    assert refine_corners(im.gray, np.full((4, 2), np.nan)) is None


def test_refining_many_quads_at_once_is_each_quads_own_refinement(images):
    # One batch pads every quad's profiles to the largest quad's: the padding must not change a result,
    # and a quad that fails (blank patch, NaN) fails alone.
    im = images[1]
    gray = im.gray.copy()
    gray[:40, :40] = 128     # a blank patch: no edges to fit
    assert all(t.corners_px.min() > 40.0 for t in im.tags)
    rng = np.random.default_rng(2)
    quads = [t.corners_px + rng.uniform(-1.0, 1.0, (4, 2)) for t in im.tags]
    quads.insert(2, np.array([[5.0, 5.0], [25.0, 5.0], [25.0, 25.0], [5.0, 25.0]]) + 0.3)   # no tag there
    quads.append(np.full((4, 2), np.nan))
    many = refine_corners_many(gray, quads)
    single = [refine_corners(gray, q) for q in quads]
    assert [m is None for m in many] == [s is None for s in single]
    assert sum(m is not None for m in many) == len(im.tags) and many[-1] is None
    for m, s in zip(many, single, strict=True):
        if m is not None:
            np.testing.assert_allclose(m, s, atol=1e-3)     # px


@pytest.mark.parametrize("before", [True, False])
def test_detect_restores_the_callers_opencv_ipp_setting(images, before):
    cv2.ipp.setUseIPP(before)
    try:
        for ipp in (False, True):
            assert TagDetector("accurate", tag_size_m=0.06, opencv_ipp=ipp).detect(images[0].gray, images[0].K)
            assert cv2.ipp.useIPP() == before
    finally:
        cv2.ipp.setUseIPP(True)


def with_copy(im):
    """The image with its first tag's patch pasted a second time, 150 px to the right or left, and
    the offset; the copy is the same id with the corners moved by the offset."""
    t = im.tags[0]
    lo = np.floor(t.corners_px.min(axis=0)).astype(int) - 6
    hi = np.ceil(t.corners_px.max(axis=0)).astype(int) + 7
    patch = im.gray[lo[1]:hi[1], lo[0]:hi[0]].copy()
    dx = 150 if hi[0] + 150 < im.gray.shape[1] else -150
    others = [o for o in im.tags[1:] if np.all(np.abs(o.corners_px.mean(axis=0) - t.corners_px.mean(axis=0) - (dx, 0))
                                                < (hi - lo))]
    gray = im.gray.copy()
    gray[lo[1]:hi[1], lo[0] + dx:hi[0] + dx] = patch
    return gray, dx, others


def test_duplicate_ids_dropped_and_reported_or_all_kept(images):
    im = next(i for i in images if not with_copy(i)[2])     # an image where the copy covers no other tag
    gray, dx, _ = with_copy(im)
    first = im.tags[0]
    det = TagDetector("accurate", tag_size_m=0.06)
    dets = det.detect(gray, im.K)
    assert first.id not in [d.id for d in dets]
    assert sorted(d.id for d in dets) == [t.id for t in im.tags[1:]]
    assert det.last_duplicates == [first.id]
    every = TagDetector("accurate", tag_size_m=0.06, all_duplicates=True)
    copies = [d for d in every.detect(gray, im.K) if d.id == first.id]
    assert every.last_duplicates == [first.id] and len(copies) == 2
    # Sorted by id, then by x: the left copy first.
    left, right = (first.corners_px, first.corners_px + (dx, 0)) if dx > 0 else (first.corners_px + (dx, 0), first.corners_px)
    np.testing.assert_allclose(copies[0].corners_px, left, atol=0.2)
    np.testing.assert_allclose(copies[1].corners_px, right, atol=0.2)
    assert det.detect(im.gray, im.K) and det.last_duplicates == []    # cleared on the next image


def test_detect_tags_cli_says_which_ids_are_duplicated(images, tmp_path):
    im = next(i for i in images if not with_copy(i)[2])
    gray, _, _ = with_copy(im)
    png = tmp_path / "dup.png"
    cv2.imwrite(str(png), gray)
    info = tmp_path / "camera.yaml"
    h, w = gray.shape
    info.write_text(yaml.safe_dump(CameraIntrinsics(w, h, im.K, np.zeros(5)).to_yaml_dict()))
    cmd = [sys.executable, str(REPO / "scripts" / "detect_tags"), str(png), "--camera-info", str(info), "--tag-size", "0.06"]
    dup = im.tags[0].id
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, check=True)
    (image,) = json.loads(out.stdout)["images"]
    assert image["duplicate_ids"] == [dup] and dup not in [t["id"] for t in image["tags"]]
    assert f"seen more than once: [{dup}]" in out.stderr
    out = subprocess.run([*cmd, "--all-duplicates"], capture_output=True, text=True, timeout=60, check=True)
    result = json.loads(out.stdout)
    (image,) = result["images"]
    assert result["all_duplicates"] is True and image["duplicate_ids"] == [dup]
    assert [t["id"] for t in image["tags"]].count(dup) == 2


def test_pose_covariance_hand_computed():
    T = np.eye(4)
    T[2, 3] = 1.0                                  # 1 m in front, f = 1000 px, 50 mm tag
    K = np.array([[1000.0, 0.0, 639.5], [0.0, 1000.0, 359.5], [0.0, 0.0, 1.0]])
    det = Detection(id=3, corners_px=np.zeros((4, 2)), T_camera_tag=T, reprojection_error_px=0.02, tag_size_m=0.05)
    # sigma = max(0.1, 0.02) px: lateral 1 * 0.1 / 2000 = 5e-5 m, depth 0.1 / 50 = 2e-3 m, rotation 0.2 / 50 = 4e-3 rad.
    np.testing.assert_allclose(np.diag(pose_covariance(det, K)), [2.5e-9, 2.5e-9, 4e-6, 1.6e-5, 1.6e-5, 1.6e-5])
    T[2, 3] = 2.0                                  # twice as far, 0.3 px reprojection error
    det = Detection(id=3, corners_px=np.zeros((4, 2)), T_camera_tag=T, reprojection_error_px=0.3, tag_size_m=0.05)
    np.testing.assert_allclose(np.sqrt(np.diag(pose_covariance(det, K)))[[0, 2, 3]], [3e-4, 0.024, 0.024])


def _area_sampled_square(corners_px: np.ndarray, size: int = 120, ss: int = 32) -> np.ndarray:
    """A dark quad on white as a sensor without blur sees it: drawn ss x finer (fillPoly, 4 fractional bits),
    then each pixel the mean of its ss x ss samples. fillPoly's filled boundary makes the quad ~1/(2 ss) px larger."""
    big = np.full((size * ss, size * ss), 255, np.uint8)
    pts = np.round(((corners_px + 0.5) * ss - 0.5) * 16).astype(np.int32)
    cv2.fillPoly(big, [pts], 0, lineType=cv2.LINE_8, shift=4)
    return cv2.resize(big, (size, size), interpolation=cv2.INTER_AREA)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_an_edge_sharper_than_a_pixel_is_fitted_without_pixel_locking(seed, monkeypatch):
    # A square 64 px a side turned by 0.5 deg: along each edge the edge's phase in the pixel grid hardly
    # changes, so a bias that depends on the phase (squared-derivative weights on a one-pixel transition)
    # does not average out along the edge.
    rng = np.random.default_rng(seed)
    a = np.radians(0.5)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    truth = np.array([[-32.0, 32.0], [32.0, 32.0], [32.0, -32.0], [-32.0, -32.0]]) @ R.T + 59.6 + rng.uniform(0, 1, 2)
    gray = _area_sampled_square(truth)
    coarse = truth + rng.uniform(-0.7, 0.7, (4, 2))
    refined = refine_corners(gray, coarse)
    assert refined is not None
    assert np.abs(refined - truth).max() < 0.05     # px
    monkeypatch.setattr(edges, "SHARP_RISE_FRACTION", 2.0)     # never judged sharp: squared weights only
    squared = refine_corners(gray, coarse)
    assert squared is not None and np.abs(squared - truth).max() > 0.1



def test_a_sharp_real_photo_edge_keeps_the_squared_weights(monkeypatch):
    # A tag of a real photo (tests/data/tag_crops, its reference corners as the coarse quad) with edges as steep
    # as a render's (the steepest 2 px hold >= 97 % of the rise) but sensor noise and JPEG ringing near the
    # peak: the edge fit keeps the squared-derivative weights there; the rise alone would have picked the linear.
    crops = REPO / "tests" / "data" / "tag_crops"
    tag = next(t for t in json.loads((crops / "expected.json").read_text())["tags"]
               if t["image"] == "34139872896_tag02.png")
    gray = cv2.imread(str(crops / tag["image"]), cv2.IMREAD_GRAYSCALE)
    coarse = np.array(tag["corners_px"])
    chosen = refine_corners(gray, coarse)
    monkeypatch.setattr(edges, "SHARP_RISE_FRACTION", 2.0)     # squared weights only
    squared = refine_corners(gray, coarse)
    monkeypatch.setattr(edges, "SHARP_RISE_FRACTION", 0.97)
    monkeypatch.setattr(edges, "SHARP_MAX_DIP", np.inf)        # judged by the rise alone
    by_rise = refine_corners(gray, coarse)
    assert chosen is not None and squared is not None and by_rise is not None
    np.testing.assert_allclose(chosen, squared, atol=1e-9)
    assert np.abs(by_rise - squared).max() > 0.01     # px
