"""The tool's per-cycle rules in one ROS-free place: ``ToolCore.step(now, inputs) -> outputs``.

The four cores (prediction, Algorithm I, stop, policy) say *what* to compute; the steps here say *when*
and *with which inputs*: every input is validated once, stamped with its arrival time, and judged fresh
or stale; a stale or invalid input holds the robot still (stop, zero twist) and holds Algorithm I's
timers; a ``stop`` zeroes the twist; the state that must survive a node restart (done goals, freed
constraints) can be saved and restored. Four step objects map one-to-one onto the paper's four nodes:

    PredictionStep   human_goal_prediction   hand samples + WP poses      -> belief
    GoalStep         robot_goal              belief + constraints + T_min -> possible goals (Algorithm I)
    StopStep         robot_stop              belief + possible goals      -> stop
    TwistStep        robot_twist             everything above + EE pose   -> twist and its status

A node owns one step and only time-stamps arrivals, calls it and publishes what it returns; the
single-process ``tool`` node, the lockstep runners and bag replay drive all four through ``ToolCore``.
Bad input never raises out of a step: it is refused with a message (``Refused``) that the caller logs,
and the step keeps what it had.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, IntArray
from hrc_common.stamped import Stamped
from hrc_tool.tool.policy import PolicyParams, Retreat, TwistPolicy, TwistResult
from hrc_tool.tool.prediction import GoalPredictor, PredictionParams
from hrc_tool.tool.robot_goals import PossibleRobotGoals, RobotGoalParams
from hrc_tool.tool.robot_stop import StopRule, decide_stop

T = TypeVar("T")
GoalPoses = list[tuple[FloatArray, FloatArray]]


class Refused(str):
    """Why an input was not taken (a non-empty message naming the input); '' = taken."""


def _attempt(topic: str, fn: Callable[[], T]) -> tuple[T | None, str]:
    try:
        return fn(), ""
    except InputError as exc:
        return None, f"ignoring {topic}: {exc}"


# --- human_goal_prediction -------------------------------------------------------------------


@dataclass(frozen=True)
class BeliefOut:
    time_s: float                 # time of the hand sample (arrival or tracker stamp)
    probabilities: FloatArray     # (N,), scene order
    most_likely: int
    hand_seq: int
    new_reach: bool
    start_point: FloatArray       # (3,)


class PredictionStep:
    """Belief over the human's goal from the hand samples (``hand_time_source`` decides their time)."""

    def __init__(self, params: PredictionParams, hand_time_source: str = "receipt") -> None:
        if hand_time_source not in ("receipt", "stamp"):
            raise ValueError(f"hand_time_source must be 'receipt' or 'stamp', got {hand_time_source!r}")
        self.params = params
        self.hand_time_source = hand_time_source
        self.predictor: GoalPredictor | None = None
        self.last_stamp: float | None = None
        self._warmup: tuple[float, float, float] | None = None   # (min s, max s, P^T) while warming up
        self._first_sample_s: float | None = None
        self.warmed_up = ""   # set once when a warm-up ends: what to log

    def start_warmup(self, warmup_s: float, warmup_max_s: float, threshold: float) -> None:
        """After a restart: hold the beliefs back (``hand`` returns None and no reason) until ``warmup_s``
        of hand samples (sample time) are folded in and some WP is above ``threshold``, or ``warmup_max_s``
        have passed (a hand on no WP). A fresh predictor's first beliefs are near uniform; in the paper's
        continuous timer mode they would restart the timer of the WP the human works on."""
        if not (np.isfinite(warmup_s) and np.isfinite(warmup_max_s) and 0.0 <= warmup_s <= warmup_max_s):
            raise ValueError(f"need 0 <= warmup_s <= warmup_max_s, got {warmup_s!r}, {warmup_max_s!r}")
        self._warmup = (warmup_s, warmup_max_s, threshold) if warmup_s > 0.0 else None
        self._first_sample_s = None

    @property
    def n_wp(self) -> int:
        return 0 if self.predictor is None else self.predictor.n_goals

    def workpieces(self, wp_xyz: ArrayLike, wp_yaw: ArrayLike | None = None) -> str:
        """WP centres (N, 3) and optional yaws (N,) rad (orient the WP regions; 0 without them)."""
        def apply() -> None:
            xyz = validation.finite_array("workpieces/poses", wp_xyz)
            yaw = None if wp_yaw is None else np.asarray(wp_yaw, dtype=float)
            if self.predictor is not None and len(xyz) != self.predictor.n_goals:
                # The WPs of a session do not change in number: a shorter or longer array is a bad message
                # (taking it would make every later belief the wrong length for the other steps).
                raise InputError(f"{len(xyz)} poses, but this session has {self.predictor.n_goals} WPs: "
                                            "keeping the current ones (restart the tool for another scene)")
            if self.predictor is None:
                self.predictor = GoalPredictor(self.params, xyz, wp_yaw=yaw)
            else:
                self.predictor.set_workpieces(xyz, wp_yaw=yaw)

        return _attempt("workpieces/poses", apply)[1]

    def hand(self, now: float, hand_xyz: ArrayLike, stamp_s: float | None = None) -> tuple[BeliefOut | None, str]:
        """One hand sample that arrived at ``now`` (tracker stamp ``stamp_s`` with 'stamp' timing).
        Returns the new belief, or None and why not (no reason: held back by a warm-up)."""
        t = now
        if self.hand_time_source == "stamp":
            if stamp_s is None or not np.isfinite(stamp_s) or stamp_s <= 0.0:
                return None, "ignoring human/hand_pose_stamped: zero or missing stamp (hand_time_source is 'stamp')"
            if self.last_stamp is not None and stamp_s <= self.last_stamp:
                return None, (f"ignoring human/hand_pose_stamped: stamp {stamp_s:.3f} s not after the previous "
                              f"{self.last_stamp:.3f} s")
            t = stamp_s
        if self.predictor is None:
            return None, "no workpieces/poses yet: cannot predict"
        predictor = self.predictor
        belief, why = _attempt("human/hand_pose", lambda: predictor.update(t, validation.position("hand position", hand_xyz)))
        if belief is None:
            return None, why
        if self.hand_time_source == "stamp":
            self.last_stamp = t
        if self._warmup is not None:
            min_s, max_s, threshold = self._warmup
            self._first_sample_s = t if self._first_sample_s is None else self._first_sample_s
            folded = t - self._first_sample_s
            if folded < min_s or (folded < max_s and float(np.max(belief.probabilities)) <= threshold):
                return None, ""
            self._warmup = None
            self.warmed_up = (f"restart: publishing again after {folded:.2f} s of hand samples "
                              f"(P = {np.round(belief.probabilities, 3).tolist()})")
        return BeliefOut(t, belief.probabilities, belief.most_likely, belief.hand_seq, belief.new_reach, belief.start_point), ""


