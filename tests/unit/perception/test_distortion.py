"""Lens distortion (plumb_bob) honoured by the detector and the planar WP prior (ROS-free).

Synthetic images (exact ground truth) are distorted with known plumb_bob coefficients: every pixel of the
distorted image samples the ideal image where its undistorted position falls (cv2.undistortPoints), and the
true corners are the tag corners projected with the same coefficients. With D the poses match the truth;
with D ignored they do not (the test would catch a path that drops D).
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hrc_perception.camera_info import camera_from_info
from hrc_perception.detector import TagDetector, project_points
from hrc_perception.errors import PerceptionInputError
from hrc_perception.synth import SynthParams, synth_image
from hrc_perception.tags import tag_corners_tag
from hrc_perception.workpieces import planar_tag_pose

# A webcam-like barrel distortion: at the image corners (normalised radius ~0.8) points move ~35 px inwards.
D = np.array([-0.12, 0.05, 0.001, -0.001, 0.0])
PARAMS = SynthParams(width=960, height=540, blur_sigma_px=(0.4, 0.6), noise_sigma=(1.0, 2.0))


def distorted(gray: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    h, w = gray.shape
    xs, ys = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pix = np.column_stack([xs.ravel(), ys.ravel()]).reshape(-1, 1, 2)
    und = cv2.undistortPoints(pix, K, dist, P=K).reshape(h, w, 2).astype(np.float32)
    return cv2.remap(gray, und[..., 0], und[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


@pytest.fixture(scope="module")
def images():
    out = []
    for k in range(2):
        im = synth_image(7, k, PARAMS)
        out.append((distorted(im.gray, im.K, D), im))
    return out


def test_distorted_corners_are_where_the_model_puts_them(images):
    # The ground truth itself: D moves corners by pixels (else the test below proves nothing), and the
    # distorted image's corners are the projected tag corners with D (checked through the detector
    # without its pose: corners only).
    det = TagDetector("accurate", tag_size_m=PARAMS.tag_size_m)
    shifts, errs = [], []
    for img, im in images:
        found = {d.id: d for d in det.detect(img, im.K, D)}
        assert sorted(found) == sorted(t.id for t in im.tags)
        for t in im.tags:
            true_px = project_points(t.T_camera_tag, tag_corners_tag(t.tag_size_m), im.K, D)
            shifts.append(np.abs(true_px - t.corners_px).max())
            errs.append(np.abs(found[t.id].corners_px - true_px).max())
    assert max(shifts) > 5.0, shifts           # px: distortion is not negligible here
    assert np.median(errs) < 0.25, errs        # px (0.12 measured): the edge fit on slightly curved edges


def test_detector_pose_with_and_without_distortion(images):
    det = TagDetector("accurate", tag_size_m=PARAMS.tag_size_m)
    with_d, without_d = [], []
    for img, im in images:
        gt = {t.id: t.T_camera_tag for t in im.tags}
        for dist, out in ((D, with_d), (None, without_d)):
            for d in det.detect(img, im.K, dist):
                out.append(1000.0 * np.linalg.norm(d.T_camera_tag[:3, 3] - gt[d.id][:3, 3]))
    assert len(with_d) == sum(len(im.tags) for _, im in images)
    # ~1.1 mm measured (0.3 mm on the same images undistorted): the edge fit takes the slightly curved
    # edges for straight lines, ~0.1 px of corner error (see test above).
    assert np.median(with_d) < 2.5, with_d                      # mm
    assert np.median(without_d) > 3.0 * np.median(with_d), (with_d, without_d)


def test_planar_prior_undistorts_the_corner_rays(images):
    # Base frame = the tag's own frame, so the tag lies in the plane z = 0 and its true pose is identity.
    det = TagDetector("accurate", tag_size_m=PARAMS.tag_size_m)
    with_d, without_d = [], []
    for img, im in images:
        gt = {t.id: t.T_camera_tag for t in im.tags}
        for d in det.detect(img, im.K, D):
            T_base_camera = np.linalg.inv(gt[d.id])
            for dist, out in ((D, with_d), (np.zeros(0), without_d)):
                T, _ = planar_tag_pose(d.corners_px, PARAMS.tag_size_m, 0.0, im.K, dist, T_base_camera)
                assert T is not None
                out.append(1000.0 * np.linalg.norm(T[:3, 3]))
    assert np.median(with_d) < 0.15, with_d                     # mm (0.06 measured; 1.8 with D ignored)
    assert np.median(without_d) > 3.0 * np.median(with_d), (with_d, without_d)


def test_camera_info_distortion_model():
    K = [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
    _, dist = camera_from_info(K, list(D), "plumb_bob")
    np.testing.assert_array_equal(dist, D)
    assert camera_from_info(K, [], "")[1].size == 0                       # uncalibrated-but-ideal: no D
    assert camera_from_info(K, [0.0] * 4, "equidistant")[1].size == 4     # zero D of any model: no distortion
    with pytest.raises(PerceptionInputError, match="equidistant"):
        camera_from_info(K, [0.1, 0.0, 0.0, 0.0], "equidistant")
    with pytest.raises(PerceptionInputError, match="not numeric"):
        camera_from_info(K, ["a"], "plumb_bob")
