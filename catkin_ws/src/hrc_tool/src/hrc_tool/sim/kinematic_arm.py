"""Kinematic EE of demo.launch (`kinematic_robot`): integrates the twist, no arm model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_common.geometry import FloatArray, limit_twist, quat_angle, quat_from_rotation_vector, quat_multiply, quat_normalize


@dataclass(frozen=True)
class KinematicArmParams:
    max_linear_mps: float = 0.2
    max_angular_radps: float = 1.07
    max_linear_accel_mps2: float = 0.64
    max_angular_accel_radps2: float = 2.75
    watchdog_s: float = 0.1           # no twist for this long -> hold still (like the JACO2 driver)
    goal_tolerance_m: float = 0.01
    goal_tolerance_rad: float = 0.0873  # 5 deg
    photo_hold_s: float = 1.0         # "take WP photo": hold still this long at the goal pose


class KinematicArm:
    """EE pose integrator: x <- x + v dt, R <- exp([w] dt) R, with speed/acceleration limits."""

    def __init__(self, params: KinematicArmParams, xyz: FloatArray, quat: FloatArray):
        self.params = params
        self.xyz = np.asarray(xyz, dtype=float).copy()
        self.quat = quat_normalize(quat)
        self.velocity: FloatArray = np.zeros(6)
        self.command: FloatArray = np.zeros(6)
        self.command_time = -np.inf
        self.at_goal_since: float | None = None
        self.at_goal_wp = -1

    def set_command(self, now: float, twist: FloatArray) -> None:
        self.command = np.asarray(twist, dtype=float).copy()
        self.command_time = now

    def step(self, now: float, dt: float, stop: bool) -> None:
        p = self.params
        target = self.command if (now - self.command_time <= p.watchdog_s and not stop) else np.zeros(6)
        target = limit_twist(target, p.max_linear_mps, p.max_angular_radps, jointly=False)
        for part, amax in ((slice(0, 3), p.max_linear_accel_mps2), (slice(3, 6), p.max_angular_accel_radps2)):
            want = target[part]
            change = want - self.velocity[part]
            step = np.linalg.norm(change)
            if step > amax * dt:
                change *= amax * dt / step
            self.velocity[part] += change
        self.xyz = self.xyz + self.velocity[:3] * dt
        self.quat = quat_normalize(quat_multiply(quat_from_rotation_vector(self.velocity[3:] * dt), self.quat))

    def check_goal(self, now: float, possible: tuple[int, ...], goal_poses: list[tuple[FloatArray, FloatArray]]) -> int:
        """WP index whose photo is complete at `now` (held within tolerance long enough), else -1."""
        p = self.params
        wp_here = -1
        for j in possible:
            xyz, quat = goal_poses[j]
            if len(xyz) == 0:
                continue
            ok = (np.linalg.norm(xyz - self.xyz, axis=1) < p.goal_tolerance_m) & (quat_angle(quat, self.quat[None, :]) < p.goal_tolerance_rad)
            if np.any(ok):
                wp_here = j
                break
        if wp_here != self.at_goal_wp:
            self.at_goal_wp, self.at_goal_since = wp_here, (now if wp_here >= 0 else None)
            return -1
        if wp_here >= 0 and self.at_goal_since is not None and now - self.at_goal_since >= p.photo_hold_s:
            self.at_goal_wp, self.at_goal_since = -1, None
            return wp_here
        return -1
