"""AprilTag 36h11 detection and per-tag 6-DOF pose with OpenCV (ROS-free core).

Frames and conventions: see ``hrc_perception.tags`` (tag frame, corner order). Poses are
``T_camera_tag``: the tag frame in the camera optical frame (z forward, x right, y down), metres.
Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0).

Modes (measured on pybullet renders, see the package README / benchmark):
- ``accurate``: AprilTag-style corner refinement on the full-resolution image, IPPE square PnP.
- ``fast``: the same refinement with the quad search on a 2x decimated image (``aprilTagQuadDecimate=2``);
  it is several times faster, the pose is only slightly worse because the edges are still refined
  at full resolution, but the smallest tags it finds are twice as large in pixels.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from hrc_perception.errors import PerceptionInputError
from hrc_perception.tags import OPENCV_TO_TAG_CORNER_ORDER, aruco_dictionary, tag_corners_tag

MODES = ("accurate", "fast")
ENCODINGS = ("mono8", "rgb8", "bgr8", "rgba8", "bgra8")
_CHANNELS = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}
_TO_GRAY = {"rgb8": cv2.COLOR_RGB2GRAY, "bgr8": cv2.COLOR_BGR2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY}
_DIST_LENGTHS = (0, 4, 5, 8, 12, 14)
MIN_IMAGE_SIDE_PX = 16

# Corner offset (px) added to cv2.aruco's APRILTAG-refined corners to put them in OpenCV's pixel-centre
# convention; measured against projected ground truth on pybullet renders (tests pin it).
APRILTAG_REFINE_CORNER_OFFSET_PX = 0.0


@dataclass(frozen=True)
class Detection:
    """One detected tag.

    ``corners_px`` (4, 2): bottom-left, bottom-right, top-right, top-left of the official tag image
    (see ``hrc_perception.tags``), OpenCV pixel-centre convention. ``T_camera_tag`` (4, 4).
    ``reprojection_error_px``: RMS distance between the detected corners and the corners of the
    estimated pose projected back into the image.
    """

    id: int
    corners_px: np.ndarray
    T_camera_tag: np.ndarray
    reprojection_error_px: float
    tag_size_m: float


def check_camera(K: object, dist: object | None) -> tuple[np.ndarray, np.ndarray]:
    """Validated (3, 3) camera matrix and distortion vector as float64; raises PerceptionInputError."""
    try:
        K_arr = np.asarray(K, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PerceptionInputError(f"camera matrix K is not numeric: {exc}") from None
    if K_arr.size == 9:
        K_arr = K_arr.reshape(3, 3)
    if K_arr.shape != (3, 3):
        raise PerceptionInputError(f"camera matrix K must be 3x3 (9 values), got shape {K_arr.shape}")
    if not np.all(np.isfinite(K_arr)):
        raise PerceptionInputError("camera matrix K contains NaN or inf")
    fx, fy = K_arr[0, 0], K_arr[1, 1]
    if fx <= 0.0 or fy <= 0.0:
        raise PerceptionInputError(f"camera matrix K has non-positive focal length (fx={fx}, fy={fy}); "
                                   "is the CameraInfo uncalibrated (all zeros)?")
    if not np.allclose(K_arr[2], [0.0, 0.0, 1.0]) or K_arr[1, 0] != 0.0:
        raise PerceptionInputError(f"camera matrix K must have last row [0, 0, 1] and K[1,0] = 0, got {K_arr.tolist()}")
    if dist is None:
        d_arr = np.zeros(0)
    else:
        try:
            d_arr = np.asarray(dist, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise PerceptionInputError(f"distortion coefficients are not numeric: {exc}") from None
    if d_arr.size not in _DIST_LENGTHS:
        raise PerceptionInputError(f"distortion must have one of {_DIST_LENGTHS} coefficients, got {d_arr.size}")
    if not np.all(np.isfinite(d_arr)):
        raise PerceptionInputError("distortion coefficients contain NaN or inf")
    return K_arr, d_arr


def to_gray(image: object, encoding: str | None = None) -> np.ndarray:
    """Validated 8-bit grey image. ``encoding`` as in sensor_msgs/Image; None infers from the channel
    count (3 channels -> rgb8, 4 -> rgba8). Raises PerceptionInputError naming the problem."""
    if not isinstance(image, np.ndarray):
        raise PerceptionInputError(f"image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise PerceptionInputError(f"image is empty (shape {image.shape})")
    if image.dtype != np.uint8:
        raise PerceptionInputError(f"image must be 8-bit (uint8), got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim not in (2, 3):
        raise PerceptionInputError(f"image must be HxW or HxWxC, got shape {image.shape}")
    channels = 1 if image.ndim == 2 else image.shape[2]
    if encoding is None:
        encoding = {1: "mono8", 3: "rgb8", 4: "rgba8"}.get(channels)
        if encoding is None:
            raise PerceptionInputError(f"image has {channels} channels; expected 1, 3 or 4")
    if encoding not in _CHANNELS:
        raise PerceptionInputError(f"unsupported image encoding {encoding!r}; expected one of {ENCODINGS}")
    if _CHANNELS[encoding] != channels:
        raise PerceptionInputError(f"encoding {encoding} needs {_CHANNELS[encoding]} channels, image has {channels}")
    h, w = image.shape[:2]
    if min(h, w) < MIN_IMAGE_SIDE_PX:
        raise PerceptionInputError(f"image {w}x{h} is too small (min side {MIN_IMAGE_SIDE_PX} px)")
    gray = image if encoding == "mono8" else cv2.cvtColor(image, _TO_GRAY[encoding])
    return np.ascontiguousarray(gray)


def _pose_matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T


class TagDetector:
    """Detects tag36h11 tags and estimates each tag's pose in the camera optical frame.

    ``tag_size_m``: black-square edge of every tag; ``tag_sizes_m`` overrides it per id.
    ``ids``: if given, tags with other ids are dropped (they may belong to something else).
    """

    def __init__(self, mode: str = "accurate", tag_size_m: float = 0.03, tag_sizes_m: Mapping[int, float] | None = None,
                 ids: set[int] | frozenset[int] | None = None, max_reprojection_error_px: float = 3.0):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        sizes = dict(tag_sizes_m or {})
        for key, size in [("tag_size_m", tag_size_m), *((f"tag_sizes_m[{k}]", v) for k, v in sizes.items())]:
            if not (np.isfinite(size) and size > 0.0):
                raise ValueError(f"{key} must be a positive length in metres, got {size}")
        self.mode = mode
        self.tag_size_m = float(tag_size_m)
        self.tag_sizes_m = {int(k): float(v) for k, v in sizes.items()}
        self.ids = frozenset(ids) if ids is not None else None
        self.max_reprojection_error_px = float(max_reprojection_error_px)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_APRILTAG
        if mode == "fast":
            params.aprilTagQuadDecimate = 2.0
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(), params)

    def size_of(self, tag_id: int) -> float:
        return self.tag_sizes_m.get(tag_id, self.tag_size_m)

    def detect(self, image: np.ndarray, K: np.ndarray, dist: np.ndarray | None = None,
               encoding: str | None = None) -> list[Detection]:
        """Detections sorted by id. ``image`` (H, W) or (H, W, C) uint8, see ``to_gray`` for ``encoding``;
        ``K`` (3, 3) OpenCV camera matrix; ``dist`` OpenCV distortion coefficients (None = none)."""
        K_arr, d_arr = check_camera(K, dist)
        gray = to_gray(image, encoding)
        corners_cv, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        out = []
        for c, tag_id in zip(corners_cv, ids.ravel(), strict=True):
            tag_id = int(tag_id)
            if self.ids is not None and tag_id not in self.ids:
                continue
            corners = c.reshape(4, 2)[list(OPENCV_TO_TAG_CORNER_ORDER)].astype(float)
            corners += APRILTAG_REFINE_CORNER_OFFSET_PX
            det = self._pose(tag_id, corners, K_arr, d_arr)
            if det is not None:
                out.append(det)
        return sorted(out, key=lambda d: d.id)

    def _pose(self, tag_id: int, corners: np.ndarray, K: np.ndarray, dist: np.ndarray) -> Detection | None:
        size = self.size_of(tag_id)
        obj = tag_corners_tag(size)
        # IPPE_SQUARE wants the corners in the order (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2).
        ippe = [3, 2, 1, 0]
        n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj[ippe], corners[ippe], K, dist,
                                                    flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if n == 0:
            return None
        best = int(np.argmin(np.asarray(errs).ravel()))
        T = _pose_matrix(rvecs[best], tvecs[best])
        err = float(np.asarray(errs).ravel()[best])
        if not np.isfinite(err) or err > self.max_reprojection_error_px or T[2, 3] <= 0.0:
            return None
        return Detection(id=tag_id, corners_px=corners, T_camera_tag=T, reprojection_error_px=err, tag_size_m=size)


def project_points(T_camera_frame: np.ndarray, points_frame: np.ndarray, K: np.ndarray,
                   dist: np.ndarray | None = None) -> np.ndarray:
    """Project (N, 3) points given in some frame into (N, 2) pixels (OpenCV convention)."""
    rvec = cv2.Rodrigues(np.ascontiguousarray(T_camera_frame[:3, :3]))[0]
    d = np.zeros(0) if dist is None else np.asarray(dist, dtype=float)
    px, _ = cv2.projectPoints(np.asarray(points_frame, dtype=float), rvec, T_camera_frame[:3, 3].astype(float), K, d)
    return px.reshape(-1, 2)
