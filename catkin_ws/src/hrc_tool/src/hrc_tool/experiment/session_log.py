"""Session log of one collaborative run: who did what when, and the study's measures.

ROS-free: every input carries its time `now` (s, any clock, non-decreasing per input). The
session_monitor node feeds it from topics; the lockstep runner feeds it in lockstep. The log only
collects; every figure is defined once in hrc_tool.experiment.measures (robot idle from the robot's own
motion and task record, human idle, hand-EE distances from the true and the tracked hand, precedence
violations, simultaneous work on one WP), so both algorithms and both paths are measured alike.
`/robot/stop` is kept only as information (``robot_stopped_s``: the tool's stop; Algorithm 2 has none).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_tool.experiment.measures import (
    HUMAN_EVENTS,
    TASK_COMPLETED,
    TASK_STARTED,
    WAIT_STARTED,
    Interval,
    MeasureParams,
    Timeline,
    TrialMeasures,
    evaluate,
    union_length,
)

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
        return "\n".join(lines)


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

    def hand(self, now: float, xyz: ArrayLike, truth: bool = False) -> None:
        """A hand sample: the tracked hand (/human/hand_pose), or with ``truth`` the noise-free one."""
        hand = validation.position("hand position", np.asarray(xyz, dtype=float))
        samples = self._hand["true" if truth else "tracked"]
        if (self.done and now > self.end_s(now)) or (samples and now < samples[-1][0]):
            return
        samples.append((float(now), *map(float, hand)))  # type: ignore[arg-type]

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
                        tracked[:, 0], tracked[:, 1:4])

    # --- summary -------------------------------------------------------------------------------

    def summary(self, now: float) -> SessionSummary:
        t0 = self.start_s
        measures, intervals = evaluate(self.timeline(), now, self.params)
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
