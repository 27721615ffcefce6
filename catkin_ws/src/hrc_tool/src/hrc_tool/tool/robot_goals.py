"""Possible robot goals: Algorithm I of the seed paper.

For every WP under a robot constraint a timer runs while P(human goal = WP) > P^T; once the
timer exceeds T_min of that WP, its TPC becomes free for good. The possible robot goals are the
WPs whose robot goal is not yet performed and whose TPC is not a robot constraint.

Timer semantics (faithful default, "continuous"): the timer measures the time since P last rose
above P^T and restarts from zero whenever P drops below P^T. "cumulative" adds up all time
spent above P^T. P exactly equal to P^T neither starts nor stops a timer (Algorithm I tests
> and < only). Time is counted between consecutive steps in which P is above P^T.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import BoolArray, FloatArray, IntArray
from hrc_common.validation import FREE_CONSTRAINT, ROBOT_CONSTRAINT


class TimerMode(StrEnum):
    CONTINUOUS = "continuous"   # the paper: restart from zero when P drops below P^T
    CUMULATIVE = "cumulative"   # add up all time above P^T


TIMER_CONTINUOUS = TimerMode.CONTINUOUS
TIMER_CUMULATIVE = TimerMode.CUMULATIVE


@dataclass(frozen=True)
class RobotGoalParams:
    probability_threshold: float = validation.DEFAULT_PROBABILITY_THRESHOLD   # P^T
    timer_mode: str = TimerMode.CONTINUOUS    # a TimerMode value: "continuous" (paper) or "cumulative"

    def __post_init__(self) -> None:
        validation.probability_threshold(self.probability_threshold)
        if self.timer_mode not in tuple(TimerMode):
            raise ValueError(f"timer_mode must be '{TIMER_CONTINUOUS}' or '{TIMER_CUMULATIVE}', got {self.timer_mode!r}")
        object.__setattr__(self, "timer_mode", TimerMode(self.timer_mode))


@dataclass(frozen=True)
class GoalState:
    possible: tuple[int, ...]     # WP indices, scene order
    constraints: IntArray         # current TPC per WP
    timers_s: FloatArray          # timer per WP (0 where none runs)
    done: BoolArray               # bool per WP
    all_done: bool


class PossibleRobotGoals:
    """Algorithm I. Feed `step(now, probabilities)` every cycle and `goal_done(wp)` on events."""

    def __init__(self, params: RobotGoalParams, constraints: ArrayLike, min_task_time_s: ArrayLike) -> None:
        self.params = params
        self._reset(validation.constraints(constraints), min_task_time_s)

    def _reset(self, constraints: IntArray, min_task_time_s: ArrayLike) -> None:
        self._initial = constraints
        self._t_min = validation.min_task_times(min_task_time_s, self._initial.size)
        self._tpc = self._initial.copy()
        self._timers = np.zeros(self._initial.size)
        self._running = np.zeros(self._initial.size, dtype=bool)
        self._done = np.zeros(self._initial.size, dtype=bool)
        self._last_step: float | None = None
        self._counted = np.zeros(self._initial.size)          # longest timer value reached so far, s
        self._idle_since = np.full(self._initial.size, np.nan)  # when the timer last stopped advancing
        self._last_confident = -np.inf   # last step with some WP above P^T (the human seen working)
        self._first_step: float | None = None

    @property
    def n_wp(self) -> int:
        return int(self._initial.size)

    def configure(self, constraints: ArrayLike, min_task_time_s: ArrayLike | None = None) -> bool:
        """Apply a (re)published task definition. Returns True if it changed and state was reset.

        The same codes again (a latched topic re-sent, a node restart) keep every timer, freed
        constraint and done goal; a different task definition starts over.
        """
        codes = validation.constraints(constraints)
        t_min = self._t_min if min_task_time_s is None else validation.min_task_times(min_task_time_s, codes.size)
        if codes.size == self.n_wp and np.array_equal(codes, self._initial) and t_min.size == codes.size:
            self._t_min = t_min
            return False
        self._reset(codes, t_min)
        return True

    def set_min_task_times(self, min_task_time_s: ArrayLike) -> None:
        self._t_min = validation.min_task_times(min_task_time_s, self.n_wp)

    def goal_done(self, wp: int) -> bool:
        """Record the robot goal of `wp` as performed. Returns False if it already was."""
        wp = validation.wp_index("goal_done", wp, self.n_wp)
        was = bool(self._done[wp])
        self._done[wp] = True
        return not was

    def free(self, wps: list[int]) -> None:
        """Mark robot constraints as already freed (restoring a saved state)."""
        for wp in wps:
            self._tpc[validation.wp_index("freed constraint", wp, self.n_wp)] = FREE_CONSTRAINT

    def timer_state(self) -> tuple[FloatArray, BoolArray]:
        """The timers (s) and which of them run: what a restarted node needs to go on counting."""
        return self._timers.copy(), self._running.copy()

    def restore_timers(self, timers_s: ArrayLike, running: ArrayLike) -> None:
        """Go on from saved timers (a node restart): for every WP still under a robot constraint, its timer
        and whether it ran. A running timer continues as after a held cycle (the time the node was down is
        not counted); the next step below P^T restarts it as usual."""
        timers = validation.finite_array("saved timers", timers_s).reshape(-1)
        flags = np.asarray(running, dtype=bool).reshape(-1)
        if timers.size != self.n_wp or flags.size != self.n_wp or np.any(timers < 0.0):
            raise InputError(f"saved timers: {timers.size} timers / {flags.size} flags for {self.n_wp} WPs (or negative)")
        robot = self._tpc == ROBOT_CONSTRAINT
        self._timers[robot] = timers[robot]
        self._running[robot] = flags[robot]
        np.maximum(self._counted, self._timers, out=self._counted)
        self._last_step = None

    def free_by_evidence(self, wp: int) -> bool:
        """Free ``wp``'s robot constraint on outside evidence that the human task is done (not in the
        paper: the recovery a node offers only when configured to). Returns False if it was not robot."""
        wp = validation.wp_index("task_done", wp, self.n_wp)
        if self._tpc[wp] != ROBOT_CONSTRAINT:
            return False
        self._tpc[wp] = FREE_CONSTRAINT
        self._running[wp] = False
        return True

    def stalled(self, now: float, after_s: float, min_dwell_s: float) -> tuple[int, ...]:
        """Robot-constraint WPs Algorithm I alone would wait for, for ever (as far as it can tell):
        * the human worked on it (its timer reached min_dwell_s) and then left before T_min: the timer has
          not advanced for after_s; or
        * the robot has nothing else left (no possible goal), and for after_s plus the longest T_min among
          them no robot-constraint timer advanced and the human was not seen working anywhere (no WP with
          P above P^T): the human is idle or gone, and its presence on them was never recognised."""
        robot = self._tpc == ROBOT_CONSTRAINT
        if not robot.any():
            return ()
        # Per WP: how long its timer has not advanced (0 while it runs or before it ever stopped).
        idle = np.where(~self._running & np.isfinite(self._idle_since), now - self._idle_since, 0.0)
        out = np.flatnonzero(robot & (self._counted >= min_dwell_s) & (idle >= after_s))
        if not (~self._done & ~robot).any() and not self._done.all():   # no possible goal left
            longest = after_s + float(self._t_min[robot].max())
            human_idle = self._first_step is not None and now - max(self._last_confident, self._first_step) >= longest
            if human_idle and bool((idle[robot] >= longest).all()):
                out = np.flatnonzero(robot)
        return tuple(out.tolist())

    def running(self) -> BoolArray:
        """Per WP: its Algorithm I timer is running (P above P^T under a robot constraint)."""
        return self._running.copy()

    def counted_s(self, wp: int) -> float:
        """The longest the timer of ``wp`` has run (s): how much of T_min the human's presence counted."""
        return float(self._counted[validation.wp_index("wp", wp, self.n_wp)])

    def step(self, now: float, probabilities: FloatArray) -> GoalState:
        if not np.isfinite(now):
            raise InputError("robot_goal: time is not finite")
        probs = validation.probabilities(probabilities, self.n_wp)
        dt = 0.0 if self._last_step is None else max(0.0, now - self._last_step)
        self._last_step = now
        threshold = self.params.probability_threshold
        self._first_step = now if self._first_step is None else self._first_step
        if np.any(probs > threshold):
            self._last_confident = now
        # Algorithm I per robot-constraint WP j, as masks over all WPs at once (each WP's update depends on
        # its own values only): P_j above P^T advances a running timer or starts it (from 0 in the continuous
        # mode), below P^T stops it (and resets it in the continuous mode), exactly P^T leaves it as it is;
        # a timer past T_min frees the constraint.
        robot = self._tpc == ROBOT_CONSTRAINT
        above = robot & (probs > threshold)
        below = robot & (probs < threshold)
        advance = above & self._running
        start = above & ~self._running
        self._timers[advance] += dt
        self._running[start] = True
        self._running[below] = False
        if self.params.timer_mode == TIMER_CONTINUOUS:
            self._timers[start | below] = 0.0
        freed = robot & (self._timers > self._t_min)
        self._tpc[freed] = FREE_CONSTRAINT
        self._running[freed] = False
        self._counted[robot] = np.maximum(self._counted[robot], self._timers[robot])
        self._idle_since[robot & self._running] = np.nan
        self._idle_since[robot & ~self._running & np.isnan(self._idle_since)] = now
        return self.state()

    def _possible(self) -> tuple[int, ...]:
        """The WPs neither done nor under a robot constraint, in index order (one array pass: every cycle asks)."""
        return tuple(np.flatnonzero(~self._done & (self._tpc != ROBOT_CONSTRAINT)).tolist())

    def hold(self, now: float) -> GoalState:
        """A cycle without a usable belief (stale or invalid): timers neither advance nor reset."""
        self._last_step = now
        return self.state()

    def state(self) -> GoalState:
        return GoalState(
            possible=self._possible(),
            constraints=self._tpc.copy(),
            timers_s=self._timers.copy(),
            done=self._done.copy(),
            all_done=bool(np.all(self._done)),
        )
