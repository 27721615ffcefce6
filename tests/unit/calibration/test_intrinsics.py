"""Intrinsics from board views: synthetic views with known K and distortion, bad input, the camera_info file
(read back by hrc_perception, as the perception node and sim_camera read it)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hrc_calibration.intrinsics import IntrinsicsError, calibrate, save_camera_info
from hrc_calibration.target import TagBoard
from hrc_perception.camera_info import load_camera_info_url, load_camera_info_yaml
from hrc_perception.errors import PerceptionInputError

K_TRUE = np.array([[900.0, 0.0, 645.0], [0.0, 905.0, 355.0], [0.0, 0.0, 1.0]])
DIST_TRUE = np.array([-0.12, 0.05, 0.001, -0.0005, 0.0])
BOARD = TagBoard(ids=tuple(range(100, 124)), rows=4, cols=6, tag_size_m=0.06, gap_m=0.015)


def synthetic_views(rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    obj = np.vstack([BOARD.corners_board(i) for i in BOARD.ids])
    views = []
    while len(views) < n:
        rvec = np.array([np.pi, 0.0, 0.0]) + rng.uniform(-0.6, 0.6, 3)
        tvec = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-0.15, 0.15), rng.uniform(0.7, 1.2)])
        img, _ = cv2.projectPoints(obj, rvec, tvec, K_TRUE, DIST_TRUE)
        img = img.reshape(-1, 2)
        if np.all(img > 0) and np.all(img[:, 0] < 1280) and np.all(img[:, 1] < 720):
            views.append((obj, img))
    return views


def test_known_intrinsics_are_recovered_without_noise():
    result = calibrate(synthetic_views(np.random.default_rng(0), 12), (1280, 720))
    np.testing.assert_allclose(result.K, K_TRUE, atol=1e-3)
    np.testing.assert_allclose(result.dist, DIST_TRUE, atol=1e-5)
    assert result.rms_px < 1e-3 and result.views == 12


def test_noise_shows_in_the_rms_and_stays_bounded():
    rng = np.random.default_rng(1)
    views = [(o, i + rng.normal(0.0, 0.2, i.shape)) for o, i in synthetic_views(rng, 20)]
    result = calibrate(views, (1280, 720))
    assert result.rms_px == pytest.approx(0.2 * np.sqrt(2.0), abs=0.03)   # RMS point distance of 0.2 px per axis
    assert np.max(np.abs(result.fx_fy_cx_cy - [900.0, 905.0, 645.0, 355.0])) < 2.0


def test_camera_info_file_is_read_back_by_perception(tmp_path):
    result = calibrate(synthetic_views(np.random.default_rng(2), 8), (1280, 720))
    path = save_camera_info(result, tmp_path / "cam.yaml", "world_camera", comment="test")
    info = load_camera_info_yaml(path)
    assert (info.width, info.height) == (1280, 720)
    np.testing.assert_allclose(info.K, result.K, atol=1e-12)
    np.testing.assert_allclose(info.dist, result.dist, atol=1e-12)
    assert path.read_text().startswith("# test\n")


def test_too_few_views():
    views = synthetic_views(np.random.default_rng(3), 2)
    with pytest.raises(IntrinsicsError, match=r"only 2 views.*show the board at more poses"):
        calibrate(views, (1280, 720))


def test_views_with_few_points_do_not_count():
    views = synthetic_views(np.random.default_rng(4), 4)
    views[1] = (views[1][0][:4], views[1][1][:4])
    views[2] = (views[2][0][:7], views[2][1][:7])
    with pytest.raises(IntrinsicsError, match=r"only 2 views with at least 8 board points"):
        calibrate(views, (1280, 720))


def test_nan_and_shape_errors_name_the_view():
    views = synthetic_views(np.random.default_rng(5), 4)
    bad = views[2][1].copy()
    bad[3, 0] = np.nan
    with pytest.raises(IntrinsicsError, match=r"view 2: contains NaN"):
        calibrate([*views[:2], (views[2][0], bad), views[3]], (1280, 720))
    with pytest.raises(IntrinsicsError, match=r"view 0: expected \(n, 3\) object points and \(n, 2\) image points"):
        calibrate([(views[0][0], views[0][1][:-1]), *views[1:]], (1280, 720))
    with pytest.raises(IntrinsicsError, match=r"image size must be positive"):
        calibrate(views, (0, 720))


def test_camera_info_url_for_the_camera_nodes(tmp_path):
    """What sim_camera's ~camera_info_url loads: a file:// URL or a path, of this camera's image size."""
    result = calibrate(synthetic_views(np.random.default_rng(6), 6), (1280, 720))
    path = save_camera_info(result, tmp_path / "cam.yaml")
    for url in (f"file://{path}", str(path)):
        np.testing.assert_allclose(load_camera_info_url(url, 1280, 720).K, result.K, atol=1e-12)
    with pytest.raises(PerceptionInputError, match=r"is for 1280x720 images, the camera has 640x480"):
        load_camera_info_url(str(path), 640, 480)
    with pytest.raises(PerceptionInputError, match=r"only file:// URLs and paths"):
        load_camera_info_url("package://hrc_tool/cam.yaml", 1280, 720)
    with pytest.raises(PerceptionInputError, match=r"cannot read camera info"):
        load_camera_info_url(str(tmp_path / "missing.yaml"), 1280, 720)
