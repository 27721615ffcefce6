"""Camera intrinsics from views of a planar board (``cv2.calibrateCamera``) and the ROS camera_info YAML.

A view is (object points (n, 3) in the board frame, image points (n, 2) in OpenCV pixels), e.g. from
``hrc_calibration.target.TagBoard.points`` on the detected tag corners. The output file is the
``camera_calibration`` package's layout (image_width, image_height, camera_name, camera_matrix,
distortion_model, distortion_coefficients, rectification_matrix, projection_matrix), which the ROS
``camera_info_manager`` and ``hrc_perception.camera_info.load_camera_info_yaml`` read.

Model: plumb_bob (k1, k2, p1, p2, k3), k3 fixed at 0 unless ``fix_k3=False`` (a small board at 1 m
does not pin k3 down; a free k3 mostly absorbs noise).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import ArrayLike

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray

MIN_VIEWS = 3
MIN_POINTS_PER_VIEW = 8


class IntrinsicsError(InputError):
    """Views that cannot give intrinsics; the message says what to do."""


@dataclass(frozen=True)
class IntrinsicsResult:
    width: int
    height: int
    K: FloatArray                 # (3, 3)
    dist: FloatArray              # (5,) plumb_bob
    rms_px: float                 # reprojection RMS over every point of every view
    per_view_rms_px: FloatArray   # (views,)
    views: int

    @property
    def fx_fy_cx_cy(self) -> FloatArray:
        return np.array([self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]])

    def to_camera_info_dict(self, camera_name: str = "camera") -> dict[str, Any]:
        P = np.zeros((3, 4))
        P[:, :3] = self.K
        return {
            "image_width": int(self.width),
            "image_height": int(self.height),
            "camera_name": camera_name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in self.K.ravel()]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": 5, "data": [float(v) for v in self.dist.ravel()]},
            "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
            "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in P.ravel()]},
        }


def calibrate(views: Sequence[tuple[ArrayLike, ArrayLike]], image_size: tuple[int, int],
              fix_k3: bool = True) -> IntrinsicsResult:
    """Intrinsics from board views; ``image_size`` is (width, height) in pixels. Views with fewer than
    ``MIN_POINTS_PER_VIEW`` points are dropped. Raises IntrinsicsError on bad input."""
    width, height = (int(v) for v in image_size)
    if width <= 0 or height <= 0:
        raise IntrinsicsError(f"image size must be positive, got {width}x{height}")
    obj, img = [], []
    for i, (o, m) in enumerate(views):
        o_arr, m_arr = np.asarray(o, dtype=float), np.asarray(m, dtype=float)
        if o_arr.ndim != 2 or o_arr.shape[1] != 3 or m_arr.shape != (o_arr.shape[0], 2):
            raise IntrinsicsError(f"view {i}: expected (n, 3) object points and (n, 2) image points, "
                                  f"got {o_arr.shape} and {m_arr.shape}")
        if not (np.all(np.isfinite(o_arr)) and np.all(np.isfinite(m_arr))):
            raise IntrinsicsError(f"view {i}: contains NaN or infinite values; drop or retake that view")
        if o_arr.shape[0] >= MIN_POINTS_PER_VIEW:
            obj.append(o_arr.astype(np.float32))
            img.append(m_arr.astype(np.float32).reshape(-1, 1, 2))
    if len(obj) < MIN_VIEWS:
        raise IntrinsicsError(f"only {len(obj)} views with at least {MIN_POINTS_PER_VIEW} board points, need "
                              f"{MIN_VIEWS} or more (20+ recommended): show the board at more poses, tilted, "
                              "over the whole image")
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(obj, img, (width, height), np.eye(3), np.zeros(5), flags=flags)
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
        raise IntrinsicsError("calibration diverged: add views with the board tilted (not all fronto-parallel)")
    per_view = []
    for o, m, r, t in zip(obj, img, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(o, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((proj - m) ** 2, axis=2)))))
    return IntrinsicsResult(width, height, np.asarray(K, dtype=float), np.asarray(dist, dtype=float).ravel()[:5],
                            float(rms), np.array(per_view), len(obj))


def save_camera_info(result: IntrinsicsResult, path: str | Path, camera_name: str = "camera",
                     comment: str = "") -> Path:
    path = Path(path)
    header = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(header + yaml.safe_dump(result.to_camera_info_dict(camera_name), sort_keys=False))
    tmp.replace(path)
    return path
