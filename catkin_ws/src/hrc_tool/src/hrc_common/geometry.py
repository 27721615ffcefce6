"""Small, vectorised rigid-body helpers (numpy only; quaternions are x, y, z, w like ROS)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common.errors import InputError
from hrc_common.memo import LastCall

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int32]
BoolArray = NDArray[np.bool_]


def quat_normalize(q: FloatArray) -> FloatArray:
    q = np.asarray(q, dtype=float)
    out: FloatArray = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return out


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrix (…, 3, 3) of unit quaternion(s) (…, 4) in x, y, z, w order."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def matrix_to_quat(m: ArrayLike) -> FloatArray:
    """Unit quaternion (x, y, z, w), w >= 0, of one rotation matrix.

    Via the symmetric 4x4 matrix of Bar-Itzhack (2000): the eigenvector of its largest eigenvalue is the
    quaternion of the nearest rotation, so it is robust for every angle (also near 180 degrees) and for
    slightly non-orthonormal input (PnP, accumulated products). Remembers its last input and answer
    (``hrc_common.memo``: a control step converts the same EE matrix up to three times), so a repeat costs no
    second eigendecomposition and returns the same bits."""
    return _matrix_to_quat_memo(m)


def _matrix_to_quat(m: FloatArray) -> FloatArray:
    K = np.array([
        [m[0, 0] - m[1, 1] - m[2, 2], m[1, 0] + m[0, 1], m[2, 0] + m[0, 2], m[2, 1] - m[1, 2]],
        [m[1, 0] + m[0, 1], m[1, 1] - m[0, 0] - m[2, 2], m[2, 1] + m[1, 2], m[0, 2] - m[2, 0]],
        [m[2, 0] + m[0, 2], m[2, 1] + m[1, 2], m[2, 2] - m[0, 0] - m[1, 1], m[1, 0] - m[0, 1]],
        [m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1], m[0, 0] + m[1, 1] + m[2, 2]],
    ]) / 3.0
    w, v = np.linalg.eigh(K)
    q = v[:, int(np.argmax(w))]
    q = q / np.linalg.norm(q)
    out: FloatArray = -q if q[3] < 0 else q
    return out


_matrix_to_quat_memo = LastCall(_matrix_to_quat)


def yaw_of_quats(quats_xyzw: ArrayLike) -> FloatArray:
    """(N,) yaw (rotation about z, rad) of the x axis of each (N, 4) x, y, z, w quaternion."""
    q = np.atleast_2d(np.asarray(quats_xyzw, dtype=float))
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.asarray(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def rot_x(angle_rad: float) -> FloatArray:
    """Rotation matrix about x by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> FloatArray:
    """Rotation matrix about y by ``angle_rad``."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> FloatArray:
    """Rotation matrix about z by ``angle_rad`` (a yaw)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pose_matrix(xyz: ArrayLike, quat_xyzw: ArrayLike) -> FloatArray:
    """4x4 transform of a position and an (x, y, z, w) quaternion (normalised here)."""
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(quat_normalize(np.asarray(quat_xyzw, dtype=float)))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


def limit_twist(twist: ArrayLike, max_linear_mps: float, max_angular_radps: float, jointly: bool) -> FloatArray:
    """Cartesian speed limiting of a twist (vx vy vz wx wy wz; m/s, rad/s), the one definition of it.

    ``jointly``: one scale for the whole twist, so that it keeps its 6-D direction (what the arm's
    velocity driver does); otherwise the linear and the angular part are each scaled to their limit
    (the tool's policy: a rotation at its limit does not slow the translation)."""
    out = np.array(twist, dtype=float)
    if out.shape != (6,):
        raise ValueError(f"limit_twist: a twist has 6 values (vx vy vz wx wy wz), got shape {out.shape}")
    vx, vy, vz, wx, wy, wz = out.tolist()
    v_norm, w_norm = math.sqrt(vx * vx + vy * vy + vz * vz), math.sqrt(wx * wx + wy * wy + wz * wz)
    v_scale = max_linear_mps / v_norm if v_norm > max_linear_mps else 1.0
    w_scale = max_angular_radps / w_norm if w_norm > max_angular_radps else 1.0
    if jointly:
        return out * min(v_scale, w_scale)
    out[:3] *= v_scale
    out[3:] *= w_scale
    return out


