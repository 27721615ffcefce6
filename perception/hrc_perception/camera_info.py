"""Camera intrinsics from ROS ``camera_calibration`` YAML files (the format ``camera_info_manager`` reads).

Keys used: ``image_width``, ``image_height``, ``camera_matrix`` and ``distortion_coefficients`` (each a
``{rows, cols, data}`` mapping); ``distortion_model`` if present must be ``plumb_bob`` or
``rational_polynomial`` (both are OpenCV's model). Other keys (``camera_name``, rectification and
projection matrices) are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray
from hrc_perception.detector import check_camera
from hrc_perception.errors import PerceptionInputError

OPENCV_DISTORTION_MODELS = ("plumb_bob", "rational_polynomial")


@dataclass(frozen=True)
class CameraIntrinsics:
    """``K`` (3, 3) OpenCV camera matrix, ``dist`` OpenCV distortion coefficients, image size in pixels."""

    width: int
    height: int
    K: FloatArray
    dist: FloatArray

    def check_image(self, image: NDArray[Any]) -> None:
        """Raise PerceptionInputError if ``image`` does not have this camera's size."""
        h, w = image.shape[:2]
        if (w, h) != (self.width, self.height):
            raise PerceptionInputError(f"image is {w}x{h} but the camera info is for {self.width}x{self.height}")

    def to_yaml_dict(self, camera_name: str = "camera") -> dict[str, Any]:
        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": camera_name,
            "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in self.K.ravel()]},
            "distortion_model": "plumb_bob",
            "distortion_coefficients": {"rows": 1, "cols": int(self.dist.size),
                                        "data": [float(v) for v in self.dist.ravel()]},
        }


def _matrix(doc: dict[Any, Any], key: str, source: str) -> FloatArray:
    entry = doc.get(key)
    if not isinstance(entry, dict) or "data" not in entry:
        raise PerceptionInputError(f"{source}: '{key}' missing or not a {{rows, cols, data}} mapping")
    try:
        data = np.asarray(entry["data"], dtype=float).ravel()
    except (TypeError, ValueError):
        raise PerceptionInputError(f"{source}: '{key}.data' is not a list of numbers") from None
    rows, cols = entry.get("rows"), entry.get("cols")
    if isinstance(rows, int) and isinstance(cols, int) and rows * cols != data.size:
        raise PerceptionInputError(f"{source}: '{key}' says {rows}x{cols} but has {data.size} values")
    return data


def camera_from_info(K: object, D: object, distortion_model: str) -> tuple[FloatArray, FloatArray]:
    """Validated (K, dist) of a sensor_msgs/CameraInfo's ``K``, ``D`` and ``distortion_model``. ``D`` is
    OpenCV's coefficient vector for ``plumb_bob`` and ``rational_polynomial``; another model's ``D``
    (e.g. ``equidistant``, the fisheye model) means something else, so it is refused unless every
    coefficient is zero (an empty model with zero ``D``: no distortion). Raises PerceptionInputError."""
    try:
        coeffs = np.asarray(D if D is not None else [], dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise PerceptionInputError(f"distortion coefficients are not numeric: {exc}") from None
    if distortion_model not in OPENCV_DISTORTION_MODELS and np.any(coeffs != 0.0):
        raise PerceptionInputError(f"distortion_model {distortion_model!r} with non-zero D is not supported; "
                                   f"expected one of {OPENCV_DISTORTION_MODELS}")
    return check_camera(K, coeffs if coeffs.size else None)


def camera_intrinsics_from_dict(doc: object, source: str = "camera info") -> CameraIntrinsics:
    if not isinstance(doc, dict):
        raise PerceptionInputError(f"{source}: expected a YAML mapping, got {type(doc).__name__}")
    size = []
    for key in ("image_width", "image_height"):
        v = doc.get(key)
        if not isinstance(v, int) or isinstance(v, bool) or v <= 0:
            raise PerceptionInputError(f"{source}: '{key}' must be a positive integer, got {v!r}")
        size.append(v)
    model = doc.get("distortion_model", "plumb_bob")
    if model not in OPENCV_DISTORTION_MODELS:
        raise PerceptionInputError(f"{source}: distortion_model {model!r} not supported; "
                                   f"expected one of {OPENCV_DISTORTION_MODELS}")
    K_data = _matrix(doc, "camera_matrix", source)
    dist = _matrix(doc, "distortion_coefficients", source) if "distortion_coefficients" in doc else np.zeros(0)
    try:
        K, dist = check_camera(K_data, dist)
    except PerceptionInputError as exc:
        raise PerceptionInputError(f"{source}: {exc}") from None
    return CameraIntrinsics(width=size[0], height=size[1], K=K, dist=dist)


def load_camera_info_yaml(path: Path | str) -> CameraIntrinsics:
    """Read a ROS camera_calibration YAML file; raises PerceptionInputError naming what is wrong."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise PerceptionInputError(f"cannot read camera info {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise PerceptionInputError(f"camera info {path} is not valid YAML: {exc}") from None
    return camera_intrinsics_from_dict(doc, str(path))


def load_camera_info_url(url: str, width: int, height: int) -> CameraIntrinsics:
    """A ``camera_info_url`` (``file://`` URL or plain path, as camera_info_manager takes) for a camera of
    ``width`` x ``height`` pixels; raises PerceptionInputError for another URL scheme, an unusable file or
    another image size."""
    if "://" in url and not url.startswith("file://"):
        raise PerceptionInputError(f"camera_info_url {url!r}: only file:// URLs and paths are supported")
    info = load_camera_info_yaml(url[len("file://"):] if url.startswith("file://") else url)
    if (info.width, info.height) != (int(width), int(height)):
        raise PerceptionInputError(f"camera_info_url {url!r} is for {info.width}x{info.height} images, the camera "
                                   f"has {int(width)}x{int(height)}")
    return info


CAMERA_INFO_WAIT_S = 5.0   # wall time images may arrive before the first valid CameraInfo without a warning, s


class CameraInfoWait:
    """Images that arrive before the first valid CameraInfo. A camera driver starts both topics at once,
    and its first images may come before its first CameraInfo (or the node subscribed to the images
    first): waiting for it is normal. Only when none has come ``wait_s`` of wall time after the first
    such image is it a problem for the user (driver not publishing it, a wrong remapping)."""

    def __init__(self, wait_s: float = CAMERA_INFO_WAIT_S) -> None:
        self.wait_s = float(wait_s)
        self.first_image_s: float | None = None

    def overdue(self, wall_s: float) -> bool:
        """An image arrived at wall time ``wall_s`` and there is still no CameraInfo: True once that has
        lasted ``wait_s`` since the first such image (time to warn), False while waiting is normal."""
        if self.first_image_s is None:
            self.first_image_s = wall_s
        return wall_s - self.first_image_s >= self.wait_s