# --- robot_goal (Algorithm I) ----------------------------------------------------------------


@dataclass(frozen=True)
class GoalStepParams:
    algorithm: RobotGoalParams = field(default_factory=RobotGoalParams)
    belief_timeout_s: float = 0.5
    stall_after_s: float = 10.0       # report a robot constraint the human left before T_min after this, s
    stall_min_dwell_s: float = 1.0    # ... if the human's presence counted at least this much of T_min, s
    accept_task_done: bool = False    # human/task_done frees a robot constraint (recovery; not in the paper)


GOAL_STEP_KEYS = ("belief_timeout_s", "stall_after_s", "stall_min_dwell_s", "accept_task_done")


def _goal_step_values(block: dict[str, Any]) -> dict[str, Any]:
    return {k: (bool(block[k]) if k == "accept_task_done" else float(block[k])) for k in GOAL_STEP_KEYS if k in block}


@dataclass(frozen=True)
class GoalsOut:
    possible: tuple[int, ...]
    constraints: IntArray
    timers_s: FloatArray
    done: np.ndarray[Any, np.dtype[np.bool_]]
    all_done: bool
    held: str                 # '' or why the timers were held this cycle (stale / invalid belief)
    freed: tuple[int, ...]    # WPs whose robot constraint was freed in this cycle
    violations: int = 0       # goal_done reports so far on a WP still under robot constraint
    stalled: tuple[int, ...] = ()       # robot constraints the human left before T_min (Algorithm I waits)
    new_stalled: tuple[str, ...] = ()   # what to report (rosout) for WPs that stalled in this cycle


@dataclass(frozen=True)
class GoalDoneResult:
    accepted: bool            # recorded now (False: a repeat, or kept until the task definition arrives)
    error: str                # '' or what is wrong (out of range, or a robot-constraint violation)
    violation: bool           # the robot reported a goal on a WP still under robot constraint


