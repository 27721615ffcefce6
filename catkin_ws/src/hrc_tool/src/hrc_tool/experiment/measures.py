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

Measures of fluency (need the controller's and the safety layer's status, ``Timeline.status``; None without it):

* **Frozen while a goal is open**: robot idle time before its last task (neither moving nor performing a
  task) while the controller names at least one possible goal, split by the first cause in the chain
  stop rule -> photo guard -> policy -> safety layer that holds the arm (``frozen_cause``): ``stop``
  (``/robot/stop`` true), ``photo_guard`` (the EE at a goal pose of a possible WP the photo guard blocks),
  ``policy`` (the twist itself holds: a hold reason such as "no allowed target", or a commanded twist
  below the moving speeds), ``ssm`` (safety reason protective_stop, or scaled to at most
  ``frozen_scale``), ``pfl`` (pfl_limited to at most ``frozen_scale``, or clamp_guard), ``other`` (stale
  inputs, the safety layer without a human or joints, anything else).
* **Frozen while a goal on another WP is open** (``frozen_other_wp_s``): the same, less the time when the one
  possible goal is on the WP the human is at (from its reach_started to that WP until its task_completed there, a
  reach_abandoned or its next reach): the robot must not work there then (no same-WP work), so standing still is
  not a loss of fluency, while a possible goal anywhere else is.
* **Human waits on a human-constraint WP**: what the participant shows (its events): a wait
  [wait_started, next reach_started] counts whole when that reach goes to a human-constraint WP whose
  robot goal_done came during the wait (the human waited for that photo: the participant model only
  waits when no WP is free, and a human-constraint WP is free once its photo is done); a wait that never
  ends (an unfinished trial) counts to ``end`` while a human-constraint WP whose human task is not done
  still has no goal_done. Give-ways are not waits for a photo (the robot was on a free WP).
* **Concurrent activity**: the union of the human's task intervals intersected with the robot working:
  its tasks, and its motion while a possible goal is open and the twist heads for it (no hold reason:
  motion to a waiting pose is not work); without status every motion before its last task counts.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, quat_angle
from hrc_tool.human.skeleton import JOINT_INDEX, nearest_hand

REACH_STARTED, REACH_ABANDONED, TASK_STARTED, TASK_COMPLETED, WAIT_STARTED, FINISHED = (
    "reach_started", "reach_abandoned", "task_started", "task_completed", "wait_started", "finished")
HUMAN_EVENTS = (REACH_STARTED, REACH_ABANDONED, TASK_STARTED, TASK_COMPLETED, WAIT_STARTED, FINISHED)
# Causes of the robot standing still while a goal is open, in the order they are tested (``frozen_cause``).
FROZEN_CAUSES = ("stop", "photo_guard", "policy", "ssm", "pfl", "other")
# Twist status reasons that are not the policy's own hold: an input missing, stale or invalid (the tool's
# Stamped.problem and its refusals, the baseline's waiting texts).
_INPUT_PROBLEM_MARKS = (" stale (", "invalid input", "non-finite", "constraints for")


@dataclass(frozen=True)
class MeasureParams:
    photo_hold_s: float = 1.0            # s, the robot task's duration before goal_done (robot_sim hold_s)
    moving_linear_mps: float = 0.005     # m/s, EE speed from which the robot counts as moving
    moving_angular_radps: float = 0.02   # rad/s
    max_sample_gap_s: float = 0.5        # s, EE samples further apart: no evidence of motion in between
    ee_timeout_s: float = 0.5            # s, hand-EE distance only against an EE sample this recent
    frozen_scale: float = 0.1            # a safety scale at most this holds the arm (SSM or PFL "to ~0")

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


class RobotStatus(NamedTuple):
    """What the controller and the safety layer say from ``t_s`` until the next status (absolute time, s).

    possible: the controller's possible goals (WP indices); stop: /robot/stop; twist_reason: why the twist is
    zero ('' when it moves; robot_twist/status or the baseline's reason); twist_small: the commanded twist
    below the moving speeds; safety_reason: the safety layer's (SafetyReason value, '' without one);
    safety_scale: safe / commanded; photo_blocked: the EE within the photo tolerance of a goal pose of a
    possible, not done WP that the photo guard blocks. A NamedTuple: a timeline's status is plain data."""

    t_s: float
    possible: tuple[int, ...] = ()
    stop: bool = False
    twist_reason: str = ""
    twist_small: bool = False
    safety_reason: str = ""
    safety_scale: float = 1.0
    photo_blocked: bool = False


