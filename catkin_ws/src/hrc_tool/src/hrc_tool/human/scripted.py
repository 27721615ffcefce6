"""Scripted human of demo.launch (`scripted_human`): a fixed visit order of min-jerk reaches and dwells."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_common.scene import Scene
from hrc_common.validation import HUMAN_CONSTRAINT
from hrc_tool.human.motion import min_jerk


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
                    dwell = t.draw(self.rng) * self.task_time_scale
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