class GoalStep:
    """Algorithm I with its inputs: constraints and T_min (latched), goal_done events, the belief.

    * Nothing is decided before both constraints and T_min have arrived with matching lengths.
    * A ``goal_done`` that arrives before them is kept and applied when they arrive.
    * A ``goal_done`` for a WP whose TPC is still a robot constraint is recorded (the photo was taken:
      nothing already done is lost) and reported as a violation, counted in ``violations``.
    * A stale belief, or one over another number of WPs, holds the timers (neither advance nor reset).
    * ``saved_state()`` / ``restore()``: done goals and freed constraints, for a node restart with
      the same task definition; ``saved_timers()`` adds the timers, so that a restart does not start T_min over.
    """

    def __init__(self, params: GoalStepParams) -> None:
        self.params = params
        self.core: PossibleRobotGoals | None = None
        self.codes: IntArray | None = None
        self.t_min: FloatArray | None = None
        self.belief: Stamped[FloatArray] = Stamped(params.belief_timeout_s)
        self.pending_done: list[int] = []
        self.violations = 0
        self._restore_state: dict[str, Any] | None = None
        self._reported_stalls: set[int] = set()

    # inputs
    def constraints(self, codes: ArrayLike) -> str:
        value, why = _attempt("workpieces/constraints", lambda: validation.constraints(codes))
        if value is not None:
            why = self._mismatch("workpieces/constraints", value.size)
            if not why:
                self.codes = value
                why = self._configure()
        return why

    def min_task_time(self, t_min_s: ArrayLike) -> str:
        value, why = _attempt("human/min_task_time", lambda: validation.min_task_times(t_min_s))
        if value is not None:
            why = self._mismatch("human/min_task_time", value.size)
            if not why:
                self.t_min = value
                why = self._configure()
        return why

    def _mismatch(self, topic: str, size: int) -> str:
        """Once a task definition is in force, one of another number of WPs is refused (it is kept): a
        malformed latched message must not replace the constraints or T_min the running cycle depends on."""
        if self.core is not None and size != self.core.n_wp:
            return f"ignoring {topic}: {size} entries, the task definition in force has {self.core.n_wp} WPs (kept)"
        return ""

    def belief_in(self, now: float, probabilities: ArrayLike) -> str:
        value, why = _attempt("human/goal_belief", lambda: validation.probabilities(probabilities))
        if value is not None:
            self.belief.set(value, now)
        return why

    def goal_done(self, wp: int) -> GoalDoneResult:
        if self.core is None:
            if not isinstance(wp, int | np.integer) or wp < 0:
                return GoalDoneResult(False, f"ignoring robot/goal_done {wp}: not a WP index", False)
            self.pending_done.append(int(wp))
            return GoalDoneResult(False, "", False)
        core = self.core
        try:
            index = validation.wp_index("robot/goal_done", wp, core.n_wp)
        except InputError as exc:
            return GoalDoneResult(False, f"ignoring robot/goal_done: {exc}", False)
        violation = bool(core.state().constraints[index] == validation.ROBOT_CONSTRAINT)
        accepted = core.goal_done(index)
        error = ""
        if violation and accepted:
            self.violations += 1
            error = (f"robot/goal_done {index}: the robot goal on WP {index} was performed while its TPC is still a "
                     f"robot constraint (violation {self.violations}; recorded as done)")
        return GoalDoneResult(accepted, error, violation and accepted)

    def _configure(self) -> str:
        if self.codes is None or self.t_min is None:
            return ""
        if self.codes.size != self.t_min.size:
            return f"constraints has {self.codes.size} entries but min_task_time {self.t_min.size}: waiting for a match"
        if self.core is None:
            self.core = PossibleRobotGoals(self.params.algorithm, self.codes, self.t_min)
            if self._restore_state is not None:
                self._apply_restore(self._restore_state)
        else:
            self.core.configure(self.codes, self.t_min)
        pending, self.pending_done = self.pending_done, []
        errors = [r.error for r in (self.goal_done(j) for j in pending) if r.error]
        return "; ".join(errors)

    @property
    def configured(self) -> bool:
        return self.core is not None

    # cycle
    def cycle(self, now: float) -> GoalsOut | None:
        """One Algorithm I cycle at ``now``; None until the task definition is complete."""
        if self.core is None:
            return None
        before = self.core.state().constraints
        held = self.belief.problem("human goal belief", now)
        if not held and self.belief.value is not None and self.belief.value.size != self.core.n_wp:
            held = f"belief has {self.belief.value.size} WPs, constraints {self.core.n_wp}"
        if held or self.belief.value is None:
            state = self.core.hold(now)
        else:
            state = self.core.step(now, self.belief.value)
        freed = tuple(int(j) for j in np.flatnonzero((before == validation.ROBOT_CONSTRAINT)
                                                      & (state.constraints != validation.ROBOT_CONSTRAINT)))
        p = self.params
        # Once reported, a WP stays stalled until its timer runs again or its constraint is freed.
        running = self.core.running()
        self._reported_stalls = {j for j in self._reported_stalls
                                 if state.constraints[j] == validation.ROBOT_CONSTRAINT and not running[j]}
        stalled = tuple(sorted(set(self.core.stalled(now, p.stall_after_s, p.stall_min_dwell_s)) | self._reported_stalls))
        news = []
        for j in stalled:
            if j not in self._reported_stalls:
                t_min = float(self.t_min[j]) if self.t_min is not None else float("nan")
                counted = self.core.counted_s(j)
                how = (f"the human's presence counted {counted:.1f} s of T_min {t_min:.1f} s, then nothing for "
                       f"{p.stall_after_s:.0f} s" if counted >= p.stall_min_dwell_s else
                       f"the human's presence was never recognised (P never above P^T for {p.stall_min_dwell_s:g} s; "
                       f"T_min {t_min:.1f} s) and the robot has nothing else to do")
                fix = (f"send human/task_done {j}" if p.accept_task_done
                       else "recovery: accept_task_done + human/task_done, or timer_mode cumulative")
                news.append(f"WP {j}: robot constraint not freed: {how}; Algorithm I waits ({fix})")
        self._reported_stalls = set(stalled)
        return GoalsOut(state.possible, state.constraints, state.timers_s, state.done, state.all_done, held, freed,
                        self.violations, stalled, tuple(news))

    def task_done(self, wp: int) -> str:
        """human/task_done: with accept_task_done, frees ``wp``'s robot constraint; returns what to log."""
        if not self.params.accept_task_done:
            return f"ignoring human/task_done {wp}: accept_task_done is false (the paper frees constraints by T_min only)"
        if self.core is None:
            return f"ignoring human/task_done {wp}: no task definition yet"
        try:
            freed = self.core.free_by_evidence(wp)
        except InputError as exc:
            return f"ignoring human/task_done: {exc}"
        return f"human/task_done {wp}: robot constraint freed" if freed else f"human/task_done {wp}: not a robot constraint"

    # restart state
    def saved_state(self) -> dict[str, Any] | None:
        if self.core is None or self.codes is None:
            return None
        state = self.core.state()
        freed = np.flatnonzero((self.codes == validation.ROBOT_CONSTRAINT) & (state.constraints != validation.ROBOT_CONSTRAINT))
        return {"codes": self.codes.tolist(), "done": [int(j) for j in np.flatnonzero(state.done)], "freed": [int(j) for j in freed]}

    def saved_timers(self) -> dict[str, Any] | None:
        """Algorithm I's timers (s) and running flags, to save next to ``saved_state()`` so that a restarted
        node goes on counting instead of starting T_min over (``restore`` applies both)."""
        if self.core is None or self.codes is None:
            return None
        timers, running = self.core.timer_state()
        return {"codes": self.codes.tolist(), "timers": [float(t) for t in timers], "running": [bool(r) for r in running]}

    def restore(self, saved: dict[str, Any] | None) -> None:
        """Apply a saved state when (or as soon as) the same task definition is configured."""
        if not saved:
            return
        self._restore_state = dict(saved)
        if self.core is not None:
            self._apply_restore(self._restore_state)

    def _apply_restore(self, saved: dict[str, Any]) -> None:
        assert self.core is not None and self.codes is not None
        self._restore_state = None
        if list(saved.get("codes", [])) != self.codes.tolist():
            return
        for j in saved.get("done", []):
            self.core.goal_done(int(j))
        self.core.free([int(j) for j in saved.get("freed", [])])
        if "timers" in saved and "running" in saved:
            try:
                self.core.restore_timers(saved["timers"], saved["running"])
            except (InputError, TypeError, ValueError):
                pass   # a malformed saved record: the timers start over (never earlier than the paper's)


