"""Session log of one collaborative run: who did what when, idle times, hand-EE distances (SPEC 5).

ROS-free: every input carries its time `now` (s, any clock, non-decreasing per input). The
session_monitor node feeds it from topics; the experiment runner can feed it in lockstep.

Definitions (SPEC 5: idle = not performing a task: waiting on a constraint, stopped, or finished
before the other), over the session [start_s, end_s], end_s = the moment both agents are done:

* human idle = [start_s, first reach] (not begun yet) + every wait (``wait_started`` until the next
  ``reach_started``) + [last human task completed, end_s] (finished before the robot).
  Reaching and working count as busy.
* robot idle = time with ``/robot/stop`` true before the robot's last goal_done + [last goal_done,
  end_s] (finished before the human). Moving toward a goal or taking a photo counts as busy.
* hand-EE distance: at each hand sample, distance to the latest EE position no older than
  `ee_timeout_s`; min and mean over the session.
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
from hrc_common.geometry import FloatArray

HUMAN_EVENTS = ("reach_started", "task_started", "task_completed", "wait_started", "finished")


@dataclass(frozen=True)
class Interval:
    agent: str     # "human" or "robot"
    kind: str      # human: "task", "wait", "not_started", "finished_early"; robot: "stopped", "finished_early"
    wp: int        # WP index, -1 when not about a WP
    start_s: float  # relative to the session start
    end_s: float

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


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
    complete: bool
    total_s: float
    human_idle_s: float
    robot_idle_s: float
    human_idle_pct: float
    robot_idle_pct: float
    robot_stopped_s: float
    min_hand_ee_m: float | None
    mean_hand_ee_m: float | None
    n_distance_samples: int
    workpieces: tuple[WpRecord, ...]
    intervals: tuple[Interval, ...]
    timeline: tuple[tuple[float, str], ...] = field(default=())  # (time s, text), sorted

    def to_dict(self) -> dict[str, Any]:
        doc = asdict(self)
        doc["timeline"] = [{"t_s": t, "event": text} for t, text in self.timeline]
        return doc

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    def table(self) -> str:
        """Plain-text summary: per-WP table, timeline, totals."""
        def fmt(v: float | None) -> str:
            return "     -" if v is None else f"{v:6.1f}"

        lines = [f"{'WP':<6} {'human task':<32} {'start':>6} {'end':>6}   {'robot task':<16} {'done':>6}"]
        for w in self.workpieces:
            lines.append(f"{w.name:<6} {w.human_task:<32} {fmt(w.human_start_s)} {fmt(w.human_end_s)}   "
                         f"{w.robot_task:<16} {fmt(w.robot_done_s)}")
        lines.append("")
        lines.extend(f"[{t:6.1f} s] {text}" for t, text in self.timeline)
        lines.append("")
        status = "complete" if self.complete else "INCOMPLETE"
        lines.append(f"session {status}: total {self.total_s:.1f} s")
        lines.append(f"robot idle {self.robot_idle_s:.1f} s ({self.robot_idle_pct:.1f} %), of which stopped "
                     f"{self.robot_stopped_s:.1f} s; human idle {self.human_idle_s:.1f} s ({self.human_idle_pct:.1f} %)")
        if self.min_hand_ee_m is not None:
            lines.append(f"hand-EE distance: min {self.min_hand_ee_m:.3f} m, mean {self.mean_hand_ee_m:.3f} m "
                         f"({self.n_distance_samples} samples)")
        return "\n".join(lines)


def _merge(intervals: list[tuple[float, float]]) -> float:
    """Total length of the union of intervals."""
    total, end = 0.0, -np.inf
    for a, b in sorted(intervals):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


class SessionLog:
    """Collects the events of one session; `summary(now)` computes the figures (see module docstring)."""

    def __init__(
        self,
        n_wp: int,
        start_s: float,
        wp_names: Sequence[str] = (),
        human_tasks: Sequence[str] = (),
        robot_tasks: Sequence[str] = (),
        ee_timeout_s: float = 0.5,
    ):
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
        self.ee_timeout_s = float(ee_timeout_s)
        self.human_events: list[tuple[float, str, int]] = []
        self.human_start: dict[int, float] = {}
        self.human_end: dict[int, float] = {}
        self.robot_done: dict[int, float] = {}
        self._stop_since: float | None = None
        self.stop_intervals: list[tuple[float, float]] = []
        self._ee: tuple[float, FloatArray] | None = None
        self.distances: list[float] = []

    # --- inputs -----------------------------------------------------------------------------

    def human_event(self, now: float, kind: str, wp: int = -1) -> None:
        if kind not in HUMAN_EVENTS:
            raise InputError(f"session log: unknown human event {kind!r}; known are {HUMAN_EVENTS}")
        if kind in ("task_started", "task_completed"):
            validation.wp_index(f"human {kind}", wp, self.n_wp)
            seen = self.human_start if kind == "task_started" else self.human_end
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

    def ee(self, now: float, xyz: ArrayLike) -> None:
        self._ee = (float(now), validation.position("EE position", np.asarray(xyz, dtype=float)))

    def hand(self, now: float, xyz: ArrayLike) -> None:
        hand = validation.position("hand position", np.asarray(xyz, dtype=float))
        if self._ee is None or now - self._ee[0] > self.ee_timeout_s or self.done:
            return
        self.distances.append(float(np.linalg.norm(hand - self._ee[1])))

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

    # --- summary -------------------------------------------------------------------------------

    def summary(self, now: float) -> SessionSummary:
        t0 = self.start_s
        end = max(self.end_s(now), t0)
        total = end - t0
        intervals: list[Interval] = []

        def clip(a: float, b: float) -> tuple[float, float]:
            return min(max(a, t0), end), min(max(b, t0), end)

        human_idle: list[tuple[float, float]] = []
        reaches = [t for t, k, _ in self.human_events if k == "reach_started"]
        first_reach = reaches[0] if reaches else end
        human_idle.append(clip(t0, first_reach))
        intervals.append(Interval("human", "not_started", -1, *(x - t0 for x in human_idle[-1])))
        for t, kind, _ in self.human_events:
            if kind == "wait_started":
                later = [r for r in reaches if r > t]
                a, b = clip(t, later[0] if later else end)
                human_idle.append((a, b))
                intervals.append(Interval("human", "wait", -1, a - t0, b - t0))
        if self.human_complete:
            a, b = clip(max(self.human_end.values()), end)
            human_idle.append((a, b))
            intervals.append(Interval("human", "finished_early", -1, a - t0, b - t0))
        for wp, start in sorted(self.human_start.items()):
            a, b = clip(start, self.human_end.get(wp, end))
            intervals.append(Interval("human", "task", wp, a - t0, b - t0))

        robot_last = max(self.robot_done.values()) if self.robot_complete else end
        stops = list(self.stop_intervals)
        if self._stop_since is not None:
            stops.append((self._stop_since, max(now, self._stop_since)))
        stopped: list[tuple[float, float]] = []
        for a, b in stops:
            a, b = min(max(a, t0), robot_last), min(max(b, t0), robot_last)
            if b > a:
                stopped.append((a, b))
                intervals.append(Interval("robot", "stopped", -1, a - t0, b - t0))
        robot_idle = list(stopped)
        if self.robot_complete:
            a, b = clip(robot_last, end)
            robot_idle.append((a, b))
            intervals.append(Interval("robot", "finished_early", -1, a - t0, b - t0))

        h_idle, r_idle = _merge(human_idle), _merge(robot_idle)
        pct = (lambda x: 100.0 * x / total) if total > 0 else (lambda x: 0.0)
        records = tuple(
            WpRecord(i, self.wp_names[i], self.human_tasks[i], self.robot_tasks[i],
                     _rel(self.human_start.get(i), t0), _rel(self.human_end.get(i), t0), _rel(self.robot_done.get(i), t0))
            for i in range(self.n_wp)
        )
        timeline = []
        for t, kind, wp in self.human_events:
            if kind in ("task_started", "task_completed"):
                verb = "started" if kind == "task_started" else "finished"
                timeline.append((t - t0, f"human {verb} '{self.human_tasks[wp]}' on {self.wp_names[wp]}"))
            elif kind == "wait_started":
                timeline.append((t - t0, "human waits (no WP free)"))
            elif kind == "finished":
                timeline.append((t - t0, "human done with all tasks"))
        for wp, t in self.robot_done.items():
            timeline.append((t - t0, f"robot finished '{self.robot_tasks[wp]}' on {self.wp_names[wp]}"))
        dist = np.array(self.distances)
        return SessionSummary(
            complete=self.done,
            total_s=total,
            human_idle_s=h_idle,
            robot_idle_s=r_idle,
            human_idle_pct=pct(h_idle),
            robot_idle_pct=pct(r_idle),
            robot_stopped_s=_merge(stopped),
            min_hand_ee_m=float(dist.min()) if dist.size else None,
            mean_hand_ee_m=float(dist.mean()) if dist.size else None,
            n_distance_samples=int(dist.size),
            workpieces=records,
            intervals=tuple(sorted(intervals, key=lambda iv: (iv.start_s, iv.agent))),
            timeline=tuple(sorted(timeline)),
        )


def _rel(t: float | None, t0: float) -> float | None:
    return None if t is None else t - t0
