"""Small, vectorised rigid-body helpers (numpy only; quaternions are x, y, z, w like ROS)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common.errors import InputError

FloatArray = NDArray[np.float64]


def quat_normalize(q: FloatArray) -> FloatArray:
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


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


def matrix_to_quat(m: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w), w >= 0, of one rotation matrix."""
    m = np.asarray(m, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    out = quat_normalize(np.array(q))
    return out if out[3] >= 0 else -out


def quat_angle(q_a: FloatArray, q_b: FloatArray) -> FloatArray:
    """Rotation angle(s) in [0, pi] between unit quaternions (broadcasts over leading axes)."""
    dot = np.abs(np.sum(np.asarray(q_a) * np.asarray(q_b), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def rotation_vector_between(q_from: FloatArray, q_to: FloatArray) -> FloatArray:
    """Rotation vector e (base frame) with exp([e]) R_from = R_to: the way to turn to q_to."""
    r_err = quat_to_matrix(q_to) @ quat_to_matrix(q_from).T
    cos_angle = np.clip((np.trace(r_err) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos_angle))
    axis_raw = np.array([r_err[2, 1] - r_err[1, 2], r_err[0, 2] - r_err[2, 0], r_err[1, 0] - r_err[0, 1]])
    if angle < 1e-9:
        return np.zeros(3)
    if np.pi - angle < 1e-6:
        # Half-turn: axis from the symmetric part (any sign is a valid shortest way).
        b = (r_err + np.eye(3)) / 2.0
        axis = b[int(np.argmax(np.diag(b)))]
        return angle * axis / np.linalg.norm(axis)
    return angle * axis_raw / (2.0 * np.sin(angle))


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
