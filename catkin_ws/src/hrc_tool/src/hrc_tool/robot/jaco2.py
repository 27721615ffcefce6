"""Kinova JACO2 6-DOF curved-wrist arm (j2n6s300): DH kinematics, resolved-rate control, IK, URDF.

Built from the classic DH table of the j2n6s300 (FACTS.md, "Kinova JACO2 6-DOF"):
``T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with ``theta_i = sign_i * q_i + offset_i``
(only joint 1 has sign -1).

Frames (all right-handed, metres):

- ``robot_base`` = DH frame 0: REP 103, z up along joint 1, origin on the base's mounting face.
- DH frame i (i = 1..6) is fixed to link i; ``fk_all`` returns frames 0..6.
- ``ee_link`` = DH frame 6: origin at the tool point between the fingertips; +z is the approach axis
  (pointing away from the wrist).
- ``camera_link``: optical frame (x right, y down, z forward) coincident with ``ee_link``: the EE
  camera looks along the approach axis.

Joint vectors ``q`` (shape (6,)) are actuator angles in rad in the Kinova driver's convention (e.g. the
"candle" pose, arm straight up, is q2 = q3 = pi). Twists (shape (6,)) are ``(v_x, v_y, v_z, w_x, w_y,
w_z)`` of the EE origin, expressed in ``robot_base``, in m/s and rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import limit_twist, matrix_to_quat, rotation_vector_between

FloatArray = NDArray[np.float64]

_D1, _D2, _D3, _D4, _D5, _D6, _E2 = 0.2755, 0.41, 0.2073, 0.0741, 0.0741, 0.160, 0.0098
_AA = math.radians(30.0)
_K = math.sin(_AA) / math.sin(2.0 * _AA)


@dataclass(frozen=True)
class DhRow:
    """One classic DH row; the joint angle enters as ``theta = sign * q + offset_rad``."""

    a_m: float
    d_m: float
    alpha_rad: float
    sign: float
    offset_rad: float


_J2N6S300_DH: tuple[DhRow, ...] = (
    DhRow(0.0, _D1, math.pi / 2, -1.0, 0.0),
    DhRow(_D2, 0.0, math.pi, 1.0, -math.pi / 2),
    DhRow(0.0, -_E2, math.pi / 2, 1.0, math.pi / 2),
    DhRow(0.0, -(_D3 + _K * _D4), math.pi / 3, 1.0, 0.0),
    DhRow(0.0, -_K * (_D4 + _D5), math.pi / 3, 1.0, -math.pi),
    DhRow(0.0, -(_K * _D5 + _D6), math.pi, 1.0, math.pi / 2),
)

_INF = math.inf


@dataclass(frozen=True)
class Jaco2Params:
    """Kinematic model and limits of the arm (FACTS.md). Continuous joints have infinite position limits.

    Cartesian limits are the largest values the real controller accepts (settable 0.04-0.2 m/s and
    0.16-1.07 rad/s); accelerations are the controller's approximate values.
    """

    dh: tuple[DhRow, ...] = _J2N6S300_DH
    joint_lower_rad: tuple[float, ...] = (-_INF, math.radians(47.0), math.radians(19.0), -_INF, -_INF, -_INF)
    joint_upper_rad: tuple[float, ...] = (_INF, math.radians(313.0), math.radians(341.0), _INF, _INF, _INF)
    joint_speed_limit_radps: tuple[float, ...] = tuple(math.radians(v) for v in (36.0, 36.0, 36.0, 48.0, 48.0, 48.0))
    linear_speed_limit_mps: float = 0.2
    angular_speed_limit_radps: float = 1.07
    linear_accel_limit_mps2: float = 0.64
    angular_accel_limit_radps2: float = 2.75
    joint_names: tuple[str, ...] = tuple(f"jaco2_joint_{i}" for i in range(1, 7))

    @property
    def lower(self) -> FloatArray:
        """Lower joint position limits, rad, shape (6,); -inf for continuous joints."""
        return np.array(self.joint_lower_rad)

    @property
    def upper(self) -> FloatArray:
        """Upper joint position limits, rad, shape (6,); +inf for continuous joints."""
        return np.array(self.joint_upper_rad)

    @property
    def continuous(self) -> NDArray[np.bool_]:
        """True for joints without position limits, shape (6,)."""
        return ~np.isfinite(self.lower)

    @property
    def speed_limit(self) -> FloatArray:
        """Joint speed limits, rad/s, shape (6,)."""
        return np.array(self.joint_speed_limit_radps)


JACO2 = Jaco2Params()


def dh_transform(a_m: float, d_m: float, alpha_rad: float, theta_rad: float) -> FloatArray:
    """Homogeneous 4x4 transform Rz(theta) Tz(d) Tx(a) Rx(alpha) (frame i-1 -> frame i)."""
    ct, st = math.cos(theta_rad), math.sin(theta_rad)
    ca, sa = math.cos(alpha_rad), math.sin(alpha_rad)
    return np.array([
        [ct, -st * ca, st * sa, a_m * ct],
        [st, ct * ca, -ct * sa, a_m * st],
        [0.0, sa, ca, d_m],
        [0.0, 0.0, 0.0, 1.0],
    ])


def _as_q(q: FloatArray) -> FloatArray:
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"joint vector must have shape (6,), got {q.shape}")
    return q


def fk_all(q: FloatArray, arm: Jaco2Params = JACO2) -> FloatArray:
    """Poses of DH frames 0..6 in ``robot_base``, shape (7, 4, 4); frame 0 is the identity, 6 is ee_link."""
    q = _as_q(q)
    frames = np.empty((7, 4, 4))
    frames[0] = np.eye(4)
    for i, row in enumerate(arm.dh):
        theta = row.sign * q[i] + row.offset_rad
        frames[i + 1] = frames[i] @ dh_transform(row.a_m, row.d_m, row.alpha_rad, theta)
    return frames


def fk(q: FloatArray, arm: Jaco2Params = JACO2) -> FloatArray:
    """``T_base_ee``: pose of ee_link in robot_base, 4x4 homogeneous (metres)."""
    T_base_ee: FloatArray = fk_all(q, arm)[6]
    return T_base_ee


def jacobian(q: FloatArray, arm: Jaco2Params = JACO2) -> FloatArray:
    """Geometric Jacobian, shape (6, 6): twist of ee_link (v then w, robot_base, about the EE origin) = J @ qdot.

    Column i: joint i turns about sign_i * z_{i-1} through the origin of DH frame i-1.
    """
    return _jacobian_from_frames(fk_all(q, arm), arm)


def _jacobian_from_frames(frames: FloatArray, arm: Jaco2Params) -> FloatArray:
    signs = np.array([row.sign for row in arm.dh])
    axes = signs[:, None] * frames[:6, :3, 2]
    jac = np.empty((6, 6))
    jac[:3] = np.cross(axes, frames[6, :3, 3] - frames[:6, :3, 3]).T
    jac[3:] = axes.T
    return jac


def within_limits(q: FloatArray, arm: Jaco2Params = JACO2, tol_rad: float = 1e-9) -> bool:
    """True if the limited joints (2, 3) are inside their position limits (rad)."""
    q = _as_q(q)
    return bool(np.all(q >= arm.lower - tol_rad) and np.all(q <= arm.upper + tol_rad))


def clip_twist(twist: FloatArray, arm: Jaco2Params = JACO2) -> FloatArray:
    """Scale the whole twist (m/s, rad/s) so that |v| and |w| respect the Cartesian limits; keeps its direction."""
    return limit_twist(twist, arm.linear_speed_limit_mps, arm.angular_speed_limit_radps, jointly=True)


def dls_velocity(q: FloatArray, twist: FloatArray, damping: float, arm: Jaco2Params = JACO2,
                 jac: FloatArray | None = None) -> FloatArray:
    """Unclipped damped-least-squares joint velocity J^T (J J^T + damping^2 I)^-1 twist, rad/s, shape (6,).

    ``jac`` (6, 6): the Jacobian at ``q`` if the caller has one (e.g. pybullet's); else ``jacobian(q)``.
    """
    jac = jacobian(q, arm) if jac is None else np.asarray(jac, dtype=float)
    twist = np.asarray(twist, dtype=float)
    return jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(6), twist)


@dataclass(frozen=True)
class DlsStep:
    """Result of one resolved-rate step.

    q_next: joint vector after ``dt`` (rad, shape (6,)); qdot_radps: commanded joint velocity (rad/s);
    scale: factor in [0, 1] applied to the DLS solution (1 = no limit was active).
    """

    q_next: FloatArray
    qdot_radps: FloatArray
    scale: float


def dls_step(
    q: FloatArray, twist: FloatArray, dt: float, damping: float = 0.02, arm: Jaco2Params = JACO2,
    jac: FloatArray | None = None,
) -> DlsStep:
    """One damped-least-squares resolved-rate step towards the EE ``twist`` (m/s, rad/s, robot_base).

    The DLS joint velocity is scaled as a whole (direction preserved) so that every joint respects its
    speed limit and no limited joint crosses its position limit within ``dt`` (s). A joint at its limit
    stops only motions that push further into it. ``damping`` (dimensionless, mixes m and rad) trades
    tracking accuracy for bounded velocities near singularities. ``jac``: see ``dls_velocity``.
    """
    q = _as_q(q)
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    qdot = dls_velocity(q, twist, damping, arm, jac)
    scale = 1.0
    speed = np.abs(qdot)
    over = speed > arm.speed_limit
    if np.any(over):
        scale = float(np.min(arm.speed_limit[over] / speed[over]))
    # Position limits: shrink the step so that a limited joint stops exactly on its limit.
    step = scale * qdot * dt
    lower, upper = arm.lower, arm.upper
    for i in np.flatnonzero(~arm.continuous):
        if step[i] > 0.0 and q[i] + step[i] > upper[i]:
            scale *= max(0.0, upper[i] - q[i]) / step[i]
        elif step[i] < 0.0 and q[i] + step[i] < lower[i]:
            scale *= max(0.0, q[i] - lower[i]) / -step[i]
        step = scale * qdot * dt
    qdot_out = scale * qdot
    return DlsStep(q_next=q + qdot_out * dt, qdot_radps=qdot_out, scale=scale)


def pose_error(T_base_target: FloatArray, T_base_current: FloatArray) -> FloatArray:
    """6-vector (position error m, rotation vector rad), both in robot_base, that turns current into target."""
    e_p = T_base_target[:3, 3] - T_base_current[:3, 3]
    e_r = rotation_vector_between(matrix_to_quat(T_base_current[:3, :3]), matrix_to_quat(T_base_target[:3, :3]))
    return np.concatenate([e_p, e_r])


def _ik_from(
    T_base_target: FloatArray, q0: FloatArray, arm: Jaco2Params, max_iter: int, damping: float,
    pos_tol_m: float, rot_tol_rad: float,
) -> tuple[FloatArray, bool]:
    q = np.clip(q0.copy(), arm.lower, arm.upper)
    for _ in range(max_iter):
        frames = fk_all(q, arm)
        err = pose_error(T_base_target, frames[6])
        if np.linalg.norm(err[:3]) < pos_tol_m and np.linalg.norm(err[3:]) < rot_tol_rad:
            return q, True
        jac = _jacobian_from_frames(frames, arm)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(6), err)
        norm = float(np.linalg.norm(dq))
        if norm > 0.5:  # rad; keeps the linearisation valid far from the solution
            dq *= 0.5 / norm
        q = np.clip(q + dq, arm.lower, arm.upper)
    return q, False


def ik(
    T_base_target: FloatArray,
    q_seed: FloatArray,
    arm: Jaco2Params = JACO2,
    *,
    max_iter: int = 200,
    damping: float = 0.02,
    pos_tol_m: float = 1e-4,
    rot_tol_rad: float = 1e-3,
    restarts: int = 0,
    seed: int = 0,
) -> tuple[FloatArray, bool]:
    """Numeric IK by DLS iterations: joint vector (rad) whose ``fk`` reaches ``T_base_target`` (4x4, robot_base).

    Starts from ``q_seed``; if that fails, tries ``restarts`` random seeds (deterministic for ``seed``).
    Returns ``(q, success)``; success means position error < ``pos_tol_m``, rotation error < ``rot_tol_rad``
    and joints 2-3 within limits. On failure q is the last iterate of the first attempt.
    """
    T_base_target = np.asarray(T_base_target, dtype=float)
    q_first, ok = _ik_from(T_base_target, _as_q(q_seed), arm, max_iter, damping, pos_tol_m, rot_tol_rad)
    if ok:
        return q_first, True
    rng = np.random.default_rng(seed)
    lo = np.where(arm.continuous, -math.pi, arm.lower)
    hi = np.where(arm.continuous, math.pi, arm.upper)
    for _ in range(restarts):
        q, ok = _ik_from(T_base_target, rng.uniform(lo, hi), arm, max_iter, damping, pos_tol_m, rot_tol_rad)
        if ok:
            return q, True
    return q_first, False


# ---------------------------------------------------------------------------------------------------
# URDF generation
# ---------------------------------------------------------------------------------------------------
