"""Kinematic stand-ins for the station until the pybullet simulator and the simulated
participant exist: a scripted human and a kinematic EE that integrates the twist.

Both are deterministic step functions with an explicit `now`; randomness comes from the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrc_tool.geometry import FloatArray, quat_angle, quat_from_rotation_vector, quat_multiply, quat_normalize
from hrc_tool.motion import min_jerk
from hrc_tool.scene import Scene
from hrc_tool.validation import HUMAN_CONSTRAINT


@dataclass
class ScriptedHuman:
    """Visits the WPs in `order`; before a human-constraint WP it waits for the robot's
    goal_done; it does not start on a WP while the robot is working on it (EE within
    `keep_out_m` of a WP whose robot goal is not done yet)."""

    scene: Scene
    order: list[int]
    rng: np.random.Generator
    hover_m: float = 0.05
    keep_out_m: float = 0.12
    task_time_scale: float = 1.0
    reach_s: tuple[float, float] = (0.6, 1.2)
    state: str = "start"
    position: FloatArray = field(default_factory=lambda: np.zeros(3))
    queue: list[int] = field(default_factory=list)
    current: int = -1
    _t_start: float = 0.0
    _t_end: float = 0.0
    _from: FloatArray = field(default_factory=lambda: np.zeros(3))
    _to: FloatArray = field(default_factory=lambda: np.zeros(3))

    def work_point(self, wp: int) -> FloatArray:
        return self.scene.workpieces[wp].top_m + [0.0, 0.0, self.hover_m]

    def step(self, now: float, robot_done: set[int], ee_xyz: FloatArray | None) -> list[tuple[str, int]]:
        """Advance to `now`; returns events ("start", wp), ("done", wp), ("finished", -1)."""
        events: list[tuple[str, int]] = []
        if self.state == "start":
            self.position = self.scene.human_home_m.copy()
            self.queue = list(self.order)
            self.state = "choose"
        if self.state == "choose":
            nxt = self._next(robot_done, ee_xyz)
            if nxt is None and not self.queue:
                self._reach(now, self.scene.human_home_m, -1)
            elif nxt is not None:
                self.queue.remove(nxt)
                self._reach(now, self.work_point(nxt), nxt)
        if self.state == "reach":
            tau = min(now, self._t_end) - self._t_start
            self.position = min_jerk(self._from, self._to, self._t_end - self._t_start, np.array([tau]))[0]
            if now >= self._t_end:
                if self.current < 0:
                    self.state = "finished"
                    events.append(("finished", -1))
                else:
                    t = self.scene.workpieces[self.current].human_task_time
                    dwell = max(t.min_s, float(self.rng.normal(t.mean_s, t.std_s))) * self.task_time_scale
                    self._t_start, self._t_end, self.state = now, now + dwell, "work"
                    events.append(("start", self.current))
        elif self.state == "work" and now >= self._t_end:
            events.append(("done", self.current))
            self.state = "choose"
        return events

    def _next(self, robot_done: set[int], ee_xyz: FloatArray | None) -> int | None:
        for wp in self.queue:
            w = self.scene.workpieces[wp]
            if w.constraint == HUMAN_CONSTRAINT and wp not in robot_done:
                continue
            if ee_xyz is not None and wp not in robot_done and np.linalg.norm(np.asarray(ee_xyz)[:2] - w.position_m[:2]) < self.keep_out_m:
                continue
            return wp
        return None

    def _reach(self, now: float, target: FloatArray, wp: int) -> None:
        self._from, self._to, self.current = self.position.copy(), np.asarray(target, dtype=float), wp
        self._t_start, self._t_end = now, now + float(self.rng.uniform(*self.reach_s))
        self.state = "reach"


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
        self.velocity = np.zeros(6)
        self.command = np.zeros(6)
        self.command_time = -np.inf
        self.at_goal_since: float | None = None
        self.at_goal_wp = -1

    def set_command(self, now: float, twist: FloatArray) -> None:
        self.command = np.asarray(twist, dtype=float).copy()
        self.command_time = now

    def step(self, now: float, dt: float, stop: bool) -> None:
        p = self.params
        target = self.command if (now - self.command_time <= p.watchdog_s and not stop) else np.zeros(6)
        for part, vmax, amax in ((slice(0, 3), p.max_linear_mps, p.max_linear_accel_mps2), (slice(3, 6), p.max_angular_radps, p.max_angular_accel_radps2)):
            want = target[part]
            norm = np.linalg.norm(want)
            if norm > vmax:
                want = want * (vmax / norm)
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