def twist_hold_cause(reason: str) -> str:
    """'stop', 'other' or 'policy' for a non-empty twist status reason; '' for an empty one (it moves)."""
    if not reason:
        return ""
    if reason.startswith("stopped"):
        return "stop"
    if (reason.startswith("no ") and reason.endswith(" yet")) or any(m in reason for m in _INPUT_PROBLEM_MARKS):
        return "other"
    return "policy"


def frozen_cause(s: RobotStatus, frozen_scale: float) -> str:
    """The cause charged for the robot standing still under status ``s`` (one of FROZEN_CAUSES): the first
    stage of stop rule -> photo guard -> policy -> safety layer that holds the arm. The photo guard comes
    before the policy because at a blocked goal pose the policy has arrived (its twist is small)."""
    held = twist_hold_cause(s.twist_reason)
    if s.stop or held == "stop":
        return "stop"
    if s.photo_blocked:
        return "photo_guard"
    if held == "policy" or (not held and s.twist_small):
        return "policy"
    low = s.safety_scale <= frozen_scale
    # /safety/status names the binding body region after a colon in pfl and hybrid ("protective_stop:trunk")
    reason = s.safety_reason.split(":", 1)[0]
    if reason == "protective_stop" or (reason == "scaled" and low):
        return "ssm"
    if reason == "clamp_guard" or (reason == "pfl_limited" and low):
        return "pfl"
    return "other"


@dataclass(frozen=True)
class ContactMeasures:
    """Contact exposure of one trial (hrc_tool.experiment.safety_measures.ContactExposure): the arm's link
    capsules against the noise-free hands and forearms."""

    min_separation_m: float | None = None       # closest approach, capsule to capsule
    speed_at_min_mps: float | None = None       # the nearest link's faster end, at the closest approach
    region_at_min: str | None = None            # body region there (hand | lower_arm)
    pfl_limit_at_min_mps: float | None = None   # that region's PFL transient speed limit (None: no PFL model)
    max_speed_near_hand_mps: float | None = None   # fastest nearest-link speed while a hand is within near_hand_m
    pfl_exceedances: int | None = None          # episodes: in a region's PFL zone faster than its limit
    pfl_exceedance_s: float | None = None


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
    status: tuple[RobotStatus, ...] = ()   # the controller's and safety layer's status changes (fluency causes)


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
    # Fluency (None: not measured, e.g. a record from before they existed or a log without status).
    frozen_s: float | None = None                 # robot still while a possible goal is open
    frozen_pct: float | None = None
    frozen_by_cause_s: Mapping[str, float] | None = None   # FROZEN_CAUSES -> s
    frozen_other_wp_s: float | None = None        # ... while a possible goal is open on a WP the human is not at
    frozen_other_wp_pct: float | None = None
    human_wait_hc_s: float | None = None          # the human waits for a photo on a human-constraint WP
    human_wait_hc_pct: float | None = None
    concurrent_s: float | None = None             # both working
    concurrent_pct: float | None = None
    contact: ContactMeasures = field(default_factory=ContactMeasures)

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


