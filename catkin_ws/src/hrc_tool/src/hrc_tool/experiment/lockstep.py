"""Lockstep runs of the participant without ROS: a simple robot that photographs the WPs in order
honouring the constraints, and the recorder of participant sessions."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrc_common import validation
from hrc_common.geometry import FloatArray
from hrc_tool.human.participant import ParticipantStep, SimulatedParticipant, run_until_done
from hrc_tool.human.participant_params import (
    TASK_COMPLETED,
    ParticipantPopulation,
    ParticipantScene,
)
from hrc_tool.human.population import make_participant
from hrc_tool.human.skeleton import (
    TRACKER_RATE_HZ,
)


@dataclass
class LockstepRobot:
    """Photographs every WP once, in `order`, at `speed_mps` along straight lines, holding `photo_s` above each.

    Honours the TPCs like Algorithm 2: it waits before a robot-constraint WP until the human's task on
    it is complete, and does not go to the WP the human is reaching for or working on. Call it as the
    `robot` of `run_until_done`: robot(now, previous_step) -> (goal_done WPs, EE position).
    """

    wp_xyz: FloatArray
    constraints: Sequence[int]
    order: Sequence[int] = ()
    home_xyz: FloatArray = dataclasses.field(default_factory=lambda: np.array([0.30, 0.0, 0.35]))
    standoff_m: float = 0.19     # EE height above the WP centre while taking the photo
    speed_mps: float = 0.15
    photo_s: float = 1.0

    def __post_init__(self) -> None:
        self.wp_xyz = np.asarray(self.wp_xyz, dtype=float)
        self.order = list(self.order) or list(range(len(self.wp_xyz)))
        self.ee = np.asarray(self.home_xyz, dtype=float).copy()
        self.human_done: set[int] = set()
        self.done: list[tuple[int, float]] = []
        self._target: int | None = None
        self._hold_until: float | None = None
        self._last: float | None = None

    def __call__(self, now: float, previous: ParticipantStep | None) -> tuple[list[int], FloatArray]:
        dt = 0.0 if self._last is None else now - self._last
        self._last = now
        human_wp = -1
        if previous is not None:
            self.human_done.update(e.wp for e in previous.events if e.kind == TASK_COMPLETED)
            human_wp = previous.target_wp
        reported: list[int] = []
        if self._target is None:
            self._target = self._next(human_wp)
        if self._target is None:
            self._move(self.home_xyz, dt)
            return reported, self.ee.copy()
        goal = self.wp_xyz[self._target] + [0.0, 0.0, self.standoff_m]
        if self._hold_until is None:
            if self._target == human_wp:  # the human went there first: give way
                self._target = None
                return reported, self.ee.copy()
            if self._move(goal, dt):
                self._hold_until = now + self.photo_s
        elif now >= self._hold_until:
            reported.append(self._target)
            self.done.append((self._target, now))
            self._target, self._hold_until = None, None
        return reported, self.ee.copy()

    def _next(self, human_wp: int) -> int | None:
        done = {wp for wp, _ in self.done}
        for wp in self.order:
            if wp in done or wp == human_wp:
                continue
            if self.constraints[wp] == validation.ROBOT_CONSTRAINT and wp not in self.human_done:
                continue
            return wp
        return None

    def _move(self, goal: FloatArray, dt: float) -> bool:
        delta = goal - self.ee
        dist = float(np.linalg.norm(delta))
        step = self.speed_mps * dt
        if dist <= step:
            self.ee = np.asarray(goal, dtype=float).copy()
            return True
        self.ee = self.ee + delta * (step / dist)
        return False

    @property
    def finished(self) -> bool:
        return len(self.done) == len(self.wp_xyz)


def record_lockstep(
    scene: ParticipantScene, seed: int, max_duration_s: float = 600.0, population: ParticipantPopulation | None = None
) -> tuple[SimulatedParticipant, LockstepRobot, list[ParticipantStep]]:
    """Participant `seed` with a LockstepRobot from t = 0 at 30 Hz until the participant is done (or the limit)."""
    participant = make_participant(scene, seed, population)
    robot = LockstepRobot(scene.wp_xyz, scene.constraints)
    steps = run_until_done(participant, max_duration_s=max_duration_s, rate_hz=TRACKER_RATE_HZ, robot=robot)
    return participant, robot, steps
