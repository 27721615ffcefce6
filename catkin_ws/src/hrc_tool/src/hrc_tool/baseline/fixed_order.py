"""Algorithm 2 (seed paper, Section 5): "a control algorithm without human motion tracking executing a fixed
sequence of tasks that considers task precedence constraint (hence, takes into account the human goal
completion)". ``BaselineCore.step(now, inputs) -> BaselineOut``, ROS-free, one call per cycle.

* The sequence is fixed before the trial from the task definition alone (``fixed_order``): ``order`` if
  given, else by ``sequence``: ``scene`` = the WPs in scene order (the paper's WP numbers, Table 1: "a fixed
  sequence of tasks"), or ``planned`` = every human-constraint WP first (the human waits for those robot
  tasks), then the others in scene order (a smarter baseline than the paper describes; kept as a variant).
* The only knowledge of the human is the announced completion of each human task (``/human/task_done``,
  the operator's word in the paper). The robot's next task is *blocked* until the human task it must
  follow is announced: on a robot-constraint WP always (the TPC); on a free WP too with the default
  ``free_wp_rule`` ``after_human``. That is how this baseline avoids simultaneous work on one WP without
  tracking: a free WP whose human task has not been announced done may be under the human's hands at
  any moment, and the announcement is the only evidence the robot has that it is not; the human never
  returns to a WP whose task is done. On a human-constraint WP the robot goes first and the participant
  waits for its goal_done (the participant's own rule). ``immediate`` goes to a free WP at once and
  leaves simultaneous work to the participant (who only gives way to a robot already on the WP): the
  study's measure of simultaneous work then shows what that costs.
* Motion: the tool's own cost-to-go descent (hrc_common.cost_to_go, the same gains and Cartesian limits)
  towards the cheapest goal pose of the next WP; zero twist while blocked (the robot waits where it is),
  when every task is done, and while an input is missing or stale. No stop: ``stop`` is always false
  (Algorithm 2 has none; the robot action module holds the arm on a zero twist).
* The possible goals published are the next WP alone while it is not blocked (the robot action module
  photographs only a possible WP), else none.
* ``ready``: every input present (constraints, goal poses, a fresh EE pose), as the tool's tool/ready.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import cost_to_go, validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, IntArray
from hrc_common.stamped import Stamped

GoalPoses = list[tuple[FloatArray, FloatArray]]


class SequenceRule(StrEnum):
    SCENE = "scene"       # the WPs in scene order (the paper's WP numbers)
    PLANNED = "planned"   # human-constraint WPs first, then the rest in scene order (default)


class FreeWpRule(StrEnum):
    AFTER_HUMAN = "after_human"   # a free WP waits for the announced completion of its human task (default)
    IMMEDIATE = "immediate"       # a free WP is done at once; only the participant avoids simultaneous work


@dataclass(frozen=True)
class BaselineParams:
    order: tuple[int, ...] = ()              # fixed WP sequence (scene indices); () = by ``sequence``
    sequence: str = SequenceRule.PLANNED
    free_wp_rule: str = FreeWpRule.AFTER_HUMAN
    ee_pose_timeout_s: float = 0.2           # s, an older EE pose -> zero twist (as the tool's robot_twist)
    # The tool's robot_twist values (config/tool.yaml), so that both algorithms move the arm alike.
    translation_switch_m: float = 0.075      # m, Huber switch (seed)
    rotation_switch_rad: float = np.pi / 72.0   # rad
    translation_cost: float = 15.0           # cost multipliers (seed): choose the cheapest goal pose of the WP
    rotation_cost: float = 0.15
    cruise_linear_mps: float = 0.2           # m/s, speed in the linear Huber region
    cruise_angular_radps: float = 0.6        # rad/s
    max_linear_mps: float = 0.2              # m/s, JACO2 Cartesian limit
    max_angular_radps: float = 1.07          # rad/s

    def __post_init__(self) -> None:
        object.__setattr__(self, "order", tuple(int(j) for j in self.order))
        if self.free_wp_rule not in tuple(FreeWpRule):
            raise ValueError(f"free_wp_rule must be one of {[str(r) for r in FreeWpRule]}, got {self.free_wp_rule!r}")
        object.__setattr__(self, "free_wp_rule", FreeWpRule(self.free_wp_rule))
        if self.sequence not in tuple(SequenceRule):
            raise ValueError(f"sequence must be one of {[str(r) for r in SequenceRule]}, got {self.sequence!r}")
        object.__setattr__(self, "sequence", SequenceRule(self.sequence))
        for name in ("ee_pose_timeout_s", "translation_switch_m", "rotation_switch_rad", "translation_cost", "rotation_cost",
                     "cruise_linear_mps", "cruise_angular_radps", "max_linear_mps", "max_angular_radps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")

    @classmethod
    def from_config(cls, block: dict[str, Any]) -> BaselineParams:
        """From config/baseline.yaml's ``baseline`` block; unknown keys are an error naming them."""
        names = set(cls.__dataclass_fields__)
        unknown = sorted(set(block) - names - {"rate_hz"})
        if unknown:
            raise ValueError(f"baseline: unknown parameter(s) {unknown}")
        values: dict[str, Any] = {k: (tuple(v) if k == "order" else v) for k, v in block.items() if k in names}
        return cls(**values)