def quat_angle(q_a: FloatArray, q_b: FloatArray) -> FloatArray:
    """Rotation angle(s) in [0, pi] between unit quaternions (broadcasts over leading axes)."""
    dot = np.abs(np.sum(np.asarray(q_a) * np.asarray(q_b), axis=-1))
    out: FloatArray = 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
    return out


def rotation_vector_between(q_from: FloatArray, q_to: FloatArray) -> FloatArray:
    """Rotation vector e (base frame) with exp([e]) R_from = R_to: the way to turn to q_to.

    From the error quaternion q_to * conj(q_from) in scalar arithmetic (this sits on the twist's hot
    path; it agrees with the matrix log map it replaced, tests/unit/test_geometry.py)."""
    x1, y1, z1, w1 = (float(v) for v in q_from)
    x2, y2, z2, w2 = (float(v) for v in q_to)
    n1 = math.sqrt(x1 * x1 + y1 * y1 + z1 * z1 + w1 * w1)
    n2 = math.sqrt(x2 * x2 + y2 * y2 + z2 * z2 + w2 * w2)
    w = (w2 * w1 + x2 * x1 + y2 * y1 + z2 * z1) / (n1 * n2)
    x = (-w2 * x1 + x2 * w1 - y2 * z1 + z2 * y1) / (n1 * n2)
    y = (-w2 * y1 + y2 * w1 - z2 * x1 + x2 * z1) / (n1 * n2)
    z = (-w2 * z1 + z2 * w1 - x2 * y1 + y2 * x1) / (n1 * n2)
    if w < 0.0:  # the shorter way round
        w, x, y, z = -w, -x, -y, -z
    sin_half = math.sqrt(x * x + y * y + z * z)
    if sin_half < 1e-12:
        return np.zeros(3)
    scale = 2.0 * math.atan2(sin_half, w) / sin_half
    return np.array([scale * x, scale * y, scale * z])


def quat_from_rotation_vector(e: FloatArray) -> FloatArray:
    e = np.asarray(e, dtype=float)
    angle = float(np.linalg.norm(e))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    axis = e / angle
    return np.concatenate([axis * np.sin(angle / 2.0), [np.cos(angle / 2.0)]])


def quat_multiply(q_a: FloatArray, q_b: FloatArray) -> FloatArray:
    """Hamilton product q_a * q_b (x, y, z, w)."""
    ax, ay, az, aw = q_a
    bx, by, bz, bw = q_b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Quaternion of R = Rz(yaw) Ry(pitch) Rx(roll) (REP 103 fixed-axis roll, pitch, yaw)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.array([
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ])


# Rigid transforms (4x4 homogeneous matrices T_a_b: coordinates in b -> coordinates in a) and look-at.

def check_transform(name: str, T: ArrayLike) -> FloatArray:
    """Validate a 4x4 homogeneous rigid transform (finite, orthonormal rotation, last row 0 0 0 1)."""
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise InputError(f"{name}: expected a 4x4 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: contains NaN or infinite values")
    if not np.allclose(arr[3], [0.0, 0.0, 0.0, 1.0]):
        raise InputError(f"{name}: last row must be 0 0 0 1, got {arr[3].tolist()}")
    r = arr[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise InputError(f"{name}: rotation part is not a proper rotation matrix")
    return arr


def transform_points(T_a_b: FloatArray, xyz_b: ArrayLike) -> FloatArray:
    """Points (..., 3) given in frame b, expressed in frame a (NaN stays NaN)."""
    xyz = np.asarray(xyz_b, dtype=float)
    return xyz @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def invert_transform(T_a_b: FloatArray) -> FloatArray:
    T_b_a = np.eye(4)
    T_b_a[:3, :3] = T_a_b[:3, :3].T
    T_b_a[:3, 3] = -T_a_b[:3, :3].T @ T_a_b[:3, 3]
    return T_b_a


def camera_looking_at(eye_xyz: ArrayLike, target_xyz: ArrayLike, up_xyz: ArrayLike = (0.0, 0.0, 1.0)) -> FloatArray:
    """T_base_camera of an optical frame (z forward, x right, y down) at eye_xyz looking at target_xyz."""
    eye = np.asarray(eye_xyz, dtype=float)
    z = np.asarray(target_xyz, dtype=float) - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up_xyz, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise InputError("camera_looking_at: view direction parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T
