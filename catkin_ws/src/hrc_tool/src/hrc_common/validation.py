"""Input validation shared by every execution path (live nodes, lockstep runner, bag replay).

Each function takes plain Python/numpy data, returns it as a clean float/int array, or raises
InputError with a message that names the input and the fault.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, IntArray


class Constraint(IntEnum):
    """Task precedence constraint codes of /workpieces/constraints, the seed authors' codes (docs/design.md §3)."""

    ROBOT = 1   # the robot's task on this WP waits for the human's (Algorithm I may free it)
    HUMAN = 2   # the human's task waits for the robot's
    FREE = 3    # no precedence


ROBOT_CONSTRAINT = Constraint.ROBOT
HUMAN_CONSTRAINT = Constraint.HUMAN
FREE_CONSTRAINT = Constraint.FREE
CONSTRAINT_CODES = tuple(int(c) for c in Constraint)
DEFAULT_PROBABILITY_THRESHOLD = 0.9   # P^T of the paper, shared by robot_goal and robot_stop

QUATERNION_NORM_TOLERANCE = 1e-2


def finite_array(name: str, values: ArrayLike, shape: tuple[int, ...] | None = None) -> FloatArray:
    arr = np.asarray(values, dtype=float)
    if shape is not None and arr.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name}: contains NaN or infinite values")
    return arr


def position(name: str, xyz: ArrayLike) -> FloatArray:
    return finite_array(name, xyz, (3,))


def poses(name: str, xyz: FloatArray, quat: FloatArray, allow_empty: bool = False) -> tuple[FloatArray, FloatArray]:
    """Validate an (n, 3) position and (n, 4) quaternion array pair; returns normalised quaternions."""
    xyz, quat = np.asarray(xyz, dtype=float), np.asarray(quat, dtype=float)
    # A wrong size is the caller's bad input (InputError, logged, robot held), not a crash (found by fuzzing).
    if xyz.size % 3 or quat.size % 4:
        raise InputError(f"{name}: {xyz.size} position values and {quat.size} orientation values (3 and 4 per pose)")
    xyz, quat = xyz.reshape(-1, 3), quat.reshape(-1, 4)
    if xyz.shape[0] != quat.shape[0]:
        raise InputError(f"{name}: {xyz.shape[0]} positions but {quat.shape[0]} orientations")
    if xyz.shape[0] == 0 and not allow_empty:
        raise InputError(f"{name}: empty pose array")
    finite_array(f"{name} positions", xyz)
    finite_array(f"{name} orientations", quat)
    norms = np.linalg.norm(quat, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > QUATERNION_NORM_TOLERANCE)
    if bad.size:
        raise InputError(
            f"{name}: quaternion {int(bad[0])} has norm {norms[bad[0]]:.4f} (must be 1 within {QUATERNION_NORM_TOLERANCE})"
        )
    return xyz, quat / norms[:, None]


def pose(name: str, xyz: ArrayLike, quat: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """One pose: (3,) position and (4,) quaternion, finite, the quaternion of norm 1 within the tolerance;
    returns the position and the normalised quaternion. The errors of ``poses`` for one pose, in scalar
    arithmetic (it sits on the twist's hot path)."""
    p, q = np.asarray(xyz, dtype=float).reshape(-1), np.asarray(quat, dtype=float).reshape(-1)
    if p.size != 3 or q.size != 4:
        raise InputError(f"{name}: {p.size} position values and {q.size} orientation values (3 and 4 per pose)")
    x, y, z = float(p[0]), float(p[1]), float(p[2])
    qx, qy, qz, qw = float(q[0]), float(q[1]), float(q[2]), float(q[3])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InputError(f"{name} positions: contains NaN or infinite values")
    if not (math.isfinite(qx) and math.isfinite(qy) and math.isfinite(qz) and math.isfinite(qw)):
        raise InputError(f"{name} orientations: contains NaN or infinite values")
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InputError(f"{name}: quaternion 0 has norm {norm:.4f} (must be 1 within {QUATERNION_NORM_TOLERANCE})")
    return np.array([x, y, z]), np.array([qx / norm, qy / norm, qz / norm, qw / norm])


def constraints(codes: ArrayLike, n_wp: int | None = None) -> IntArray:
    arr = np.asarray(codes)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError("constraints: expected a non-empty 1-D array of codes")
    if n_wp is not None and arr.size != n_wp:
        raise InputError(f"constraints: {arr.size} codes for {n_wp} workpieces")
    if not np.all(np.isin(arr, CONSTRAINT_CODES)):
        bad = [int(c) for c in arr if c not in CONSTRAINT_CODES]
        raise InputError(f"constraints: unknown code(s) {bad}; valid are 1 robot, 2 human, 3 free")
    return arr.astype(np.int32)


def min_task_times(times_s: ArrayLike, n_wp: int | None = None) -> FloatArray:
    arr = finite_array("min_task_time", times_s)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError("min_task_time: expected a non-empty 1-D array")
    if n_wp is not None and arr.size != n_wp:
        raise InputError(f"min_task_time: {arr.size} values for {n_wp} workpieces")
    if np.any(arr < 0):
        raise InputError("min_task_time: negative time")
    return arr


def probabilities(p: ArrayLike, n_wp: int | None = None) -> FloatArray:
    # Checked several times per hand sample: the sum is finite exactly when every value is (short of a sum
    # of finite values that overflows, which fails the sum check below), so one reduction serves both.
    arr = np.asarray(p, dtype=float)
    total = float(arr.sum())
    if not math.isfinite(total):
        finite_array("goal probabilities", arr)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError("goal probabilities: expected a non-empty 1-D array")
    if n_wp is not None and arr.size != n_wp:
        raise InputError(f"goal probabilities: {arr.size} values for {n_wp} workpieces")
    if float(arr.min()) < 0 or abs(total - 1.0) > 1e-3:
        raise InputError(f"goal probabilities: must be >= 0 and sum to 1 (sum {total:.4f})")
    return arr


def wp_index(name: str, index: int, n_wp: int) -> int:
    if not 0 <= int(index) < n_wp:
        raise InputError(f"{name}: index {index} out of range 0..{n_wp - 1}")
    return int(index)


def probability_threshold(value: object) -> float:
    """P^T as a float in (0, 1); the one check used by robot_goal and robot_stop."""
    try:
        p = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InputError(f"probability_threshold: expected a number in (0, 1), got {value!r}") from exc
    if not (np.isfinite(p) and 0.0 < p < 1.0):
        raise InputError(f"probability_threshold must be in (0, 1), got {value!r}")
    return p