def fixed_order(constraints: ArrayLike, order: Sequence[int] = (), sequence: str = SequenceRule.PLANNED) -> tuple[int, ...]:
    """The robot's task sequence: ``order`` (checked to be a permutation of the WPs), else by ``sequence``:
    ``scene`` = scene order; ``planned`` = every human-constraint WP first (the human's task there waits for the
    robot's), then the rest in scene order."""
    codes = validation.constraints(constraints)
    n = int(codes.size)
    if order:
        if sorted(int(j) for j in order) != list(range(n)):
            raise InputError(f"baseline order {list(order)} is not a permutation of the {n} WPs 0..{n - 1}")
        return tuple(int(j) for j in order)
    if SequenceRule(sequence) == SequenceRule.SCENE:
        return tuple(range(n))
    first = [j for j in range(n) if codes[j] == validation.HUMAN_CONSTRAINT]
    return tuple(first + [j for j in range(n) if j not in first])


@dataclass
class BaselineInputs:
    """What arrived since the previous step, all at ``now``."""

    goal_poses: GoalPoses | None = None
    constraints: ArrayLike | None = None
    goal_done: list[int] = field(default_factory=list)    # /robot/goal_done
    task_done: list[int] = field(default_factory=list)    # /human/task_done (the announced completions)
    ee_pose: tuple[FloatArray, FloatArray] | None = None  # xyz (3,), unit quaternion xyzw (4,), robot_base


@dataclass(frozen=True)
class BaselineOut:
    twist: FloatArray             # (6,) vx vy vz wx wy wz, robot_base; zero whenever ``reason``
    target_wp: int                # the WP it moves to (-1 when the twist is zero)
    next_wp: int                  # the next task of the sequence (-1 when all done or not configured)
    possible: tuple[int, ...]     # (next_wp,) when it is not blocked, else ()
    constraints: IntArray         # current TPC per WP: a robot constraint becomes free once announced
    done: np.ndarray[Any, np.dtype[np.bool_]]   # robot task done per WP
    human_done: np.ndarray[Any, np.dtype[np.bool_]]   # human task announced done per WP
    all_done: bool
    reason: str                   # why the twist is zero ('' when it moves)
    waiting: str                  # the missing or stale input ('' = every input present: ready)
    violations: int               # goal_done reports so far for a WP whose human task it had to wait for
    errors: tuple[str, ...] = ()  # refused inputs and violations in this step, to log

    @property
    def stop(self) -> bool:
        """Algorithm 2 has no stop (its robot waits on a zero twist)."""
        return False


