"""Offline replay of a recorded session through the tool's own core (``ToolCore``), and a diff of what it
recomputes against what the live tool published (SPEC 6: the same code as the nodes).

Inputs are timed by the bag's receive time, as the live nodes time them (sim time, 10 ms ticks of
robot_sim's clock); ToolCore runs one cycle per ``cycle_s`` with every input that arrived since the
previous cycle. What is compared, and how (``Tolerances``):
- beliefs, per hand sample (matched by ``hand_seq``): max |P recomputed - P recorded|;
- the possible-goal timeline (possible WPs, current constraints, done): the same sequence of states,
  each change within ``event_s`` of the recorded one;
- stop: the same sequence of stop / go changes, within ``event_s``;
- twists: each recorded twist must equal a recomputed one of a nearby cycle (within ``event_s``)
  within ``twist_abs``; the share matched and the largest miss are reported.
The live graph is four processes whose 100 Hz timers have their own phases, so a change may show one
or two ticks apart; a changed parameter moves far more (the regression tests assert both).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hrc_common.geometry import FloatArray, yaw_of_quats
from hrc_tool.experiment.bag_io import BagData, BagError, read_topics
from hrc_tool.tool.core import ToolCore, ToolInputs, ToolParams

# The tool's inputs (topic -> ROS 1 type) and outputs compared.
INPUTS = {
    "/workpieces/poses": "geometry_msgs/PoseArray",
    "/workpieces/robot_goal_poses": "hrc_tool/PoseArrays",
    "/workpieces/constraints": "std_msgs/Int32MultiArray",
    "/human/min_task_time": "std_msgs/Float32MultiArray",
    "/human/hand_pose": "geometry_msgs/Pose",
    "/human/hand_pose_stamped": "geometry_msgs/PoseStamped",
    "/robot/ee_pose": "geometry_msgs/Pose",
    "/robot/goal_done": "std_msgs/Int32",
    "/human/task_done": "std_msgs/Int32",
}
OUTPUTS = {
    "/human/goal_belief": "hrc_tool/GoalBelief",
    "/robot/possible_goals": "hrc_tool/PossibleGoals",
    "/robot/stop": "hrc_tool/RobotStop",
    "/robot/twist": "std_msgs/Float64MultiArray",
}
REQUIRED = ("/workpieces/poses", "/workpieces/robot_goal_poses", "/workpieces/constraints", "/human/min_task_time",
            "/robot/ee_pose")
CLOCK = "/clock"


@dataclass(frozen=True)
class Tolerances:
    belief_abs: float = 1e-3     # max |dP| per hand sample
    event_s: float = 0.025       # a possible-goal / stop change, or a twist, may be this far from the recorded one, s
    twist_abs: float = 1e-6      # m/s and rad/s
    twist_match: float = 0.95    # share of recorded twists that must find their match


@dataclass
class Recorded:
    """The tool's inputs as they arrived, and its recorded outputs, from one bag (times in s, bag time)."""

    data: BagData
    inputs: list[tuple[float, str, Any]]                         # (t, canonical topic, message), time order
    beliefs: dict[int, tuple[float, FloatArray]]                 # hand_seq -> (t, probabilities), last of a seq
    goals: list[tuple[float, tuple[int, ...], tuple[int, ...], tuple[bool, ...]]]
    stops: list[tuple[float, bool]]
    twists: list[tuple[float, FloatArray]]
    end_s: float
    problems: list[str] = field(default_factory=list)


