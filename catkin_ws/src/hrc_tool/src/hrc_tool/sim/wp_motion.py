"""WPs moved during a session, as a person moves them (ROS-free; robot_sim's ``sim/move_workpiece``).

A move takes one WP from its pose at the command's arrival to a commanded pose at rest, along the
straight line between the two centres, turning about z by the shortest yaw difference, in
``duration_s`` of sim time with minimum-jerk timing (the WP starts and comes to rest smoothly, as a
hand moves it: Flash & Hogan). ``lift_m`` > 0 lifts it on the way by ``lift_m * sin(pi * s)`` (s the
path fraction): lifted and put down again. The WP's pose is exactly the target from
``start_s + duration_s`` on ("at rest").

Validation (``WorkpieceMover.start``; an ``InputError`` says why, nothing moves): the WP name must be
the scene's; the pose finite with a unit quaternion; the target must lie on the table the way the WP
lies now (upright within ``max_tilt_rad``, its centre half its height above the table top within
``z_tolerance_m``) with its whole footprint on the table top; ``duration_s`` > 0 and at most
``max_duration_s``; 0 <= ``lift_m`` <= ``max_lift_m``; the WP must not be moving already.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, matrix_to_quat, pose_matrix, quat_from_rpy, quat_to_matrix
from hrc_common.scene import Scene
from hrc_tool.human.motion import min_jerk_fraction


@dataclass(frozen=True)
class MoveLimits:
    z_tolerance_m: float = 0.002      # target centre height vs lying on the table top, m
    max_tilt_rad: float = 0.0175      # target's z axis from vertical (1 deg), rad
    max_duration_s: float = 30.0      # longest move, s
    max_lift_m: float = 0.3           # highest lift, m


@dataclass(frozen=True)
class WorkpieceMove:
    """One move of WP ``wp`` (scene index): yaw-only rotation, centres in robot_base."""

    wp: int
    start_s: float
    duration_s: float
    from_xyz: FloatArray
    to_xyz: FloatArray
    from_yaw_rad: float
    to_yaw_rad: float
    lift_m: float

    @property
    def rest_s(self) -> float:
        """Sim time at which the WP is at rest at the target."""
        return self.start_s + self.duration_s

    def pose_at(self, t_s: float) -> FloatArray:
        """T_base_wp (4, 4) at sim time ``t_s`` (the start pose before ``start_s``, the target after the rest)."""
        tau = min(1.0, max(0.0, (t_s - self.start_s) / self.duration_s))
        s = float(min_jerk_fraction(tau))
        xyz = self.from_xyz + s * (self.to_xyz - self.from_xyz)
        xyz[2] += self.lift_m * math.sin(math.pi * s)
        d_yaw = math.remainder(self.to_yaw_rad - self.from_yaw_rad, 2.0 * math.pi)
        return pose_matrix(xyz, quat_from_rpy(0.0, 0.0, self.from_yaw_rad + s * d_yaw))


def _yaw(R: FloatArray) -> float:
    return math.atan2(float(R[1, 0]), float(R[0, 0]))


class WorkpieceMover:
    """The current pose of every WP of ``scene`` and the moves under way. ``poses(now)`` advances them."""

    def __init__(self, scene: Scene, limits: MoveLimits | None = None):
        self.scene = scene
        self.limits = MoveLimits() if limits is None else limits
        self.names = [w.name for w in scene.workpieces]
        self._T = [pose_matrix(w.position_m, w.quaternion) for w in scene.workpieces]
        self._moves: dict[int, WorkpieceMove] = {}

    def moving(self, now: float) -> list[int]:
        """WPs whose move has not reached rest at ``now``."""
        return sorted(i for i, m in self._moves.items() if now < m.rest_s)

    def _check_target(self, i: int, xyz: FloatArray, R: FloatArray) -> None:
        wp, s, lim = self.scene.workpieces[i], self.scene, self.limits
        tilt = math.acos(min(1.0, max(-1.0, float(R[2, 2]))))
        if tilt > lim.max_tilt_rad:
            raise InputError(f"{wp.name}: target pose tilted {math.degrees(tilt):.1f} deg from upright "
                             f"(at most {math.degrees(lim.max_tilt_rad):.1f}): a WP comes to rest lying on the table")
        z_rest = s.table_top_z_m + float(wp.size_m[2]) / 2.0
        if abs(float(xyz[2]) - z_rest) > lim.z_tolerance_m:
            raise InputError(f"{wp.name}: target centre at z = {float(xyz[2]):.4f} m, lying on the table it is at "
                             f"{z_rest:.4f} m (tolerance {lim.z_tolerance_m} m)")
        half = np.array([[sx, sy] for sx in (-1, 1) for sy in (-1, 1)]) * np.asarray(wp.size_m[:2]) / 2.0
        corners = half @ R[:2, :2].T + xyz[:2]
        lo = np.asarray(s.table_center_xy_m) - np.asarray(s.table_size_m[:2]) / 2.0
        hi = np.asarray(s.table_center_xy_m) + np.asarray(s.table_size_m[:2]) / 2.0
        if np.any(corners < lo) or np.any(corners > hi):
            raise InputError(f"{wp.name}: target at {np.round(xyz[:2], 3).tolist()} m puts the WP (partly) off the "
                             f"table (x {lo[0]:.3f}..{hi[0]:.3f}, y {lo[1]:.3f}..{hi[1]:.3f} m)")

    def start(self, now: float, name: str, xyz: object, quat_xyzw: object, duration_s: float,
              lift_m: float = 0.0) -> WorkpieceMove:
        """Start moving WP ``name`` at sim time ``now`` to (xyz, quat_xyzw) (robot_base); raises InputError."""
        if name not in self.names:
            raise InputError(f"unknown WP {name!r} (the scene's are {self.names})")
        i = self.names.index(name)
        p = np.asarray(xyz, dtype=float).reshape(-1)
        q = np.asarray(quat_xyzw, dtype=float).reshape(-1)
        if p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise InputError(f"{name}: target pose must be 3 + 4 finite numbers, got {p.tolist()} {q.tolist()}")
        if abs(float(np.linalg.norm(q)) - 1.0) > 1e-3:
            raise InputError(f"{name}: target quaternion {q.tolist()} is not a unit quaternion")
        lim = self.limits
        if not (math.isfinite(duration_s) and 0.0 < duration_s <= lim.max_duration_s):
            raise InputError(f"{name}: duration_s must be in (0, {lim.max_duration_s}] s, got {duration_s!r}")
        if not (math.isfinite(lift_m) and 0.0 <= lift_m <= lim.max_lift_m):
            raise InputError(f"{name}: lift_m must be in [0, {lim.max_lift_m}] m, got {lift_m!r}")
        if i in self.moving(now):
            raise InputError(f"{name} is still moving (at rest at t = {self._moves[i].rest_s:.2f} s): one move at a time")
        R = quat_to_matrix(q / np.linalg.norm(q))
        self._check_target(i, p, R)
        T_now = self.pose(i, now)
        move = WorkpieceMove(i, float(now), float(duration_s), T_now[:3, 3].copy(), p.copy(), _yaw(T_now[:3, :3]),
                             _yaw(R), float(lift_m))
        self._T[i] = T_now
        self._moves[i] = move
        return move

    def pose(self, i: int, now: float) -> FloatArray:
        """T_base_wp (4, 4) of WP ``i`` at ``now``."""
        m = self._moves.get(i)
        return m.pose_at(now) if m is not None else self._T[i].copy()

    def poses(self, now: float) -> tuple[FloatArray, FloatArray]:
        """Centres (N, 3) and quaternions xyzw (N, 4) of every WP at ``now``, scene order."""
        Ts = [self.pose(i, now) for i in range(len(self._T))]
        return np.array([T[:3, 3] for T in Ts]), np.array([matrix_to_quat(T[:3, :3]) for T in Ts])