class BaselineCore:
    def __init__(self, params: BaselineParams) -> None:
        self.params = params
        self.codes: IntArray | None = None
        self.order: tuple[int, ...] = ()
        self.goal_poses: Stamped[GoalPoses] = Stamped(None)
        self.ee: Stamped[tuple[FloatArray, FloatArray]] = Stamped(params.ee_pose_timeout_s)
        self.done: set[int] = set()
        self.human_done: set[int] = set()
        self.pending_done: list[int] = []
        self.pending_task_done: list[int] = []
        self.violations = 0

    @property
    def n_wp(self) -> int:
        return 0 if self.codes is None else int(self.codes.size)

    def needs_human_first(self, wp: int) -> bool:
        """The robot task on ``wp`` must wait for the announced completion of the human task there."""
        assert self.codes is not None
        code = int(self.codes[wp])
        return code == validation.ROBOT_CONSTRAINT or (
            code == validation.FREE_CONSTRAINT and self.params.free_wp_rule == FreeWpRule.AFTER_HUMAN)

    def _configure(self, codes: ArrayLike, errors: list[str]) -> None:
        try:
            new = validation.constraints(codes)
            order = fixed_order(new, self.params.order, self.params.sequence)
        except InputError as exc:
            errors.append(f"ignoring workpieces/constraints: {exc}")
            return
        if self.codes is not None and np.array_equal(new, self.codes):
            return   # a latched topic re-sent: keep the progress
        self.codes, self.order = new, order
        self.done, self.human_done = set(), set()
        pending, self.pending_done = self.pending_done, []
        tasks, self.pending_task_done = self.pending_task_done, []
        for wp in tasks:
            self._task_done(wp, errors)
        for wp in pending:
            self._goal_done(wp, errors)

    def _task_done(self, wp: int, errors: list[str]) -> None:
        if self.codes is None:
            self.pending_task_done.append(int(wp))
            return
        try:
            self.human_done.add(validation.wp_index("human/task_done", wp, self.n_wp))
        except InputError as exc:
            errors.append(f"ignoring human/task_done: {exc}")

    def _goal_done(self, wp: int, errors: list[str]) -> None:
        if self.codes is None:
            self.pending_done.append(int(wp))
            return
        try:
            j = validation.wp_index("robot/goal_done", wp, self.n_wp)
        except InputError as exc:
            errors.append(f"ignoring robot/goal_done: {exc}")
            return
        if j in self.done:
            return
        if int(self.codes[j]) == validation.ROBOT_CONSTRAINT and j not in self.human_done:
            self.violations += 1
            errors.append(f"robot/goal_done {j}: performed before the human task on WP {j} was announced done "
                          f"(violation {self.violations}; recorded as done)")
        self.done.add(j)

    def step(self, now: float, inputs: BaselineInputs | None = None) -> BaselineOut:
        inputs = inputs or BaselineInputs()
        errors: list[str] = []
        if inputs.constraints is not None:
            self._configure(inputs.constraints, errors)
        if inputs.goal_poses is not None:
            try:
                poses = [validation.poses(f"robot goal poses[{i}]", xyz, q, allow_empty=True)
                         for i, (xyz, q) in enumerate(inputs.goal_poses)]
                self.goal_poses.set(poses, now)
            except InputError as exc:
                errors.append(f"ignoring workpieces/robot_goal_poses: {exc}")
        for wp in inputs.task_done:   # completions first: a photo reported in the same step may follow one
            self._task_done(wp, errors)
        for wp in inputs.goal_done:
            self._goal_done(wp, errors)
        if inputs.ee_pose is not None:
            try:
                xyz, quat = validation.poses("robot/ee_pose", np.asarray(inputs.ee_pose[0], dtype=float)[None, :],
                                             np.asarray(inputs.ee_pose[1], dtype=float)[None, :])
                self.ee.set((xyz[0], quat[0]), now)
            except InputError as exc:
                errors.append(f"ignoring robot/ee_pose: {exc}")
        return self._decide(now, tuple(errors))

    def _decide(self, now: float, errors: tuple[str, ...]) -> BaselineOut:
        n = self.n_wp
        done = np.array([j in self.done for j in range(n)], dtype=bool)
        human = np.array([j in self.human_done for j in range(n)], dtype=bool)
        codes = np.zeros(0, dtype=np.int32) if self.codes is None else self.codes.copy()
        codes[(codes == validation.ROBOT_CONSTRAINT) & human] = validation.FREE_CONSTRAINT
        nxt = next((j for j in self.order if j not in self.done), -1)
        waiting = ("no workpieces/constraints yet" if self.codes is None else
                   self.goal_poses.problem("robot goal poses", now) or self.ee.problem("robot/ee_pose", now))
        if not waiting and self.goal_poses.value is not None and len(self.goal_poses.value) != n:
            waiting = f"robot goal poses for {len(self.goal_poses.value)} WPs, constraints for {n}"

        def out(twist: FloatArray, target: int, possible: tuple[int, ...], reason: str) -> BaselineOut:
            return BaselineOut(twist, target, nxt, possible, codes, done, human, bool(n and done.all()), reason, waiting,
                               self.violations, errors)

        zero = np.zeros(6)
        if self.codes is not None and nxt < 0:
            return out(zero, -1, (), "every robot task done")
        blocked = nxt >= 0 and self.needs_human_first(nxt) and nxt not in self.human_done
        possible = () if blocked or nxt < 0 else (nxt,)
        if waiting:
            return out(zero, -1, possible, waiting)
        if blocked:
            return out(zero, -1, (), f"waiting for the announced completion of the human task on WP {nxt}")
        assert self.goal_poses.value is not None and self.ee.value is not None
        goal_xyz, goal_quat = self.goal_poses.value[nxt]
        if len(goal_xyz) == 0:
            return out(zero, -1, possible, f"no reachable goal pose for WP {nxt}")
        ee_xyz, ee_quat = self.ee.value
        best = int(np.argmin(cost_to_go.target_costs(self.params, ee_xyz, ee_quat, goal_xyz, goal_quat)))
        twist = cost_to_go.limit(self.params, cost_to_go.descent(self.params, ee_xyz, ee_quat, goal_xyz[best], goal_quat[best]))
        if not np.all(np.isfinite(twist)):
            return out(zero, -1, possible, "computed a non-finite twist")
        return out(twist, nxt, possible, "")