def load(path: str, remap: dict[str, str] | None = None, until_s: float | None = None) -> Recorded:
    """Read a bag. ``remap``: canonical topic -> the bag's topic (a user's own names). Raises BagError
    naming what is missing; readable parts of a damaged bag still load (``problems`` says what was not)."""
    remap = remap or {}
    bag_topic = {t: remap.get(t, t) for t in [*INPUTS, *OUTPUTS, CLOCK]}
    data = read_topics(path, bag_topic.values())
    canonical = {v: k for k, v in bag_topic.items()}
    problems = list(data.problems)
    for topic, want in {**INPUTS, **OUTPUTS}.items():
        got = data.types.get(bag_topic[topic])
        if got is not None and got != want:
            raise BagError(f"{path}: {bag_topic[topic]} is {got}, the tool's {topic} is {want}")
    missing = [t for t in REQUIRED if bag_topic[t] not in data.types]
    if "/human/hand_pose" not in [canonical.get(t) for t in data.types] and \
            "/human/hand_pose_stamped" not in [canonical.get(t) for t in data.types]:
        missing.append("/human/hand_pose (or /human/hand_pose_stamped)")
    if missing:
        shown = ", ".join(f"{t} ({ty})" for t, ty in sorted(data.types.items())) or "none"
        raise BagError(f"{path}: the tool's inputs {missing} are not in the bag (remap them if they have other names); "
                       f"its topics: {shown}")
    for topic in OUTPUTS:
        if bag_topic[topic] not in data.types:
            problems.append(f"{bag_topic[topic]} not recorded: nothing to compare it with")
    end = data.end_s
    clock = [float(m.clock.sec + m.clock.nanosec * 1e-9) for _, m in data.messages.get(bag_topic[CLOCK], [])]
    back = next((i for i in range(1, len(clock)) if clock[i] < clock[i - 1]), None)
    if back is not None:
        cut = data.messages[bag_topic[CLOCK]][back][0]
        problems.append(f"time goes back: /clock {clock[back - 1]:.3f} s -> {clock[back]:.3f} s (a restarted simulator?); "
                        f"replaying only up to bag time {cut:.3f} s")
        end = cut
    if until_s is not None:
        end = min(end, until_s)
    inputs = sorted(((t, canonical[topic], m) for topic, rows in data.messages.items() if canonical.get(topic) in INPUTS
                     for t, m in rows if t <= end), key=lambda r: r[0])
    rows = {canonical[k]: [(t, m) for t, m in v if t <= end] for k, v in data.messages.items() if k in canonical}
    beliefs = {int(m.hand_seq): (t, np.array(m.probabilities, dtype=float)) for t, m in rows.get("/human/goal_belief", [])}
    goals = [(t, tuple(int(v) for v in m.wp_indices), tuple(int(v) for v in m.constraints), tuple(bool(v) for v in m.done))
             for t, m in rows.get("/robot/possible_goals", [])]
    stops = [(t, bool(m.stop)) for t, m in rows.get("/robot/stop", [])]
    twists = [(t, np.array(m.data, dtype=float)) for t, m in rows.get("/robot/twist", [])]
    return Recorded(data, inputs, beliefs, goals, stops, twists, end, problems)


def _xyz(p: Any) -> FloatArray:
    return np.array([p.position.x, p.position.y, p.position.z], dtype=float)


def _quat(p: Any) -> FloatArray:
    return np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w], dtype=float)


def _apply(inputs: ToolInputs, topic: str, m: Any, hand_time_source: str) -> None:
    if topic == "/workpieces/poses":
        inputs.workpieces_xyz = np.array([_xyz(p) for p in m.poses]).reshape(-1, 3)
        inputs.workpieces_yaw = yaw_of_quats(np.array([_quat(p) for p in m.poses]).reshape(-1, 4))
    elif topic == "/workpieces/robot_goal_poses":
        inputs.goal_poses = [(np.array([_xyz(p) for p in a.poses]).reshape(-1, 3),
                              np.array([_quat(p) for p in a.poses]).reshape(-1, 4)) for a in m.arrays]
    elif topic == "/workpieces/constraints":
        inputs.constraints = np.array(m.data, dtype=int)
    elif topic == "/human/min_task_time":
        inputs.min_task_time_s = np.array(m.data, dtype=float)
    elif topic == "/human/hand_pose" and hand_time_source == "receipt":
        inputs.hands.append((_xyz(m), None))
    elif topic == "/human/hand_pose_stamped" and hand_time_source == "stamp":
        inputs.hands.append((_xyz(m.pose), float(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)))
    elif topic == "/robot/ee_pose":
        inputs.ee_pose = (_xyz(m), _quat(m))
    elif topic == "/robot/goal_done":
        inputs.goal_done.append(int(m.data))
    elif topic == "/human/task_done":
        inputs.task_done.append(int(m.data))


@dataclass
class Recomputed:
    beliefs: dict[int, tuple[float, FloatArray]]
    goals: list[tuple[float, tuple[int, ...], tuple[int, ...], tuple[bool, ...]]]
    stops: list[tuple[float, bool]]
    twists: list[tuple[float, FloatArray]]
    cycles: int
    core_s: float                      # wall time inside ToolCore.step, s