TIMER_SAVE_PERIOD_S = 0.1   # s of node time: Algorithm I's timers are saved at least this often while one runs


class GoalStateSchedule:
    """When robot_goal's restart state is saved, and which saved record wins (the writing is the caller's).

    A record (``record``) is due on every change of the running flags, when a timer restarts (a value below
    the saved one), when the caller forces it (every input that changes the task state: a goal done, a
    constraint freed, a task definition), and every ``period_s`` while a timer runs: a respawned node then goes on counting
    T_min instead of starting over (the human may leave before a second T_min, and the constraint would
    stall). A saved timer is never ahead of the real one: a restart costs at most the period plus the
    downtime. Records are numbered in the order they are made; ``claim`` lets a caller that stores them
    from several threads skip one older than a record already stored."""

    def __init__(self, step: GoalStep, period_s: float = TIMER_SAVE_PERIOD_S) -> None:
        self.step = step
        self.period_s = float(period_s)
        self.saved_running: list[bool] | None = None
        self.saved_timers: list[float] = []
        self.saved_at = -np.inf
        self.seq = 0            # records in the order they were made ...
        self.stored_seq = 0     # ... and the newest one stored: an older one never overwrites it

    def record(self, now: float, force: bool = False) -> tuple[int, dict[str, Any]] | None:
        """The record to save at ``now`` (numbered), or None if nothing needs saving (or there is no
        task definition yet). Call under the same lock as the step's other calls."""
        timers = self.step.saved_timers()
        state = self.step.saved_state()
        if timers is None or state is None:
            return None
        running, values = timers["running"], timers["timers"]
        restarted = self.saved_running is not None and any(t < s - 1e-9 for t, s in zip(values, self.saved_timers, strict=False))
        due = any(running) and now - self.saved_at >= self.period_s
        if not (force or running != self.saved_running or restarted or due):
            return None
        self.saved_running, self.saved_timers, self.saved_at = running, values, now
        self.seq += 1
        return self.seq, {**state, **timers}

    def after_cycle(self, now: float, out: GoalsOut | None) -> tuple[int, dict[str, Any]] | None:
        """robot_goal after an Algorithm I cycle: a freed constraint is saved at once, the rest as ``record``."""
        return None if out is None else self.record(now, force=bool(out.freed))

    def after_step(self, now: float, out: ToolOutputs, full: bool) -> tuple[int, dict[str, Any]] | None:
        """The single-process tool after a ``ToolCore.step``: a goal done or a constraint freed is saved at
        once; the other changes and the periodic save only at full steps (those that run Algorithm I)."""
        force = bool(out.goal_done_recorded or (out.goals is not None and out.goals.freed))
        return self.record(now, force=force) if (full or force) else None

    def claim(self, seq: int) -> bool:
        """True if record ``seq`` is newer than every record stored so far (then store it and ``stored``)."""
        return seq > self.stored_seq

    def stored(self, seq: int) -> None:
        """Record ``seq`` was written."""
        self.stored_seq = max(self.stored_seq, int(seq))


# --- robot_stop ------------------------------------------------------------------------------


@dataclass(frozen=True)
class StopStepParams:
    probability_threshold: float = validation.DEFAULT_PROBABILITY_THRESHOLD
    belief_timeout_s: float = 0.5
    goals_timeout_s: float = 0.5
    rule: StopRule = StopRule.THRESHOLD   # threshold (the paper's rule) | argmax (the authors' pomdp_stop.cpp)
    # robot_twist's retreat: which of the rule's stops hand the arm to robot_twist's waiting pose instead of holding
    # it (the stop is then false): none (off), the all-done one (done), every one (waiting). Stale inputs always stop.
    release: Retreat = Retreat.OFF

    def __post_init__(self) -> None:
        validation.probability_threshold(self.probability_threshold)
        try:
            object.__setattr__(self, "release", Retreat(self.release))
        except ValueError as exc:
            raise ValueError(f"retreat must be one of {[r.value for r in Retreat]}, got {self.release!r}") from exc
        try:
            object.__setattr__(self, "rule", StopRule(self.rule))
        except ValueError as exc:
            raise ValueError(f"robot_stop rule must be one of {[r.value for r in StopRule]}, got {self.rule!r}") from exc


@dataclass(frozen=True)
class StopOut:
    stop: bool
    reason: str


class StopStep:
    """The paper's stop rule plus safety: stop when no possible goal, or the only one is the human's likely WP (P > P^T),
    and whenever an input is missing, stale or inconsistent."""

    def __init__(self, params: StopStepParams) -> None:
        self.params = params
        self.belief: Stamped[FloatArray] = Stamped(params.belief_timeout_s)
        self.goals: Stamped[tuple[int, ...]] = Stamped(params.goals_timeout_s)
        self.all_done = False

    def belief_in(self, now: float, probabilities: ArrayLike) -> str:
        value, why = _attempt("human/goal_belief", lambda: validation.probabilities(probabilities))
        if value is not None:
            self.belief.set(value, now)
        return why

    def goals_in(self, now: float, possible: Sequence[int], all_done: bool = False) -> str:
        self.goals.set(tuple(int(j) for j in possible), now)
        self.all_done = bool(all_done)
        return ""

    def cycle(self, now: float) -> StopOut:
        problem = self.goals.problem("possible robot goals", now) or self.belief.problem("human goal belief", now)
        if problem:
            return StopOut(True, problem)
        assert self.goals.value is not None and self.belief.value is not None
        if any(not 0 <= j < self.belief.value.size for j in self.goals.value):
            return StopOut(True, f"possible goals {list(self.goals.value)} do not fit a belief over {self.belief.value.size} WPs")
        decision = decide_stop(self.goals.value, self.belief.value, self.params.probability_threshold, self.params.rule)
        release = self.params.release
        if decision.stop and (release is Retreat.WAITING or (release is Retreat.DONE and self.all_done)):
            return StopOut(False, "")   # robot_twist takes the arm to its waiting pose (its status says so)
        return StopOut(decision.stop, decision.reason)


