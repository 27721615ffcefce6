"""sensor_msgs/Image (duck-typed: ``height``, ``width``, ``encoding``, ``step``, ``data``) -> numpy,
without cv_bridge (Debian's cv_bridge does not load with pip's numpy 2, see FACTS.md) and without rospy.

Supported encodings: mono8, rgb8, bgr8, rgba8, bgra8 (8 bits per channel; rows may be padded:
``step`` >= width * channels). Anything else raises PerceptionInputError naming the problem.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_perception.detector import ENCODINGS
from hrc_perception.errors import PerceptionInputError

_CHANNELS = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "8UC1": 1, "8UC3": 3, "8UC4": 4}
_ALIASES = {"8UC1": "mono8", "8UC3": "bgr8", "8UC4": "bgra8"}
MAX_SIDE_PX = 16384


def image_to_array(msg: Any) -> tuple[NDArray[np.uint8], str]:
    """((H, W) or (H, W, C) uint8 array, encoding) of an Image message; the array is a copy."""
    try:
        height, width, step = int(msg.height), int(msg.width), int(msg.step)
        encoding = str(msg.encoding)
        data = msg.data
    except (AttributeError, TypeError, ValueError) as exc:
        raise PerceptionInputError(f"not an Image message: {exc}") from None
    if encoding not in _CHANNELS:
        raise PerceptionInputError(f"unsupported image encoding {encoding!r}; expected one of {ENCODINGS}")
    if not (0 < height <= MAX_SIDE_PX and 0 < width <= MAX_SIDE_PX):
        raise PerceptionInputError(f"image size {width}x{height} is empty or implausible")
    channels = _CHANNELS[encoding]
    row = width * channels
    if step < row:
        raise PerceptionInputError(f"image step {step} < width * channels = {row} for {encoding}")
    buf = np.frombuffer(bytes(data) if not isinstance(data, bytes | bytearray | memoryview) else data, dtype=np.uint8)
    if buf.size < step * (height - 1) + row:
        raise PerceptionInputError(f"image data has {buf.size} bytes, {width}x{height} {encoding} with step {step} "
                                   f"needs {step * height}")
    if buf.size < step * height:
        buf = np.concatenate([buf, np.zeros(step * height - buf.size, np.uint8)])
    rows = buf[: step * height].reshape(height, step)[:, :row]
    array = rows.reshape(height, width, channels) if channels > 1 else rows.reshape(height, width)
    return np.ascontiguousarray(array), _ALIASES.get(encoding, encoding)


def array_to_image_fields(array: NDArray[Any], encoding: str) -> dict[str, Any]:
    """Fields of a sensor_msgs/Image for a uint8 (H, W) / (H, W, C) array (no padding)."""
    if array.dtype != np.uint8 or array.ndim not in (2, 3):
        raise PerceptionInputError(f"expected an (H, W[, C]) uint8 array, got {array.dtype} {array.shape}")
    channels = 1 if array.ndim == 2 else array.shape[2]
    if _CHANNELS.get(encoding) != channels:
        raise PerceptionInputError(f"encoding {encoding!r} does not fit {channels} channels")
    h, w = array.shape[:2]
    return {"height": h, "width": w, "encoding": encoding, "is_bigendian": 0, "step": w * channels,
            "data": np.ascontiguousarray(array).tobytes()}


def shrink(image: NDArray[np.uint8], K: NDArray[np.float64], P: NDArray[np.float64] | None,
           scale: float) -> tuple[NDArray[np.uint8], NDArray[np.float64], NDArray[np.float64] | None]:
    """``image`` scaled down by ``scale`` (in (0, 1]; area interpolation) and the intrinsics ``K`` (3x3) and
    projection ``P`` (3x4, or None) of the smaller image. Pixel centres sit at integer coordinates, so a full-size
    u maps to (u + 0.5) s - 0.5: cx' = (cx + 0.5) s - 0.5, not cx s (0.375 px off at s = 0.25)."""
    if not 0.0 < scale <= 1.0:
        raise ValueError(f"scale must be in (0, 1], got {scale}")
    h, w = image.shape[:2]
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    small: NDArray[np.uint8] = np.ascontiguousarray(cv2.resize(image, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    sx, sy = size[0] / w, size[1] / h
    S = np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]])
    K_small: NDArray[np.float64] = S @ np.asarray(K, dtype=np.float64)
    P_small: NDArray[np.float64] | None = None if P is None else S @ np.asarray(P, dtype=np.float64)
    return small, K_small, P_small