def replay(rec: Recorded, params: ToolParams, cycle_s: float = 0.01,
           progress: Callable[[float], None] | None = None) -> Recomputed:
    """ToolCore over the recorded inputs, one cycle per ``cycle_s`` of bag time."""
    import time

    core = ToolCore(params)
    beliefs: dict[int, tuple[float, FloatArray]] = {}
    goals, stops, twists = [], [], []
    k_in, n_in = 0, len(rec.inputs)
    t0 = rec.inputs[0][0] if rec.inputs else 0.0
    k = int(math.floor(t0 / cycle_s + 1e-9))
    core_s, cycles = 0.0, 0
    while True:
        now = round(k * cycle_s, 9)
        if now > rec.end_s + 1e-9:
            break
        inputs = ToolInputs()
        while k_in < n_in and rec.inputs[k_in][0] <= now + 1e-9:
            _, topic, m = rec.inputs[k_in]
            _apply(inputs, topic, m, params.hand_time_source)
            k_in += 1
        w0 = time.perf_counter()
        out = core.step(now, inputs)
        core_s += time.perf_counter() - w0
        cycles += 1
        for b in out.beliefs:
            beliefs[int(b.hand_seq)] = (now, np.asarray(b.probabilities, dtype=float))
        if out.goals is not None:
            g = out.goals
            goals.append((now, tuple(int(v) for v in g.possible), tuple(int(v) for v in g.constraints),
                          tuple(bool(v) for v in g.done)))
        stops.append((now, bool(out.stop.stop)))
        twists.append((now, np.asarray(out.twist.twist, dtype=float).copy()))
        if progress is not None and cycles % 500 == 0:
            progress(now)
        k += 1
    return Recomputed(beliefs, goals, stops, twists, cycles, core_s)