# --- robot_twist -----------------------------------------------------------------------------


@dataclass(frozen=True)
class TwistStepParams:
    policy: PolicyParams = field(default_factory=PolicyParams)
    ee_pose_timeout_s: float = 0.2
    belief_timeout_s: float = 0.5
    goals_timeout_s: float = 0.5
    stop_timeout_s: float = 0.5
    hand_timeout_s: float = 0.5   # s, an older hand sample: the human-aware choice falls back to the paper's


@dataclass(frozen=True)
class TwistOut:
    twist: FloatArray       # (6,), zero whenever ``zero``
    target_wp: int          # the WP the twist heads for (-1 when zero)
    zero: bool
    reason: str             # why it is zero ('' otherwise)
    belief_seq: int         # hand_seq of the belief used
    waiting: str = ""       # the missing or stale input the tool waits for ('' = it has every input: ready)


READY_HOLD_S = 0.5   # every input present this long before the tool reports ready again, s


class ReadyDebounce:
    """The tool's readiness (every input present and fresh: the operator's "go" for the human) from the
    twist step's ``waiting``: not ready at once when an input is missing or stale; ready only once every
    input has been present for ``hold_s`` (no flapping on an input that comes and goes). It stays ready
    while nothing is missing."""

    def __init__(self, hold_s: float = READY_HOLD_S) -> None:
        self.hold_s = float(hold_s)
        self.ready: bool | None = None        # None before the first update
        self.ready_since: float | None = None  # since when nothing has been missing

    def update(self, waiting: str, now: float) -> bool | None:
        """The new readiness at ``now`` if it changed (the first update always reports), else None."""
        if waiting:
            self.ready_since = None
            ready = False
        else:
            self.ready_since = now if self.ready_since is None else self.ready_since
            ready = bool(self.ready) or now - self.ready_since >= self.hold_s
        if ready == self.ready:
            return None
        self.ready = ready
        return ready


TIMER_CYCLE_FRACTION = 0.9   # of a timer period: a cycle at least this old lets the timer run one


def timer_cycle_due(now: float, last_cycle_s: float, rate_hz: float) -> bool:
    """A node that cycles on its inputs (an EE pose, a hand sample) and on a ``rate_hz`` timer: the timer
    runs a cycle only when the last one is ``TIMER_CYCLE_FRACTION`` of a period old, so the output keeps
    at least ``rate_hz`` without doubling the work while inputs drive it (0.9, not 1: a timer firing a
    little early still cycles)."""
    return now - last_cycle_s >= TIMER_CYCLE_FRACTION / rate_hz


NO_TARGET = "no allowed target under the most likely hypothesis"
SAFETY_HELD_TIMEOUT_S = 0.5   # s, an older safety verdict counts as no hold (held-goal set-aside)
AT_GOAL_M = 0.03              # m, within this of a goal pose the arm is there, not on its way (the authors' switch radius)
# Reasons of a twist towards (and, once there, a zero twist at) the waiting pose; target_wp is -1.
RETREAT = "retreat"   # "retreat: <why the robot waits>"
HOME = "home"         # "home: every robot goal done"


