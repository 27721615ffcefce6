"""The study's measures (seed paper Section 5.3): one definition, the same for both algorithms and for
every path (session_monitor live, the lockstep runner), computed from a `Timeline` of what the human and
the robot did. Nothing here reads `/robot/stop` (Algorithm 2 has none) or the tool's internal state.

The trial runs from ``start_s`` (the operator's go: `/tool/ready` in the live station, t = 0 in lockstep) to
``end_s`` = the moment both agents are done (the later of the last human task completion and the last robot
goal_done), or ``now`` for an unfinished trial. Total time = end_s - start_s.

* **Robot task on a WP** ("take WP photo") = [goal_done - photo_hold_s, goal_done]: the hold the robot action
  module makes before it reports the goal (robot_sim ``hold_s``, 1 s).
* **Robot busy** = moving (EE linear speed >= ``moving_linear_mps`` or angular speed >= ``moving_angular_radps``
  between two consecutive EE samples at most ``max_sample_gap_s`` apart) or performing a robot task, up to its
  last goal_done. **Robot idle** = total - busy: waiting (zero twist, stopped, held), and everything after its
  last task (finished before the human; moving then performs no task). From the robot's own motion and
  task record, so the tool's stop and the baseline's zero twist count alike.
* **Human idle** = [start, first reach to a WP] (not started: the participant's reaction after the go; it
  counts because the human performs no task then, and it is the same participant model under both
  algorithms, so it cannot favour either) + every wait ([wait_started, next reach to a WP]) + every
  give-way ([reach_abandoned, next reach to a WP]: the human withdrew because the robot was on the WP) +
  [last human task completed, end] (done while the robot still works). Reaching and working are busy.
* **Hand-EE distance**: at each hand sample, the distance to the latest EE position no older than
  ``ee_timeout_s``, over [start, end]; mean and minimum, from the simulator's noise-free hand (ground
  truth: the hand closest to the robot base, the tracker's own rule, on the true skeleton) and, for
  comparison, from the tracked hand (`/human/hand_pose`).
* **Precedence violation** on a WP: robot constraint - the robot task starts before the human task there is
  completed (or without it); human constraint - the human task starts before the robot's goal_done there
  (or without it). Free WPs have none.
* **Simultaneous work on one WP**: the human task interval [task_started, task_completed] and the robot task
  interval on the same WP overlap; counted per WP, and the overlap in seconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, quat_angle
from hrc_tool.human.skeleton import JOINT_INDEX, nearest_hand

REACH_STARTED, REACH_ABANDONED, TASK_STARTED, TASK_COMPLETED, WAIT_STARTED, FINISHED = (
    "reach_started", "reach_abandoned", "task_started", "task_completed", "wait_started", "finished")
HUMAN_EVENTS = (REACH_STARTED, REACH_ABANDONED, TASK_STARTED, TASK_COMPLETED, WAIT_STARTED, FINISHED)


@dataclass(frozen=True)
class MeasureParams:
    photo_hold_s: float = 1.0            # s, the robot task's duration before goal_done (robot_sim hold_s)
    moving_linear_mps: float = 0.005     # m/s, EE speed from which the robot counts as moving
    moving_angular_radps: float = 0.02   # rad/s
    max_sample_gap_s: float = 0.5        # s, EE samples further apart: no evidence of motion in between
    ee_timeout_s: float = 0.5            # s, hand-EE distance only against an EE sample this recent

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value}")


@dataclass(frozen=True)
class Interval:
    agent: str      # "human" or "robot"
    kind: str       # human: task, wait, gave_way, not_started, finished_early; robot: task, moving, idle, finished_early
    wp: int         # WP index, -1 when not about a WP
    start_s: float  # relative to the trial start
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class Timeline:
    """What happened in one trial, absolute times on one clock (s). Samples are sorted by time.

    human_events: (t, kind, wp) of HUMAN_EVENTS; wp = the reach's target (-1 home) for reach_started.
    robot_done: (wp, t) of each goal_done (the first one per WP counts).
    ee_t_s (k,), ee_xyz (k, 3), ee_quat (k, 4): robot EE samples.
    hand_true_*, hand_tracked_*: hand samples (t (m,), xyz (m, 3)), noise-free and tracked.
    """

    n_wp: int
    constraints: tuple[int, ...]
    start_s: float
    human_events: tuple[tuple[float, str, int], ...]
    robot_done: tuple[tuple[int, float], ...]
    ee_t_s: FloatArray
    ee_xyz: FloatArray
    ee_quat: FloatArray
    hand_true_t_s: FloatArray
    hand_true_xyz: FloatArray
    hand_tracked_t_s: FloatArray
    hand_tracked_xyz: FloatArray


@dataclass(frozen=True)
class TrialMeasures:
    complete: bool
    total_s: float
    robot_idle_s: float
    robot_idle_pct: float
    human_idle_s: float
    human_idle_pct: float
    robot_moving_s: float                 # moving, up to its last task (part of busy)
    robot_task_s: float                   # performing its tasks (photo holds)
    hand_ee_true_mean_m: float | None     # noise-free hand (ground truth)
    hand_ee_true_min_m: float | None
    n_true_samples: int
    hand_ee_tracked_mean_m: float | None  # tracked hand, for comparison
    hand_ee_tracked_min_m: float | None
    n_tracked_samples: int
    precedence_violations: int
    precedence_violation_wps: tuple[int, ...]
    simultaneous_work_wps: tuple[int, ...]
    simultaneous_work_s: float

    @property
    def simultaneous_work(self) -> int:
        return len(self.simultaneous_work_wps)


def union_length(intervals: Sequence[tuple[float, float]]) -> float:
    """Total length of the union of intervals (a, b), a <= b."""
    total, end = 0.0, -np.inf
    for a, b in sorted(intervals):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def merged(intervals: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[tuple[float, float]] = []
    for a, b in sorted(intervals):
        if b <= a:
            continue
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def moving_intervals(t_s: ArrayLike, xyz: ArrayLike, quat: ArrayLike, params: MeasureParams) -> list[tuple[float, float]]:
    """Intervals between consecutive EE samples in which the EE moved at least at the moving speeds."""
    t = np.asarray(t_s, dtype=float)
    if t.size < 2:
        return []
    p, q = np.asarray(xyz, dtype=float), np.asarray(quat, dtype=float)
    dt = np.diff(t)
    ok = (dt > 0) & (dt <= params.max_sample_gap_s)
    safe = np.where(ok, dt, 1.0)
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / safe
    w = quat_angle(q[1:], q[:-1]) / safe
    moving = ok & ((v >= params.moving_linear_mps) | (w >= params.moving_angular_radps))
    return merged([(float(t[i]), float(t[i + 1])) for i in np.flatnonzero(moving)])


def hand_ee_distances(hand_t_s: ArrayLike, hand_xyz: ArrayLike, ee_t_s: ArrayLike, ee_xyz: ArrayLike,
                      ee_timeout_s: float, start_s: float, end_s: float) -> FloatArray:
    """Per hand sample in [start_s, end_s]: distance (m) to the latest EE sample at or before it, if that
    is at most ee_timeout_s old (else the sample is not counted)."""
    ht, et = np.asarray(hand_t_s, dtype=float), np.asarray(ee_t_s, dtype=float)
    if ht.size == 0 or et.size == 0:
        return np.zeros(0)
    hx, ex = np.asarray(hand_xyz, dtype=float).reshape(-1, 3), np.asarray(ee_xyz, dtype=float).reshape(-1, 3)
    k = np.searchsorted(et, ht, side="right") - 1
    use = (k >= 0) & (ht >= start_s) & (ht <= end_s)
    use[use] &= ht[use] - et[k[use]] <= ee_timeout_s
    out: FloatArray = np.linalg.norm(hx[use] - ex[k[use]], axis=1)
    return out


def closest_hand(joints_base: ArrayLike, robot_xyz: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray | None:
    """The hand (of a (15, 3) robot_base skeleton) closest to the robot base: the tracker's rule
    (hrc_tool.human.skeleton.select_closest_hand), here on the noise-free skeleton. None if neither is finite."""
    joints = np.asarray(joints_base, dtype=float)
    hands = {side: joints[JOINT_INDEX[f"{side}_hand"]] for side in ("right", "left")}
    choice = nearest_hand({side: xyz for side, xyz in hands.items() if np.all(np.isfinite(xyz))}, robot_xyz)
    return None if choice is None else hands[choice[0]].copy()


def _stats(d: FloatArray) -> tuple[float | None, float | None, int]:
    return (float(d.mean()), float(d.min()), int(d.size)) if d.size else (None, None, 0)


def evaluate(tl: Timeline, now: float, params: MeasureParams | None = None) -> tuple[TrialMeasures, tuple[Interval, ...]]:
    """The measures of the trial and the intervals behind them (relative times), as of ``now``."""
    params = params or MeasureParams()
    if len(tl.constraints) not in (0, tl.n_wp):
        raise InputError(f"measures: {len(tl.constraints)} constraints for {tl.n_wp} WPs")
    codes = tuple(tl.constraints) or (int(validation.FREE_CONSTRAINT),) * tl.n_wp
    t0 = tl.start_s
    task_start: dict[int, float] = {}
    task_end: dict[int, float] = {}
    for t, kind, wp in tl.human_events:
        if kind == TASK_STARTED:
            task_start.setdefault(wp, t)
        elif kind == TASK_COMPLETED:
            task_end.setdefault(wp, t)
    done: dict[int, float] = {}
    for wp, t in tl.robot_done:
        done.setdefault(wp, t)
    human_complete, robot_complete = len(task_end) == tl.n_wp, len(done) == tl.n_wp
    complete = human_complete and robot_complete
    end = max(max(task_end.values()), max(done.values())) if complete else float(now)
    end = max(end, t0)
    total = end - t0

    def clip(a: float, b: float) -> tuple[float, float]:
        return min(max(a, t0), end), min(max(b, t0), end)

    intervals: list[Interval] = []

    def add(agent: str, kind: str, wp: int, a: float, b: float, into: list[tuple[float, float]] | None = None) -> None:
        a, b = clip(a, b)
        if b > a or kind in ("not_started", "finished_early"):
            intervals.append(Interval(agent, kind, wp, a - t0, b - t0))
            if into is not None:
                into.append((a, b))

    # --- human ---
    human_idle: list[tuple[float, float]] = []
    reaches = sorted(t for t, kind, wp in tl.human_events if kind == REACH_STARTED and wp >= 0)

    def next_reach(t: float) -> float:
        later = [r for r in reaches if r > t]
        return later[0] if later else end

    add("human", "not_started", -1, t0, reaches[0] if reaches else end, human_idle)
    for t, kind, _wp in tl.human_events:
        if kind == WAIT_STARTED:
            add("human", "wait", -1, t, next_reach(t), human_idle)
        elif kind == REACH_ABANDONED:
            add("human", "gave_way", -1, t, next_reach(t), human_idle)
    if human_complete:
        add("human", "finished_early", -1, max(task_end.values()), end, human_idle)
    for wp, a in sorted(task_start.items()):
        add("human", "task", wp, a, task_end.get(wp, end))

    # --- robot ---
    robot_last = max(done.values()) if robot_complete else end
    robot_tasks = {wp: (t - params.photo_hold_s, t) for wp, t in done.items()}
    moving = [(a, min(b, robot_last)) for a, b in moving_intervals(tl.ee_t_s, tl.ee_xyz, tl.ee_quat, params) if a < robot_last]
    busy: list[tuple[float, float]] = []
    for a, b in moving:
        add("robot", "moving", -1, a, b, busy)
    for wp, (a, b) in sorted(robot_tasks.items()):
        add("robot", "task", wp, a, b, busy)
    busy = merged(busy)
    cursor = t0
    for a, b in busy:   # the gaps before the last task: the robot waits
        add("robot", "idle", -1, cursor, a)
        cursor = b
    add("robot", "idle", -1, cursor, robot_last)
    if robot_complete:
        add("robot", "finished_early", -1, robot_last, end)
    robot_busy = union_length(busy)

    # --- constraints and same-WP work ---
    violations = []
    for wp in range(tl.n_wp):
        if codes[wp] == validation.ROBOT_CONSTRAINT and wp in robot_tasks:
            if wp not in task_end or robot_tasks[wp][0] < task_end[wp]:
                violations.append(wp)
        if codes[wp] == validation.HUMAN_CONSTRAINT and wp in task_start:
            if wp not in done or task_start[wp] < done[wp]:
                violations.append(wp)
    overlap_wps, overlap_s = [], 0.0
    for wp, (ra, rb) in robot_tasks.items():
        if wp in task_start:
            ha, hb = task_start[wp], task_end.get(wp, end)
            o = min(rb, hb) - max(ra, ha)
            if o > 0:
                overlap_wps.append(wp)
                overlap_s += o

    # --- distances ---
    true_d = hand_ee_distances(tl.hand_true_t_s, tl.hand_true_xyz, tl.ee_t_s, tl.ee_xyz, params.ee_timeout_s, t0, end)
    tracked_d = hand_ee_distances(tl.hand_tracked_t_s, tl.hand_tracked_xyz, tl.ee_t_s, tl.ee_xyz, params.ee_timeout_s,
                                  t0, end)
    h_idle = union_length(human_idle)
    r_idle = max(total - robot_busy, 0.0)

    def pct(x: float) -> float:
        return 100.0 * x / total if total > 0 else 0.0

    measures = TrialMeasures(
        complete=complete, total_s=total, robot_idle_s=r_idle, robot_idle_pct=pct(r_idle), human_idle_s=h_idle,
        human_idle_pct=pct(h_idle), robot_moving_s=union_length(moving),
        robot_task_s=union_length([clip(a, b) for a, b in robot_tasks.values()]),
        hand_ee_true_mean_m=_stats(true_d)[0], hand_ee_true_min_m=_stats(true_d)[1], n_true_samples=_stats(true_d)[2],
        hand_ee_tracked_mean_m=_stats(tracked_d)[0], hand_ee_tracked_min_m=_stats(tracked_d)[1],
        n_tracked_samples=_stats(tracked_d)[2],
        precedence_violations=len(violations), precedence_violation_wps=tuple(violations),
        simultaneous_work_wps=tuple(sorted(overlap_wps)), simultaneous_work_s=overlap_s,
    )
    return measures, tuple(sorted(intervals, key=lambda iv: (iv.start_s, iv.agent, iv.kind)))