def _changes(rows: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    for r in rows:
        if not out or r[1:] != out[-1][1:]:
            out.append(r)
    return out


@dataclass
class Diff:
    beliefs_compared: int = 0
    belief_max_err: float = 0.0
    belief_first_bad_s: float | None = None
    goal_changes: tuple[int, int] = (0, 0)           # (recorded, recomputed)
    goal_sequence_equal: bool = True
    goal_max_shift_s: float = 0.0
    goal_first_bad_s: float | None = None
    stop_changes: tuple[int, int] = (0, 0)
    stop_sequence_equal: bool = True
    stop_max_shift_s: float = 0.0
    stop_first_bad_s: float | None = None
    twists_compared: int = 0
    twists_matched: int = 0
    twist_max_miss: float = 0.0
    twist_first_bad_s: float | None = None
    tolerances: Tolerances = field(default_factory=Tolerances)

    @property
    def twist_match_share(self) -> float:
        return self.twists_matched / self.twists_compared if self.twists_compared else 1.0

    @property
    def first_divergence_s(self) -> float | None:
        times = [t for t in (self.belief_first_bad_s, self.goal_first_bad_s, self.stop_first_bad_s, self.twist_first_bad_s)
                 if t is not None]
        return min(times) if times else None

    @property
    def ok(self) -> bool:
        tol = self.tolerances
        return (self.belief_max_err <= tol.belief_abs and self.goal_sequence_equal and self.goal_max_shift_s <= tol.event_s
                and self.stop_sequence_equal and self.stop_max_shift_s <= tol.event_s
                and self.twist_match_share >= tol.twist_match)

    def report(self) -> str:
        tol = self.tolerances
        fd = self.first_divergence_s

        def mark(good: bool) -> str:
            return "ok" if good else "DIFFERS"

        lines = [
            f"beliefs: {self.beliefs_compared} hand samples compared, max |dP| {self.belief_max_err:.2e} "
            f"(tolerance {tol.belief_abs:g}) {mark(self.belief_max_err <= tol.belief_abs)}",
            f"possible goals: {self.goal_changes[0]} recorded / {self.goal_changes[1]} recomputed changes, "
            f"{'same sequence' if self.goal_sequence_equal else 'DIFFERENT sequence'}, max shift {self.goal_max_shift_s * 1e3:.0f} ms "
            f"(tolerance {tol.event_s * 1e3:.0f} ms) {mark(self.goal_sequence_equal and self.goal_max_shift_s <= tol.event_s)}",
            f"stop: {self.stop_changes[0]} recorded / {self.stop_changes[1]} recomputed changes, "
            f"{'same sequence' if self.stop_sequence_equal else 'DIFFERENT sequence'}, max shift {self.stop_max_shift_s * 1e3:.0f} ms "
            f"{mark(self.stop_sequence_equal and self.stop_max_shift_s <= tol.event_s)}",
            f"twists: {self.twists_matched}/{self.twists_compared} recorded twists matched within {tol.twist_abs:g} "
            f"({100 * self.twist_match_share:.1f} %, need {100 * tol.twist_match:.0f} %), largest miss "
            f"{self.twist_max_miss:.3g} {mark(self.twist_match_share >= tol.twist_match)}",
            f"first divergence: {'none' if fd is None else f'{fd:.3f} s (bag time)'}",
            f"verdict: {'MATCH' if self.ok else 'MISMATCH'}",
        ]
        return "\n".join(lines)


def _timeline_diff(rec: list[tuple[Any, ...]], new: list[tuple[Any, ...]], skip_until: float) -> tuple[bool, float, float | None, int, int]:
    """(same sequence, max time shift, first bad time, n recorded, n recomputed) of two change timelines."""
    a = [r for r in _changes(rec) if r[0] >= skip_until]
    b = _changes([r for r in new if r[0] >= skip_until - 1.0])
    b = [r for r in b if r[0] >= skip_until - 0.05] or b[-1:]
    # Align on states: the recomputed changes after the first recorded state.
    states_a, states_b = [r[1:] for r in a], [r[1:] for r in b]
    if states_a and states_a[0] in states_b:
        start = states_b.index(states_a[0])
        b, states_b = b[start:], states_b[start:]
    same = states_a == states_b
    n = min(len(a), len(b))
    shifts = [abs(a[i][0] - b[i][0]) for i in range(1, n)]
    first_bad = None
    for i in range(n):
        if a[i][1:] != b[i][1:]:
            first_bad = a[i][0]
            break
    if first_bad is None and len(a) != len(b) and n < max(len(a), len(b)):
        first_bad = (a if len(a) > n else b)[n][0]
    return same, max(shifts, default=0.0), first_bad, len(a), len(b)


def compare(rec: Recorded, new: Recomputed, tol: Tolerances | None = None, warmup_s: float = 0.5) -> Diff:
    """Recomputed vs recorded outputs; the first ``warmup_s`` after the recorded outputs begin are
    skipped for the timelines (the live nodes start at different instants)."""
    tol = tol or Tolerances()
    d = Diff(tolerances=tol)
    for seq, (t, p) in sorted(rec.beliefs.items()):
        q = new.beliefs.get(seq)
        if q is None or q[1].shape != p.shape:
            continue
        err = float(np.max(np.abs(q[1] - p)))
        d.beliefs_compared += 1
        if err > d.belief_max_err:
            d.belief_max_err = err
        if err > tol.belief_abs and d.belief_first_bad_s is None:
            d.belief_first_bad_s = t
    start = (rec.goals[0][0] if rec.goals else 0.0) + warmup_s
    same, shift, bad, na, nb = _timeline_diff(rec.goals, new.goals, start)
    d.goal_sequence_equal, d.goal_max_shift_s, d.goal_first_bad_s, d.goal_changes = same, shift, bad, (na, nb)
    if d.goal_first_bad_s is None and shift > tol.event_s:
        d.goal_first_bad_s = start
    start_stop = (rec.stops[0][0] if rec.stops else 0.0) + warmup_s
    same, shift, bad, na, nb = _timeline_diff(rec.stops, new.stops, start_stop)
    d.stop_sequence_equal, d.stop_max_shift_s, d.stop_first_bad_s, d.stop_changes = same, shift, bad, (na, nb)
    if new.twists:
        times = np.array([t for t, _ in new.twists])
        values = np.array([w for _, w in new.twists])
        for t, w in rec.twists:
            if t < start or w.shape != (6,):
                continue
            lo, hi = np.searchsorted(times, t - tol.event_s - 1e-9), np.searchsorted(times, t + tol.event_s + 1e-9)
            if hi <= lo:
                continue
            miss = float(np.min(np.max(np.abs(values[lo:hi] - w), axis=1)))
            d.twists_compared += 1
            if miss <= tol.twist_abs:
                d.twists_matched += 1
            else:
                d.twist_max_miss = max(d.twist_max_miss, miss)
                if d.twist_first_bad_s is None:
                    d.twist_first_bad_s = t
    return d
