"""Session log of one collaborative run: who did what when, and the study's measures.

ROS-free: every input carries its time `now` (s, any clock, non-decreasing per input). The
session_monitor node feeds it from topics; the lockstep runner feeds it in lockstep. The log only
collects; every figure is defined once in hrc_tool.experiment.measures (robot idle from the robot's own
motion and task record, human idle, hand-EE distances from the true and the tracked hand, precedence
violations, simultaneous work on one WP, the measures of fluency), so both algorithms and both paths are
measured alike. `/robot/stop` is kept as information (``robot_stopped_s``: the tool's stop; Algorithm 2 has
none) and, with the controller's and the safety layer's status (``status``), as one cause of the robot standing
still while a goal is open. The arm's joints and the noise-free skeleton (``arm``, ``body``) give the contact
exposure (hrc_tool.experiment.safety_measures.ContactExposure).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_tool.experiment.measures import (
    HUMAN_EVENTS,
    TASK_COMPLETED,
    TASK_STARTED,
    WAIT_STARTED,
    Interval,
    MeasureParams,
    RobotStatus,
    Timeline,
    TrialMeasures,
    evaluate,
    twist_hold_cause,
    union_length,
)
from hrc_tool.experiment.safety_measures import ContactExposure
from hrc_tool.sim.photo_task import PhotoParams, PhotoTask

GoalPoses = Sequence[tuple[FloatArray, FloatArray]]
STILL_EE_M = 5e-4   # m, the EE moved at most this between its last two samples: it stands (the photo guard check)

__all__ = ["HUMAN_EVENTS", "Interval", "SessionLog", "SessionSummary", "WpRecord"]


@dataclass(frozen=True)
class WpRecord:
    wp: int
    name: str
    human_task: str
    robot_task: str
    human_start_s: float | None   # relative to the session start
    human_end_s: float | None
    robot_done_s: float | None


@dataclass(frozen=True)
class SessionSummary:
    measures: TrialMeasures
    robot_stopped_s: float        # /robot/stop true before the robot's last goal (the tool only; information)
    workpieces: tuple[WpRecord, ...]
    intervals: tuple[Interval, ...]
    timeline: tuple[tuple[float, str], ...] = field(default=())  # (time s, text), sorted

    @property
    def complete(self) -> bool:
        return self.measures.complete

    @property
    def total_s(self) -> float:
        return self.measures.total_s

    def to_dict(self) -> dict[str, Any]:
        """The measures at the top level (total_s, robot_idle_pct, ...), then the records."""
        doc = asdict(self.measures)
        doc["simultaneous_work"] = self.measures.simultaneous_work
        doc["robot_stopped_s"] = self.robot_stopped_s
        doc["workpieces"] = [asdict(w) for w in self.workpieces]
        doc["intervals"] = [asdict(iv) for iv in self.intervals]
        doc["timeline"] = [{"t_s": t, "event": text} for t, text in self.timeline]
        return doc

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def table(self, timeline: bool = True) -> str:
        """Plain-text summary: per-WP table, timeline (unless ``timeline`` is False: a console that showed the
        events as they happened), totals."""
        def fmt(v: float | None) -> str:
            return "     -" if v is None else f"{v:6.1f}"

        m = self.measures
        lines = [f"{'WP':<6} {'human task':<32} {'start':>6} {'end':>6}   {'robot task':<16} {'done':>6}"]
        for w in self.workpieces:
            lines.append(f"{w.name:<6} {w.human_task:<32} {fmt(w.human_start_s)} {fmt(w.human_end_s)}   "
                         f"{w.robot_task:<16} {fmt(w.robot_done_s)}")
        lines.append("")
        if timeline:
            lines.extend(f"[{t:6.1f} s] {text}" for t, text in self.timeline)
            lines.append("")
        status = "complete" if m.complete else "INCOMPLETE"
        lines.append(f"session {status}: total {m.total_s:.1f} s")
        lines.append(f"robot idle {m.robot_idle_s:.1f} s ({m.robot_idle_pct:.1f} %; moving {m.robot_moving_s:.1f} s, "
                     f"tasks {m.robot_task_s:.1f} s, stop true {self.robot_stopped_s:.1f} s); "
                     f"human idle {m.human_idle_s:.1f} s ({m.human_idle_pct:.1f} %)")
        for label, mean, low, n in (("true hand", m.hand_ee_true_mean_m, m.hand_ee_true_min_m, m.n_true_samples),
                                    ("tracked hand", m.hand_ee_tracked_mean_m, m.hand_ee_tracked_min_m, m.n_tracked_samples)):
            if mean is not None and low is not None:
                lines.append(f"hand-EE distance ({label}): min {low:.3f} m, mean {mean:.3f} m ({n} samples)")
        lines.append(f"precedence violations {m.precedence_violations}, simultaneous work on one WP "
                     f"{m.simultaneous_work} ({m.simultaneous_work_s:.1f} s)")
        lines.extend(fluency_lines(m))
        return "\n".join(lines)


def fluency_lines(m: TrialMeasures) -> list[str]:
    """The measures of fluency in words (what is measured; nothing for a record without them)."""
    lines = []
    if m.frozen_s is not None and m.frozen_pct is not None and m.frozen_by_cause_s is not None:
        causes = ", ".join(f"{k} {v:.1f} s" for k, v in m.frozen_by_cause_s.items() if v > 0) or "none"
        lines.append(f"robot still while a goal is open {m.frozen_s:.1f} s ({m.frozen_pct:.1f} %; {causes})")
        if m.frozen_other_wp_s is not None and m.frozen_other_wp_pct is not None:
            lines.append(f"robot still while a goal on a WP the human is not at is open {m.frozen_other_wp_s:.1f} s "
                         f"({m.frozen_other_wp_pct:.1f} %)")
    if m.concurrent_s is not None and m.concurrent_pct is not None and m.human_wait_hc_s is not None:
        lines.append(f"both working {m.concurrent_s:.1f} s ({m.concurrent_pct:.1f} %); human waits for a photo on a "
                     f"human-constraint WP {m.human_wait_hc_s:.1f} s ({m.human_wait_hc_pct or 0.0:.1f} %)")
    c = m.contact
    if c.min_separation_m is not None:
        limit = "" if c.pfl_limit_at_min_mps is None else f", PFL limit there {c.pfl_limit_at_min_mps:.3f} m/s"
        near = "-" if c.max_speed_near_hand_mps is None else f"{c.max_speed_near_hand_mps:.3f} m/s"
        over = "" if c.pfl_exceedances is None else f"; PFL exceedances {c.pfl_exceedances} ({c.pfl_exceedance_s or 0.0:.2f} s)"
        lines.append(f"closest approach arm-body {c.min_separation_m:.3f} m ({c.region_at_min}) at {c.speed_at_min_mps:.3f} m/s"
                     f"{limit}; fastest within 0.3 m of a hand {near}{over}")
    return lines


class SessionLog:
    """Collects the events and samples of one session; `summary(now)` computes the measures."""

    def __init__(
        self,
        n_wp: int,
        start_s: float,
        wp_names: Sequence[str] = (),
        human_tasks: Sequence[str] = (),
        robot_tasks: Sequence[str] = (),
        constraints: Sequence[int] = (),
        params: MeasureParams | None = None,
    ):
        """``constraints``: TPC codes per WP (for precedence violations); () = free everywhere."""
        if n_wp <= 0 or not np.isfinite(start_s):
            raise InputError(f"session log: need n_wp > 0 and a finite start time, got {n_wp}, {start_s}")
        self.n_wp = int(n_wp)
        self.start_s = float(start_s)
        self.wp_names = list(wp_names) or [f"wp{i + 1}" for i in range(n_wp)]
        self.human_tasks = list(human_tasks) or ["human task"] * n_wp
        self.robot_tasks = list(robot_tasks) or ["robot task"] * n_wp
        for name, seq in (("wp_names", self.wp_names), ("human_tasks", self.human_tasks),
                          ("robot_tasks", self.robot_tasks)):
            if len(seq) != n_wp:
                raise InputError(f"session log: {name} has {len(seq)} entries for {n_wp} WPs")
        self.constraints = tuple(int(c) for c in validation.constraints(constraints, n_wp)) if len(constraints) else ()
        self.params = params or MeasureParams()
        self.human_events: list[tuple[float, str, int]] = []
        self.human_start: dict[int, float] = {}
        self.human_end: dict[int, float] = {}
        self.robot_done: dict[int, float] = {}
        self._stop_since: float | None = None
        self.stop_intervals: list[tuple[float, float]] = []
        self._ee: list[tuple[float, float, float, float, float, float, float, float]] = []
        self._hand: dict[str, list[tuple[float, float, float, float]]] = {"true": [], "tracked": []}
        self._status: list[RobotStatus] = []
        self._possible_known = False   # without the possible goals there is no "frozen while a goal is open"
        self._now_status = RobotStatus(float(start_s))
        self._blocked: tuple[int, ...] = ()
        self._goal_poses: GoalPoses | None = None
        self._photo = PhotoTask(PhotoParams())
        self._photo_key: tuple[tuple[Any, ...], bool] | None = None
        self.contact = ContactExposure()
        self._body: FloatArray | None = None

    # --- inputs -----------------------------------------------------------------------------

    def human_event(self, now: float, kind: str, wp: int = -1) -> None:
        if kind not in HUMAN_EVENTS:
            raise InputError(f"session log: unknown human event {kind!r}; known are {HUMAN_EVENTS}")
        if kind in (TASK_STARTED, TASK_COMPLETED):
            validation.wp_index(f"human {kind}", wp, self.n_wp)
            seen = self.human_start if kind == TASK_STARTED else self.human_end
            if wp in seen:  # the same completion arrives on human/task_done and human/task_events
                return
            seen[wp] = float(now)
        self.human_events.append((float(now), kind, int(wp)))

    def robot_goal_done(self, now: float, wp: int) -> None:
        self.robot_done.setdefault(validation.wp_index("goal_done", wp, self.n_wp), float(now))

    def robot_stop(self, now: float, stop: bool) -> None:
        self.status(now, stop=stop)
        if stop and self._stop_since is None:
            self._stop_since = float(now)
        elif not stop and self._stop_since is not None:
            self.stop_intervals.append((self._stop_since, float(now)))
            self._stop_since = None

    def ee(self, now: float, xyz: ArrayLike, quat: ArrayLike = (0.0, 0.0, 0.0, 1.0)) -> None:
        """An EE sample (robot_base position, unit quaternion xyzw): the robot's motion and the distances."""
        p, q = validation.pose("EE pose", xyz, quat)  # one pose, scalar checks: this runs every 10 ms step
        if self._ee and now < self._ee[-1][0]:
            return
        self._ee.append((float(now), *map(float, p), *map(float, q)))  # type: ignore[arg-type]
        if self._blocked:
            self.status(now)

    def hand(self, now: float, xyz: ArrayLike, truth: bool = False) -> None:
        """A hand sample: the tracked hand (/human/hand_pose), or with ``truth`` the noise-free one."""
        hand = validation.position("hand position", np.asarray(xyz, dtype=float))
        samples = self._hand["true" if truth else "tracked"]
        if (self.done and now > self.end_s(now)) or (samples and now < samples[-1][0]):
            return
        samples.append((float(now), *map(float, hand)))  # type: ignore[arg-type]

    def status(self, now: float, *, possible: Sequence[int] | None = None, stop: bool | None = None,
               twist_reason: str | None = None, twist: ArrayLike | None = None, safety_reason: str | None = None,
               safety_scale: float | None = None, blocked: Sequence[int] | None = None) -> None:
        """What the controller (possible goals, stop, the twist and its status reason) and the safety layer
        (reason, scale, the WPs the photo guard blocks) say at ``now``; any subset, the rest as last given.
        A new status is kept only when what it means for ``frozen_cause`` changes."""
        cur = self._now_status
        changes: dict[str, Any] = {}
        if possible is not None:
            changes["possible"] = tuple(int(j) for j in possible)
            self._possible_known = True
        if stop is not None:
            changes["stop"] = bool(stop)
        if twist_reason is not None:
            changes["twist_reason"] = str(twist_reason)
        if twist is not None:
            v = np.asarray(twist, dtype=float).reshape(-1)
            if v.shape != (6,) or not np.all(np.isfinite(v)):
                raise InputError(f"session log: twist must be 6 finite numbers, got {v.tolist()!r}")
            p = self.params
            changes["twist_small"] = bool(np.linalg.norm(v[:3]) < p.moving_linear_mps and np.linalg.norm(v[3:]) < p.moving_angular_radps)
        if safety_reason is not None:
            changes["safety_reason"] = str(safety_reason)
        if safety_scale is not None:
            if not np.isfinite(safety_scale):
                raise InputError(f"session log: safety scale must be finite, got {safety_scale!r}")
            changes["safety_scale"] = float(safety_scale)
        if blocked is not None:
            self._blocked = tuple(int(j) for j in blocked)
        new = cur._replace(**changes)
        new = new._replace(photo_blocked=self._photo_blocked(new.possible))
        if self._status and self._key(new) == self._key(self._status[-1]):
            self._now_status = new
            return
        self._now_status = new._replace(t_s=float(now))
        self._status.append(self._now_status)

    def _key(self, s: RobotStatus) -> tuple[Any, ...]:
        return (s.possible, s.stop, twist_hold_cause(s.twist_reason), s.twist_small, s.safety_reason,
                s.safety_scale <= self.params.frozen_scale, s.photo_blocked)

    def goal_poses(self, poses: GoalPoses) -> None:
        """The robot goal poses per WP ((k, 3) positions, (k, 4) quaternions xyzw): the photo guard's check."""
        self._goal_poses = poses

    def _photo_blocked(self, possible: tuple[int, ...]) -> bool:
        """The EE at a goal pose of a possible, not done WP that the photo guard blocks (the photo task's rule).
        Checked only while the EE stands (its last two samples within STILL_EE_M): a moving robot is not frozen,
        and it is checked again at its first still sample; the answer is kept while nothing it depends on changes."""
        if not self._blocked or not self._ee or self._goal_poses is None or not set(possible) & set(self._blocked):
            return False
        e = self._ee[-1]
        if len(self._ee) > 1 and max(abs(a - b) for a, b in zip(e[1:4], self._ee[-2][1:4], strict=True)) > STILL_EE_M:
            return False
        key = (e[1:], self._blocked, possible, len(self.robot_done), id(self._goal_poses))
        if self._photo_key is not None and self._photo_key[0] == key:
            return self._photo_key[1]
        self._photo.done = set(self.robot_done)
        j = self._photo.matching_wp(np.array(e[1:4]), np.array(e[4:8]), possible, self._goal_poses)
        self._photo_key = (key, j in self._blocked)
        return j in self._blocked

    def body(self, now: float, true_joints_base: ArrayLike) -> None:
        """The noise-free skeleton (15, 3) in robot_base (the contact exposure's body)."""
        self._body = np.asarray(true_joints_base, dtype=float)

    def arm(self, now: float, q: ArrayLike) -> None:
        """The arm's joint positions (rad) at ``now``: its link capsules against the last body."""
        if self.done and now > self.end_s(now):
            return
        v = np.asarray(q, dtype=float).reshape(-1)
        if v.shape != (6,) or not np.all(np.isfinite(v)):
            raise InputError(f"session log: joint positions must be 6 finite numbers, got {v.tolist()!r}")
        if now < self.start_s:
            return
        self.contact.add(float(now), v, self._body)

    # --- state ---------------------------------------------------------------------------------

    @property
    def human_complete(self) -> bool:
        return len(self.human_end) == self.n_wp

    @property
    def robot_complete(self) -> bool:
        return len(self.robot_done) == self.n_wp

    @property
    def done(self) -> bool:
        return self.human_complete and self.robot_complete

    def end_s(self, now: float) -> float:
        if self.done:
            return max(max(self.human_end.values()), max(self.robot_done.values()))
        return float(now)

    def timeline(self) -> Timeline:
        ee = np.array(self._ee).reshape(-1, 8)
        true, tracked = (np.array(self._hand[k]).reshape(-1, 4) for k in ("true", "tracked"))
        return Timeline(self.n_wp, self.constraints, self.start_s, tuple(self.human_events),
                        tuple(self.robot_done.items()), ee[:, 0], ee[:, 1:4], ee[:, 4:8], true[:, 0], true[:, 1:4],
                        tracked[:, 0], tracked[:, 1:4],
                        tuple(self._status) if self._possible_known else ())

    # --- summary -------------------------------------------------------------------------------

    def summary(self, now: float) -> SessionSummary:
        t0 = self.start_s
        measures, intervals = evaluate(self.timeline(), now, self.params)
        measures = replace(measures, contact=self.contact.measures())
        robot_last = max(self.robot_done.values()) if self.robot_complete else self.end_s(now)
        stops = list(self.stop_intervals)
        if self._stop_since is not None:
            stops.append((self._stop_since, max(now, self._stop_since)))
        stopped = [(min(max(a, t0), robot_last), min(max(b, t0), robot_last)) for a, b in stops]
        records = tuple(
            WpRecord(i, self.wp_names[i], self.human_tasks[i], self.robot_tasks[i],
                     _rel(self.human_start.get(i), t0), _rel(self.human_end.get(i), t0), _rel(self.robot_done.get(i), t0))
            for i in range(self.n_wp)
        )
        timeline = []
        for t, kind, wp in self.human_events:
            if kind in (TASK_STARTED, TASK_COMPLETED):
                verb = "started" if kind == TASK_STARTED else "finished"
                timeline.append((t - t0, f"human {verb} '{self.human_tasks[wp]}' on {self.wp_names[wp]}"))
            elif kind == WAIT_STARTED:
                timeline.append((t - t0, "human waits (no WP free)"))
            elif kind == "reach_abandoned":
                timeline.append((t - t0, f"human gives way to the robot on {self.wp_names[wp]}"))
            elif kind == "finished":
                timeline.append((t - t0, "human done with all tasks"))
        for wp, t in self.robot_done.items():
            timeline.append((t - t0, f"robot finished '{self.robot_tasks[wp]}' on {self.wp_names[wp]}"))
        return SessionSummary(measures, union_length([iv for iv in stopped if iv[1] > iv[0]]), records, intervals,
                              tuple(sorted(timeline)))


def _rel(t: float | None, t0: float) -> float | None:
    return None if t is None else t - t0
