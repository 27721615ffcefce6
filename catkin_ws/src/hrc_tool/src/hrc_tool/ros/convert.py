"""Messages <-> plain arrays. No rospy here: only message classes, so tests can use it directly.

Validation is delegated to hrc_common.validation, shared with the lockstep and replay paths.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion, Twist
from numpy.typing import NDArray
from std_msgs.msg import Float32MultiArray, Float64MultiArray, Int32MultiArray

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_tool.human.skeleton import joints_in_base
from hrc_tool.ros.node_utils import BASE_FRAME_DEFAULT


def pose_to_arrays(name: str, msg: Pose) -> tuple[FloatArray, FloatArray]:
    p, q = msg.position, msg.orientation
    xyz, quat = validation.poses(name, np.array([[p.x, p.y, p.z]]), np.array([[q.x, q.y, q.z, q.w]]))
    return xyz[0], quat[0]


def point_of(msg: Pose) -> FloatArray:
    return validation.position("hand position", [msg.position.x, msg.position.y, msg.position.z])


def pose_array_to_arrays(name: str, msg: PoseArray, allow_empty: bool = False) -> tuple[FloatArray, FloatArray]:
    xyz = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses]).reshape(-1, 3)
    quat = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in msg.poses]).reshape(-1, 4)
    return validation.poses(name, xyz, quat, allow_empty=allow_empty)


def pose_arrays_to_list(msg: Any) -> list[tuple[FloatArray, FloatArray]]:  # hrc_tool/PoseArrays
    if len(msg.arrays) == 0:
        raise InputError("robot goal poses: no PoseArray in the message")
    return [pose_array_to_arrays(f"robot goal poses[{j}]", arr, allow_empty=True) for j, arr in enumerate(msg.arrays)]


def int_array(msg: Int32MultiArray) -> NDArray[np.int64]:
    return np.asarray(msg.data, dtype=np.int64)


def float_array(msg: Float32MultiArray | Float64MultiArray) -> FloatArray:
    return np.asarray(msg.data, dtype=float)


def make_pose(xyz: FloatArray, quat: FloatArray) -> Pose:
    return Pose(position=Point(*map(float, xyz)), orientation=Quaternion(*map(float, quat)))


def make_pose_array(xyz: FloatArray, quat: FloatArray, frame_id: str = BASE_FRAME_DEFAULT) -> PoseArray:
    msg = PoseArray()
    msg.header.frame_id = frame_id
    msg.poses = [make_pose(p, q) for p, q in zip(xyz, quat, strict=True)]
    return msg


def make_twist(twist: FloatArray) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = map(float, twist[:3])
    msg.angular.x, msg.angular.y, msg.angular.z = map(float, twist[3:])
    return msg


def twist_from_float_array(msg: Float64MultiArray) -> FloatArray:
    return validation.finite_array("twist", list(msg.data), (6,))


def hand_position(name: str, msg: Pose) -> FloatArray:
    """The hand position of a Pose; its orientation is validated unless it is all zero ("unknown", what a
    tracker without hand orientation sends)."""
    q = msg.orientation
    if (q.x, q.y, q.z, q.w) != (0.0, 0.0, 0.0, 0.0):
        pose_to_arrays(name, msg)
    return point_of(msg)


def skeleton_joints(msg: Any, *, base_frame: str, tracker_frame: str | None = None,
                    T_base_tracker: FloatArray | None = None) -> FloatArray:  # hrc_tool/Skeleton
    """(15, 3) robot_base joints of a Skeleton message in JOINT_NAMES order, NaN where missing or not tracked:
    hrc_tool.human.skeleton.joints_in_base (its rules, InputError for a malformed message) on the message's
    fields. ``tracking_state`` (uint8[]) arrives as bytes from the wire and as a list when built in Python."""
    xyz = np.array([[p.x, p.y, p.z] for p in msg.positions], dtype=float).reshape(-1, 3)
    raw = msg.tracking_state
    states = np.frombuffer(bytes(raw), dtype=np.uint8).astype(np.int64) if isinstance(raw, (bytes, bytearray)) \
        else np.asarray(list(raw), dtype=np.int64)
    return joints_in_base(msg.header.frame_id, list(msg.joint_names), xyz, states, base_frame=base_frame,
                          tracker_frame=tracker_frame, T_base_tracker=T_base_tracker)