class TwistStep:
    """The QMDP twist with its gates: zero while stopped, while any input is missing/stale/invalid,
    and when the twist would have no target; the status always says what the twist does.

    With ``retreat`` the arm goes to the waiting pose (``home_pose``, or the first EE pose received) when it
    has nothing to do: ``waiting`` whenever it waits (nothing possible, only the WP the human works on,
    every possible goal next to the hand), ``done`` once every robot goal is done. The stop step releases
    the matching stops (``StopStepParams.release``), so the arm can move there. Reasons "retreat: ..." and
    "home: ...", target_wp -1; zero once the arm is at the pose."""

    def __init__(self, params: TwistStepParams) -> None:
        self.params = params
        self.policy = TwistPolicy(params.policy)
        self.ee: Stamped[tuple[FloatArray, FloatArray]] = Stamped(params.ee_pose_timeout_s)
        self.goal_poses: Stamped[GoalPoses] = Stamped(None)
        self.goals: Stamped[tuple[int, ...]] = Stamped(params.goals_timeout_s)
        self.stop: Stamped[tuple[bool, str]] = Stamped(params.stop_timeout_s)
        self.belief: Stamped[FloatArray] = Stamped(params.belief_timeout_s)
        self.belief_seq = 0
        self.hand: Stamped[FloatArray] = Stamped(params.hand_timeout_s)
        self.human_constraint: tuple[int, ...] = ()   # possible WPs under an open human constraint
        self.all_done = False
        pose = params.policy.home_pose
        self.home: tuple[FloatArray, FloatArray] | None = (
            (np.array(pose[:3]), np.array(pose[3:]) / np.linalg.norm(pose[3:])) if pose else None)
        self.notice = ""                    # to log once: the hand went stale / came back (human-aware choice)
        self.info = ""                      # to log as information: a goal set aside (held-goal set-aside)
        self._hand_usable: bool | None = None
        # Held-goal set-aside: the safety layer's last hold flag, the goal the arm was held on the way to and since
        # when, and the goals set aside until a time.
        self.safety_held: Stamped[bool] = Stamped(SAFETY_HELD_TIMEOUT_S)
        self._held_target, self._held_since = -1, 0.0
        self.set_aside: dict[int, float] = {}
        # The last policy result and what it was computed from: the EE pose by value, the belief and the goal
        # poses by identity (each message makes new arrays), the possible goals by value, and with human_aware the
        # hand (by identity) and the open human constraints (by value). An EE pose that
        # repeats the last one (the arm standing still) between two beliefs reuses it: the policy is a pure
        # function of these inputs, so the twist is the same; every gate above is still evaluated each cycle.
        self._last_policy: tuple[tuple[bytes, FloatArray, tuple[int, ...], GoalPoses, FloatArray | None, tuple[int, ...]],
                                 TwistResult] | None = None

    def ee_pose(self, now: float, xyz: ArrayLike, quat: ArrayLike) -> str:
        value, why = _attempt("robot/ee_pose", lambda: validation.pose("robot/ee_pose", xyz, quat))
        if value is not None:
            self.ee.set(value, now)
            if self.home is None:
                self.home = (value[0].copy(), value[1].copy())   # home_pose []: where the arm started
        return why

    def hand_in(self, now: float, xyz: ArrayLike) -> str:
        """A tracked hand sample (robot_base, m), for the human-aware goal choice."""
        value, why = _attempt("human/hand_pose", lambda: validation.position("hand position", xyz))
        if value is not None:
            self.hand.set(value, now)
        return why

    def goal_poses_in(self, now: float, poses: GoalPoses) -> str:
        def parse() -> GoalPoses:
            return [validation.poses(f"robot goal poses[{i}]", xyz, q, allow_empty=True) for i, (xyz, q) in enumerate(poses)]

        value, why = _attempt("workpieces/robot_goal_poses", parse)
        current = self.goal_poses.value
        if value is not None and current is not None and len(value) != len(current):
            # As for workpieces/poses: the WPs of a session do not change in number (taking another number of
            # arrays would make every later belief the wrong length for the goal poses: the twist would stay zero).
            return (f"ignoring workpieces/robot_goal_poses: {len(value)} arrays, but this session has {len(current)} WPs: "
                    "keeping the current ones")
        if value is not None:
            self.goal_poses.set(value, now)
        return why

    def goals_in(self, now: float, possible: Sequence[int], constraints: ArrayLike | None = None,
                 all_done: bool = False) -> str:
        """Algorithm I's possible goals, with the current TPC per WP (for the human-aware choice's priority of
        open human constraints) and whether every robot goal is done (for the retreat home)."""
        self.goals.set(tuple(int(j) for j in possible), now)
        codes = None if constraints is None else np.asarray(constraints)
        self.human_constraint = () if codes is None else tuple(
            j for j in self.goals.value or () if 0 <= j < codes.size and codes[j] == validation.HUMAN_CONSTRAINT)
        self.all_done = bool(all_done)
        return ""

    def stop_in(self, now: float, stop: bool, reason: str = "") -> str:
        self.stop.set((bool(stop), str(reason)), now)
        return ""

    def safety_in(self, now: float, held: bool) -> str:
        """The safety layer's verdict on the last twist: ``held`` = it let the arm no motion because of the body
        (a protective stop, a PFL cap or the clamping guard at zero), not because of a stale input."""
        self.safety_held.set(bool(held), now)
        return ""

    def _possible_now(self, now: float) -> tuple[int, ...]:
        """The possible goals less those set aside (all of them when that would leave none)."""
        goals = self.goals.value or ()
        if not self.set_aside:
            return goals
        self.set_aside = {j: until for j, until in self.set_aside.items() if until > now and j in goals}
        kept = tuple(j for j in goals if j not in self.set_aside)
        return kept or goals

    def _track_hold(self, now: float, out: TwistOut, goals: tuple[int, ...]) -> None:
        """Held-goal set-aside: count how long the safety layer holds the arm on its way to ``out``'s target
        (farther than AT_GOAL_M from its nearest goal pose) and set it aside once that reaches held_switch_s."""
        switch = self.params.policy.held_switch_s
        if switch <= 0:
            return
        held = bool(self.safety_held.value) and not self.safety_held.problem("safety status", now)
        target = out.target_wp if not out.zero else -1
        if held and target >= 0 and self.ee.value is not None and self.goal_poses.value is not None:
            xyz = self.goal_poses.value[target][0]
            far = xyz.shape[0] > 0 and float(np.min(np.linalg.norm(xyz - self.ee.value[0], axis=1))) > AT_GOAL_M
        else:
            far = False
        if not far:
            self._held_target = -1
            return
        if self._held_target != target:
            self._held_target, self._held_since = target, now
            return
        if now - self._held_since >= switch and any(j != target and j not in self.set_aside for j in goals):
            self.set_aside[target] = now + self.params.policy.held_avoid_s
            self.info = (f"WP {target} set aside for {self.params.policy.held_avoid_s:g} s: the safety layer held the "
                           f"arm {now - self._held_since:.1f} s on its way there; another goal is possible")
            self._held_target = -1

    def belief_in(self, now: float, probabilities: ArrayLike, seq: int = 0) -> str:
        value, why = _attempt("human/goal_belief", lambda: validation.probabilities(probabilities))
        if value is not None:
            self.belief.set(value, now)
            self.belief_seq = int(seq)
        return why

    def cycle(self, now: float) -> tuple[TwistOut, str]:
        """The twist at ``now`` and an error to log ('' if none)."""
        reason = (self.ee.problem("robot/ee_pose", now) or self.goal_poses.problem("robot goal poses", now)
                  or self.goals.problem("possible robot goals", now) or self.belief.problem("human goal belief", now)
                  or self.stop.problem("robot stop", now))
        seq = self.belief_seq
        if reason:
            return TwistOut(np.zeros(6), -1, True, reason, seq, waiting=reason), ""
        assert self.stop.value is not None and self.ee.value is not None and self.goal_poses.value is not None
        assert self.belief.value is not None and self.goals.value is not None
        if self.stop.value[0]:
            return TwistOut(np.zeros(6), -1, True, f"stopped: {self.stop.value[1]}", seq), ""
        retreat = self.params.policy.retreat
        if not self.goals.value and retreat is not Retreat.OFF:
            if self.all_done:
                return self._to_home(f"{HOME}: every robot goal done", seq), ""
            if retreat is Retreat.WAITING:
                return self._to_home(f"{RETREAT}: no possible robot goal", seq), ""
        xyz, quat = self.ee.value
        hand = self._usable_hand(now)
        goals = self._possible_now(now)
        key = (xyz.tobytes() + quat.tobytes(), self.belief.value, goals, self.goal_poses.value, hand,
               self.human_constraint)
        last = self._last_policy
        if (last is not None and last[0][0] == key[0] and last[0][1] is key[1] and last[0][2] == key[2]
                and last[0][3] is key[3] and last[0][4] is key[4] and last[0][5] == key[5]):
            result = replace(last[1], twist=last[1].twist.copy())   # no array shared between two outputs
        else:
            try:
                result = self.policy.compute(xyz, quat, self.belief.value, goals, self.goal_poses.value,
                                             hand, self.human_constraint)
            except InputError as exc:
                self._last_policy = None
                reason = f"invalid input: {exc}"
                return TwistOut(np.zeros(6), -1, True, reason, seq), reason
            self._last_policy = (key, result)
        if result.target_wp >= 0:
            out = TwistOut(result.twist, result.target_wp, False, "", seq)
            self._track_hold(now, out, goals)
            return out, ""
        if result.wait:
            if retreat is Retreat.WAITING:
                return self._to_home(f"{RETREAT}: {result.wait}", seq), ""
            return TwistOut(np.zeros(6), -1, True, result.wait, seq), ""
        # Hold only while the most likely hypothesis is believed (P >= commit_max_probability): a human
        # whose WP is merely the least unlikely one (e.g. resting at home) must not hold the robot for ever.
        # With retreat "waiting" a believed hypothesis without a target always waits (the stop no longer holds the arm).
        believed = float(np.max(self.belief.value)) >= self.params.policy.commit_max_probability
        holds = self.params.policy.hold_without_target or retreat is Retreat.WAITING
        if (holds and believed) or result.heading_wp < 0 or not np.any(result.twist):
            if retreat is Retreat.WAITING:
                return self._to_home(f"{RETREAT}: {NO_TARGET}", seq), ""
            return TwistOut(np.zeros(6), -1, True, NO_TARGET, seq), ""
        # The paper's formula: the other hypotheses still pull towards their target; say which.
        out = TwistOut(result.twist, result.heading_wp, False, "", seq)
        self._track_hold(now, out, goals)
        return out, ""

    def _to_home(self, reason: str, seq: int) -> TwistOut:
        """Towards the waiting pose (zero once there); the reason says why the robot waits."""
        assert self.ee.value is not None
        if self.home is None:
            return TwistOut(np.zeros(6), -1, True, reason, seq)
        twist = self.policy.home_twist(self.ee.value[0], self.ee.value[1], *self.home)
        return TwistOut(twist, -1, not np.any(twist), reason, seq)

    def _usable_hand(self, now: float) -> FloatArray | None:
        """The hand for the human-aware choice: None without human_aware, or when it is missing or stale (then
        the paper's choice; the change is noted once in ``notice``)."""
        if not self.params.policy.human_aware:
            return None
        problem = self.hand.problem("human/hand_pose", now)
        usable = not problem
        if usable != self._hand_usable and (self._hand_usable is not None or not usable):
            self.notice = ("human-aware goal choice on again: the hand is fresh" if usable else
                           f"human-aware goal choice off until the hand is fresh ({problem}): the paper's cheapest goal")
        self._hand_usable = usable
        return self.hand.value if usable else None


