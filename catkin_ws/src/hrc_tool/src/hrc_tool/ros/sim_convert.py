"""Messages of the simulated station <-> numpy. No rospy: message classes only, so tests use it directly.

Images are converted by hand (cv_bridge from Debian is built against numpy 1 and fails in the venv,
FACTS.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Quaternion, Transform, TransformStamped, Vector3
from numpy.typing import ArrayLike, NDArray
from sensor_msgs.msg import CameraInfo, Image

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, matrix_to_quat

_CHANNELS = {"rgb8": 3, "bgr8": 3, "mono8": 1}


def image_msg(rgb: ArrayLike, frame_id: str, stamp: Any = None) -> Image:
    """sensor_msgs/Image (rgb8) from an (H, W, 3) uint8 array."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got {rgb.shape}")
    msg = Image(height=rgb.shape[0], width=rgb.shape[1], encoding="rgb8", is_bigendian=0, step=rgb.shape[1] * 3)
    msg.data = rgb.tobytes()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def image_array(msg: Image) -> NDArray[np.uint8]:
    """(H, W, C) uint8 array of an rgb8/bgr8/mono8 Image (rows may be padded: ``step``)."""
    channels = _CHANNELS.get(msg.encoding)
    if channels is None:
        raise InputError(f"image: unsupported encoding {msg.encoding!r} (expected one of {sorted(_CHANNELS)})")
    if msg.step < msg.width * channels or len(msg.data) < msg.step * msg.height:
        raise InputError(f"image: {len(msg.data)} bytes do not hold {msg.height} rows of step {msg.step}")
    rows = np.frombuffer(bytes(msg.data), dtype=np.uint8, count=msg.step * msg.height).reshape(msg.height, msg.step)
    return rows[:, : msg.width * channels].reshape(msg.height, msg.width, channels).copy()


def camera_info_msg(K: FloatArray, width: int, height: int, frame_id: str, stamp: Any = None,
                    dist: FloatArray | None = None) -> CameraInfo:
    """Pinhole CameraInfo (plumb_bob, R = I, P = [K | 0]); zero distortion unless ``dist`` is given."""
    msg = CameraInfo(width=int(width), height=int(height), distortion_model="plumb_bob")
    msg.D = [0.0] * 5 if dist is None else [float(v) for v in np.asarray(dist, dtype=float).ravel()]
    msg.K = [float(v) for v in np.asarray(K, dtype=float).ravel()]
    msg.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    P = np.zeros((3, 4))
    P[:, :3] = K
    msg.P = [float(v) for v in P.ravel()]
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def camera_matrix(msg: CameraInfo) -> FloatArray:
    return np.asarray(msg.K, dtype=float).reshape(3, 3)


def transform_stamped(T_parent_child: FloatArray, parent: str, child: str, stamp: Any = None) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id = parent
    msg.child_frame_id = child
    if stamp is not None:
        msg.header.stamp = stamp
    q = matrix_to_quat(T_parent_child[:3, :3])
    msg.transform = Transform(translation=Vector3(*map(float, T_parent_child[:3, 3])), rotation=Quaternion(*map(float, q)))
    return msg