def intersection(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The intersection of two unions of intervals, merged."""
    ma, mb = merged(a), merged(b)
    out, i, j = [], 0, 0
    while i < len(ma) and j < len(mb):
        lo, hi = max(ma[i][0], mb[j][0]), min(ma[i][1], mb[j][1])
        if hi > lo:
            out.append((lo, hi))
        if ma[i][1] < mb[j][1]:
            i += 1
        else:
            j += 1
    return out


def status_segments(status: Sequence[RobotStatus], end_s: float) -> list[tuple[float, float, RobotStatus]]:
    """Each status from its time until the next one's (the last until ``end_s``); empty segments dropped."""
    out = []
    for k, st in enumerate(status):
        b = status[k + 1].t_s if k + 1 < len(status) else end_s
        if b > st.t_s:
            out.append((st.t_s, b, st))
    return out


def human_at_wp(events: Sequence[tuple[float, str, int]], end: float) -> dict[int, list[tuple[float, float]]]:
    """Per WP, the intervals the human is at it: from a reach_started to it until the task_completed there, a
    reach_abandoned or the next reach_started (whichever comes first; ``end`` if none)."""
    out: dict[int, list[tuple[float, float]]] = {}
    current: tuple[int, float] | None = None
    for t, kind, wp in sorted(events, key=lambda e: e[0]):
        if current is not None and kind in (REACH_STARTED, REACH_ABANDONED, TASK_COMPLETED, FINISHED):
            out.setdefault(current[0], []).append((current[1], t))
            current = None
        if kind == REACH_STARTED and wp >= 0:
            current = (wp, t)
    if current is not None:
        out.setdefault(current[0], []).append((current[1], end))
    return {wp: merged(iv) for wp, iv in out.items()}


def human_wait_hc(tl: Timeline, codes: Sequence[int], done: Mapping[int, float], task_end: Mapping[int, float],
                  end: float) -> list[tuple[float, float]]:
    """The human's waits for a photo on a human-constraint WP (module docstring), absolute times."""
    events = sorted(tl.human_events, key=lambda e: e[0])
    out = []
    for k, (t, kind, _wp) in enumerate(events):
        if kind != WAIT_STARTED:
            continue
        reach = next(((te, wp) for te, kd, wp in events[k + 1:] if kd == REACH_STARTED and wp >= 0 and te >= t), None)
        if reach is None:
            pending = [j for j in range(tl.n_wp) if codes[j] == validation.HUMAN_CONSTRAINT and j not in task_end
                       and not (j in done and done[j] <= end)]
            if pending:
                out.append((t, end))
        elif codes[reach[1]] == validation.HUMAN_CONSTRAINT and reach[1] in done and t < done[reach[1]] <= reach[0]:
            out.append((t, reach[0]))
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


def _gaps(busy: Sequence[tuple[float, float]], a: float, b: float) -> list[tuple[float, float]]:
    """[a, b] minus the merged intervals ``busy``."""
    out, cursor = [], a
    for lo, hi in merged(busy):
        if lo > cursor:
            out.append((cursor, min(lo, b)))
        cursor = max(cursor, hi)
    if b > cursor:
        out.append((cursor, b))
    return out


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

    # --- fluency ---
    frozen: float | None = None
    frozen_other: float | None = None
    by_cause: dict[str, float] | None = None
    tasks = [clip(a, b) for a, b in robot_tasks.values()]
    if tl.status:
        segments = [(a, b, st) for a, b, st in status_segments(tl.status, robot_last) if st.possible]
        still = [(a, b) for a, b in (clip(a, b) for a, b in _gaps(busy, t0, robot_last)) if b > a]
        by_cause = dict.fromkeys(FROZEN_CAUSES, 0.0)
        at_wp = human_at_wp(tl.human_events, end)
        frozen_other = 0.0
        for a, b, st in segments:
            held = intersection(still, [(a, b)])
            by_cause[frozen_cause(st, params.frozen_scale)] += union_length(held)
            own = intersection(held, at_wp.get(st.possible[0], [])) if len(st.possible) == 1 else []
            frozen_other += union_length(held) - union_length(own)
        frozen = sum(by_cause.values())
        heading = [(a, b) for a, b, st in segments if not twist_hold_cause(st.twist_reason)]
        working = tasks + intersection(moving, heading)
    else:
        working = tasks + moving
    human_tasks = [clip(a, task_end.get(wp, end)) for wp, a in task_start.items()]
    concurrent = union_length(intersection(human_tasks, working))
    waits = union_length([clip(a, b) for a, b in human_wait_hc(tl, codes, done, task_end, end)])

    measures = TrialMeasures(
        complete=complete, total_s=total, robot_idle_s=r_idle, robot_idle_pct=pct(r_idle), human_idle_s=h_idle,
        human_idle_pct=pct(h_idle), robot_moving_s=union_length(moving),
        robot_task_s=union_length([clip(a, b) for a, b in robot_tasks.values()]),
        hand_ee_true_mean_m=_stats(true_d)[0], hand_ee_true_min_m=_stats(true_d)[1], n_true_samples=_stats(true_d)[2],
        hand_ee_tracked_mean_m=_stats(tracked_d)[0], hand_ee_tracked_min_m=_stats(tracked_d)[1],
        n_tracked_samples=_stats(tracked_d)[2],
        precedence_violations=len(violations), precedence_violation_wps=tuple(violations),
        simultaneous_work_wps=tuple(sorted(overlap_wps)), simultaneous_work_s=overlap_s,
        frozen_s=frozen, frozen_pct=None if frozen is None else pct(frozen), frozen_by_cause_s=by_cause,
        frozen_other_wp_s=frozen_other, frozen_other_wp_pct=None if frozen_other is None else pct(frozen_other),
        human_wait_hc_s=waits, human_wait_hc_pct=pct(waits), concurrent_s=concurrent, concurrent_pct=pct(concurrent),
    )
    return measures, tuple(sorted(intervals, key=lambda iv: (iv.start_s, iv.agent, iv.kind)))