# --- the whole tool --------------------------------------------------------------------------


@dataclass(frozen=True)
class ToolParams:
    prediction: PredictionParams = field(default_factory=PredictionParams)
    hand_time_source: str = "receipt"
    goal: GoalStepParams = field(default_factory=GoalStepParams)
    stop: StopStepParams = field(default_factory=StopStepParams)
    twist: TwistStepParams = field(default_factory=TwistStepParams)

    def __post_init__(self) -> None:
        # The stop releases exactly the stops after which robot_twist retreats: one setting, robot_twist's.
        if self.stop.release is not self.twist.policy.retreat:
            object.__setattr__(self, "stop", replace(self.stop, release=self.twist.policy.retreat))

    @classmethod
    def from_config(cls, config: dict[str, Any]) -> ToolParams:
        """From a tool.yaml-shaped mapping (blocks per node, ``probability_threshold`` at the top);
        unknown keys are an error naming them."""
        def build(kind: type[T], block: dict[str, Any], where: str, skip: tuple[str, ...] = ()) -> T:
            names = {f for f in kind.__dataclass_fields__}  # type: ignore[attr-defined]
            unknown = sorted(set(block) - names - set(skip))
            if unknown:
                raise ValueError(f"{where}: unknown parameter(s) {unknown}")
            return kind(**{k: v for k, v in block.items() if k in names})

        threshold = validation.probability_threshold(config.get("probability_threshold", validation.DEFAULT_PROBABILITY_THRESHOLD))
        pred = dict(config.get("human_goal_prediction") or {})
        hand_time_source = str(pred.pop("hand_time_source", "receipt"))
        for key in ("restart_warmup_s", "restart_warmup_max_s"):
            pred.pop(key, None)   # the four-node prediction's respawn warm-up (a node concern)
        goal = dict(config.get("robot_goal") or {})
        stop = dict(config.get("robot_stop") or {})
        twist = dict(config.get("robot_twist") or {})
        timeouts = ("ee_pose_timeout_s", "belief_timeout_s", "goals_timeout_s", "stop_timeout_s", "hand_timeout_s")
        policy = build(PolicyParams, {k: v for k, v in twist.items() if k not in timeouts + ("rate_hz",)}, "robot_twist")
        return cls(
            prediction=build(PredictionParams, pred, "human_goal_prediction"),
            hand_time_source=hand_time_source,
            goal=GoalStepParams(
                build(RobotGoalParams, {**{k: v for k, v in goal.items() if k not in ("rate_hz",) + GOAL_STEP_KEYS},
                                        "probability_threshold": threshold}, "robot_goal"),
                **_goal_step_values(goal)),
            stop=StopStepParams(threshold, float(stop.get("belief_timeout_s", 0.5)), float(stop.get("goals_timeout_s", 0.5)),
                                StopRule(str(stop.get("rule", StopRule.THRESHOLD.value))), release=policy.retreat),
            twist=TwistStepParams(policy, **{k: float(twist[k]) for k in timeouts if k in twist}),
        )


@dataclass
class ToolInputs:
    """What arrived since the previous step, all at ``now`` (hand samples may carry tracker stamps)."""

    workpieces_xyz: FloatArray | None = None
    workpieces_yaw: FloatArray | None = None   # (N,) rad, with workpieces_xyz
    goal_poses: GoalPoses | None = None
    constraints: ArrayLike | None = None
    min_task_time_s: ArrayLike | None = None
    goal_done: list[int] = field(default_factory=list)
    task_done: list[int] = field(default_factory=list)   # human/task_done (used with accept_task_done)
    hands: list[tuple[FloatArray, float | None]] = field(default_factory=list)   # (xyz, stamp or None)
    ee_pose: tuple[FloatArray, FloatArray] | None = None
    safety_held: bool | None = None   # the safety layer held the last twist (body rules); None = no verdict came


@dataclass(frozen=True)
class ToolOutputs:
    beliefs: list[BeliefOut]
    goals: GoalsOut | None
    stop: StopOut
    twist: TwistOut
    errors: list[str]            # refused inputs and violations, to log (rate-limited by the caller)
    goal_done_recorded: list[int]
    infos: list[str] = field(default_factory=list)   # what the tool chose that a log should say (a goal set aside)


class ToolCore:
    """The four steps wired as the paper's graph, in one process and one call per cycle.

    Order inside ``step`` follows the data: inputs -> prediction (each hand sample) -> Algorithm I ->
    stop -> twist, all at the same ``now``; so a lockstep run sees no transport delay, and the live
    graph differs from it by at most one cycle of each node."""

    def __init__(self, params: ToolParams) -> None:
        self.params = params
        self.prediction = PredictionStep(params.prediction, params.hand_time_source)
        self.goal = GoalStep(params.goal)
        self.stop = StopStep(params.stop)
        self.twist = TwistStep(params.twist)
        self.last_stop = StopOut(True, "no cycle yet")
        self.last_twist = TwistOut(np.zeros(6), -1, True, "no cycle yet", 0)

    def step(self, now: float, inputs: ToolInputs | None = None, full: bool = True, twist: bool = True) -> ToolOutputs:
        """Apply ``inputs`` (arrived at ``now``) and run the cycle. ``full=False`` runs prediction and the
        twist only (what a new hand sample or EE pose triggers between two Algorithm I cycles); Algorithm I
        and stop then keep their last outputs (``goals`` is None, ``stop`` the last decision).
        ``twist=False`` skips the twist (``twist`` is then the last one computed), for a cycle that only
        needs Algorithm I and stop because a fresh twist was just computed."""
        inputs = inputs or ToolInputs()
        errors: list[str] = []
        infos: list[str] = []

        def note(why: str) -> None:
            if why:
                errors.append(why)

        if inputs.workpieces_xyz is not None:
            note(self.prediction.workpieces(inputs.workpieces_xyz, inputs.workpieces_yaw))
        if inputs.goal_poses is not None:
            note(self.twist.goal_poses_in(now, inputs.goal_poses))
        if inputs.constraints is not None:
            note(self.goal.constraints(inputs.constraints))
        if inputs.min_task_time_s is not None:
            note(self.goal.min_task_time(inputs.min_task_time_s))
        recorded = []
        for wp in inputs.goal_done:
            result = self.goal.goal_done(wp)
            note(result.error)
            if result.accepted:
                recorded.append(int(wp))
        for wp in inputs.task_done:
            note(self.goal.task_done(wp))
        if inputs.ee_pose is not None:
            note(self.twist.ee_pose(now, *inputs.ee_pose))
        if inputs.safety_held is not None:
            note(self.twist.safety_in(now, inputs.safety_held))
        beliefs = []
        for xyz, stamp in inputs.hands:
            self.twist.hand_in(now, xyz)
            belief, why = self.prediction.hand(now, xyz, stamp)
            note(why)
            if belief is not None:
                beliefs.append(belief)
                self.feed_belief(now, belief)
        goals = None
        if full:
            goals = self.goal.cycle(now)
            if goals is not None:
                self.stop.goals_in(now, goals.possible, goals.all_done)
                self.twist.goals_in(now, goals.possible, goals.constraints, goals.all_done)
            self.last_stop = self.stop.cycle(now)
            self.twist.stop_in(now, self.last_stop.stop, self.last_stop.reason)
        stop = self.last_stop
        if twist:
            self.last_twist, why = self.twist.cycle(now)
            note(why)
            note(self.twist.notice)
            self.twist.notice = ""
            if self.twist.info:
                infos.append(self.twist.info)
                self.twist.info = ""
        return ToolOutputs(beliefs, goals, stop, self.last_twist, errors, recorded, infos)

    def feed_belief(self, now: float, belief: BeliefOut) -> None:
        self.goal.belief_in(now, belief.probabilities)
        self.stop.belief_in(now, belief.probabilities)
        self.twist.belief_in(now, belief.probabilities, belief.hand_seq)
