"""Offline replay of a recorded session through the tool's own core (``ToolCore``), and a diff of what it
recomputes against what the live tool published (the same code as the nodes).

Timing (``timing``): "stamps" (default) times every message that has a stamped twin or a header by
its stamp (the hand by /human/hand_pose_stamped, the EE pose by /robot/ee_pose_stamped, the outputs by
their headers, the twist by /robot/twist_stamped), else by the bag's receive time; "bag" times
everything by the bag's receive time. Under sim time both are 10 ms ticks of robot_sim's clock, and a
live node's receipt time is within a tick of the stamp; but `rosbag record` itself falls behind on a
loaded machine (a 1.8 s stall, then a burst, in a Table 1 bag recorded on 2 busy cores), and its
receive times then say when the recorder caught up, not when the tool got the message.
ToolCore runs one cycle per ``cycle_s`` with every input that arrived since the previous cycle. What is compared, and how (``Tolerances``):
- beliefs, per hand sample (matched by the sample time, the belief's header stamp): max |P recomputed - P recorded|;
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
import yaml

from hrc_common.geometry import FloatArray, yaw_of_quats
from hrc_tool.baseline.fixed_order import BaselineCore, BaselineInputs, BaselineParams
from hrc_tool.experiment.bag_io import BagData, BagError, read_topics, stamp_sec
from hrc_tool.safety.ssm import holds_arm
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
    "/robot/ee_pose_stamped": "geometry_msgs/PoseStamped",
    "/robot/goal_done": "std_msgs/Int32",
    "/human/task_done": "std_msgs/Int32",
    "/safety/status": "hrc_tool/SafetyStatus",   # robot_twist's held-goal set-aside (absent: no verdict, as before it)
}
OUTPUTS = {
    "/human/goal_belief": "hrc_tool/GoalBelief",
    "/robot/possible_goals": "hrc_tool/PossibleGoals",
    "/robot/stop": "hrc_tool/RobotStop",
    "/robot/twist": "std_msgs/Float64MultiArray",
    "/robot/twist_stamped": "geometry_msgs/TwistStamped",
}
REQUIRED = ("/workpieces/poses", "/workpieces/robot_goal_poses", "/workpieces/constraints", "/human/min_task_time")
CLOCK = "/clock"
RUNTIME_KEYS = ("instance", "state", "restart_state")   # ~instance, robot_goal ~state, perception ~restart_state
PARAMS = "/session/params"   # std_msgs/String, YAML of the tool's parameter blocks (param_snapshot, record.launch)
# Parameters whose code default moved after bags were recorded without them: a recorded block that lacks the key
# was recorded before the key existed, so it gets the value that reproduces that behaviour, not today's default.
PREDATED = {"human_goal_prediction": {"reach_window": 0}}   # the median mid-reach, before the raw hand was the default


@dataclass(frozen=True)
class Tolerances:
    belief_abs: float = 1e-3     # max |dP| per hand sample
    # A possible-goal / stop change, or a twist, may be this far from the recorded one, s. robot_stop and
    # robot_twist see Algorithm I's output one hop later and run their own 100 Hz timers: up to two cycles
    # plus transport (largest on the six reference bags: 30 ms, a stop change of the hard participant's).
    event_s: float = 0.035
    twist_abs: float = 1e-6      # m/s and rad/s
    # Share of recorded twists that must find their match. With the safety node on the live station
    # alone loads 2 cores to ~7 and live robot_twist's answers jitter more: the row6 reference session, recorded
    # twice, matched 93.5 % and 94.9 % (97-98 % for the Table 1 sessions); beliefs stay exact and every event
    # within event_s, which are the primary checks.
    twist_match: float = 0.92


@dataclass
class Recorded:
    """The tool's inputs as they arrived, and its recorded outputs, from one bag (times in s, bag time)."""

    data: BagData
    inputs: list[tuple[float, str, Any]]                         # (t, canonical topic, message), time order
    beliefs: dict[float, tuple[float, FloatArray]]               # sample time (header stamp) -> (t, probabilities)
    goals: list[tuple[float, tuple[int, ...], tuple[int, ...], tuple[bool, ...]]]
    stops: list[tuple[float, bool]]
    twists: list[tuple[float, FloatArray]]
    end_s: float
    problems: list[str] = field(default_factory=list)
    controller: str = "tool"        # who published the possible goals: "tool" (robot_goal / tool) or "baseline"
    timers: list[tuple[float, FloatArray]] = field(default_factory=list)   # (t, Algorithm I timers per WP), as recorded
    params: dict[str, Any] | None = None   # the tool's parameter blocks as recorded (session/params), if any


def rec_controller_baseline(data: BagData, bag_topic: dict[str, str]) -> bool:
    """The possible goals of this bag come from the Algorithm 2 baseline node (which has no beliefs)."""
    callers = data.publishers.get(bag_topic["/robot/possible_goals"], set())
    return any(c.rstrip("/").endswith("baseline") for c in callers)


def load(path: str, remap: dict[str, str] | None = None, until_s: float | None = None, timing: str = "stamps") -> Recorded:
    """Read a bag. ``remap``: canonical topic -> the bag's topic (a user's own names); ``timing``: "stamps"
    or "bag" (module docstring). Raises BagError naming what is missing; readable parts of a damaged bag
    still load (``problems`` says what was not)."""
    if timing not in ("stamps", "bag"):
        raise ValueError(f"timing must be 'stamps' or 'bag', got {timing!r}")
    remap = remap or {}
    bag_topic = {t: remap.get(t, t) for t in [*INPUTS, *OUTPUTS, CLOCK]}
    data = read_topics(path, [*bag_topic.values(), PARAMS])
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
    if "/robot/ee_pose" not in [canonical.get(t) for t in data.types] and \
            "/robot/ee_pose_stamped" not in [canonical.get(t) for t in data.types]:
        missing.append("/robot/ee_pose (or /robot/ee_pose_stamped)")
    if missing:
        shown = ", ".join(f"{t} ({ty})" for t, ty in sorted(data.types.items())) or "none"
        raise BagError(f"{path}: the tool's inputs {missing} are not in the bag (remap them if they have other names); "
                       f"its topics: {shown}")
    for topic in ("/human/goal_belief", "/robot/possible_goals", "/robot/stop"):
        if rec_controller_baseline(data, bag_topic) and topic == "/human/goal_belief":
            continue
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
    rows = {canonical[k]: v for k, v in data.messages.items() if k in canonical}
    stamps = timing == "stamps"

    def when(t: float, m: Any) -> float:
        return _when(stamps, t, m)

    inputs: list[tuple[float, str, Any]] = []
    for topic, msgs in rows.items():
        if topic not in INPUTS:
            continue
        if stamps and topic in ("/human/hand_pose", "/robot/ee_pose") and rows.get(topic + "_stamped"):
            continue   # the stamped twin carries the same sample, with its time
        if topic == "/human/hand_pose_stamped" and not stamps and rows.get("/human/hand_pose"):
            # timed by the bag: the plain Pose is the sample; the stamped twin only gives 'stamp' timing its stamps
            inputs += [(t, topic, m) for t, m in msgs]
            continue
        if topic in ARRIVAL_TIMED:
            inputs += [(t, topic, m) for t, m in msgs]
            continue
        inputs += [(when(t, m), topic, m) for t, m in msgs]
    inputs = sorted((r for r in inputs if r[0] <= end), key=lambda r: r[0])
    beliefs, goals, timers, stops, twists = _outputs(rows, stamps, end,
                                                     stamped_twist=bool(rows.get("/robot/twist_stamped")) and
                                                     (stamps or not rows.get("/robot/twist")))
    controller = "baseline" if rec_controller_baseline(data, bag_topic) else "tool"
    params = None
    if data.messages.get(PARAMS):
        try:
            params = yaml.safe_load(data.messages[PARAMS][-1][1].data).get("tool")
            # Runtime state the nodes keep on the parameter server (restart markers, saved timers), not parameters.
            for block in (params or {}).values():
                if isinstance(block, dict):
                    for key in RUNTIME_KEYS:
                        block.pop(key, None)
            for name, keys in PREDATED.items():
                block = (params or {}).get(name)
                if isinstance(block, dict):
                    for key, value in keys.items():
                        block.setdefault(key, value)
        except (yaml.YAMLError, AttributeError) as exc:
            problems.append(f"{PARAMS}: not readable YAML ({exc}); pass the profile explicitly")
    return Recorded(data, inputs, beliefs, goals, stops, twists, end, problems, controller, params=params, timers=timers)


# Inputs whose header stamp is when they were *measured*, not sent: perception stamps the WP poses with the image
# they come from, ~0.05-0.2 s before it publishes them. The live tool uses them on arrival, so the replay takes
# them at the bag's receive time (by the stamp, a re-published WP pose reached hand samples the live predictor
# had already processed without it: table1_crash, 2026-12-16). /safety/status is stamped when the monitor decided;
# robot_twist's held-goal set-aside times it by its arrival (1 s of held verdicts, counted in 10 ms cycles), so by
# the stamp a verdict reached the replayed twist a cycle or more before it reached the live one.
ARRIVAL_TIMED = frozenset({"/workpieces/poses", "/safety/status"})


def _when(stamps: bool, t: float, m: Any) -> float:
    """A header stamp (when timing by stamps and the message has a non-zero one), else the bag time ``t``."""
    header = getattr(m, "header", None)
    if stamps and header is not None and (header.stamp.sec or header.stamp.nanosec):
        return stamp_sec(header.stamp)
    return t


def _outputs(rows: dict[str, list[tuple[float, Any]]], stamps: bool, end: float, stamped_twist: bool) -> tuple[
        dict[float, tuple[float, FloatArray]], list[tuple[Any, ...]], list[tuple[float, FloatArray]],
        list[tuple[float, bool]], list[tuple[float, FloatArray]]]:
    """The tool's outputs recorded up to bag time ``end`` (canonical topic -> (bag time, message) rows): beliefs by
    stamp key, possible-goal states, timers and stops sorted by time; twists in bag order, from
    /robot/twist_stamped when ``stamped_twist``, else /robot/twist (always at bag time)."""
    def when(t: float, m: Any) -> float:
        return _when(stamps, t, m)

    beliefs = {_stamp_key(stamp_sec(m.header.stamp)): (when(t, m), np.array(m.probabilities, dtype=float))
               for t, m in rows.get("/human/goal_belief", []) if t <= end}
    goal_rows = [(t, m) for t, m in rows.get("/robot/possible_goals", []) if t <= end]
    goals = sorted(((when(t, m), tuple(int(v) for v in m.wp_indices), tuple(int(v) for v in m.constraints),
                     tuple(bool(v) for v in m.done)) for t, m in goal_rows), key=lambda r: r[0])
    timers = sorted(((when(t, m), np.array(m.timers_s, dtype=float)) for t, m in goal_rows), key=lambda r: r[0])
    stops = sorted(((when(t, m), bool(m.stop)) for t, m in rows.get("/robot/stop", []) if t <= end), key=lambda r: r[0])
    if stamped_twist:
        twists = [(when(t, m), np.array([m.twist.linear.x, m.twist.linear.y, m.twist.linear.z, m.twist.angular.x,
                                         m.twist.angular.y, m.twist.angular.z], dtype=float))
                  for t, m in rows["/robot/twist_stamped"] if t <= end]
    else:
        twists = [(t, np.array(m.data, dtype=float)) for t, m in rows.get("/robot/twist", []) if t <= end]
    return beliefs, goals, timers, stops, twists


def _stamp_key(t: float) -> float:
    """Belief time as a key: the sample time rounded to 1 us (ROS Time has ns; floats differ in the last bits)."""
    return round(t, 6)


def _xyz(p: Any) -> FloatArray:
    return np.array([p.position.x, p.position.y, p.position.z], dtype=float)


def _quat(p: Any) -> FloatArray:
    return np.array([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w], dtype=float)


def _apply(inputs: ToolInputs, topic: str, m: Any, hand_time_source: str, plain_hand: bool) -> None:
    """Fold one recorded message into ``inputs``. ``plain_hand``: the plain /human/hand_pose is among the
    replayed inputs (then the stamped twin only serves 'stamp' timing)."""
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
    elif topic == "/human/hand_pose_stamped":
        if hand_time_source == "stamp":
            inputs.hands.append((_xyz(m.pose), stamp_sec(m.header.stamp)))
        elif not plain_hand:   # timed by its stamp, used as the receipt time ('receipt' timing)
            inputs.hands.append((_xyz(m.pose), None))
    elif topic == "/robot/ee_pose":
        inputs.ee_pose = (_xyz(m), _quat(m))
    elif topic == "/robot/ee_pose_stamped":
        inputs.ee_pose = (_xyz(m.pose), _quat(m.pose))
    elif topic == "/robot/goal_done":
        inputs.goal_done.append(int(m.data))
    elif topic == "/human/task_done":
        inputs.task_done.append(int(m.data))
    elif topic == "/safety/status":
        inputs.safety_held = bool(m.enabled) and holds_arm(float(m.scale), str(m.reason))


@dataclass
class Recomputed:
    beliefs: dict[float, tuple[float, FloatArray]]
    goals: list[tuple[float, tuple[int, ...], tuple[int, ...], tuple[bool, ...]]]
    stops: list[tuple[float, bool]]
    twists: list[tuple[float, FloatArray]]
    cycles: int
    core_s: float                      # wall time inside ToolCore.step, s
    hands_not_seen: int = 0            # hand samples skipped: the live predictor never processed them (as_seen)


@dataclass
class _Goals:
    possible: tuple[int, ...]
    constraints: Any
    done: Any


@dataclass
class _Stop:
    stop: bool


@dataclass
class _Twist:
    twist: FloatArray


@dataclass
class _Out:
    beliefs: list[Any]
    goals: _Goals | None
    stop: _Stop
    twist: _Twist


class _BaselineAdapter:
    """BaselineCore behind ToolCore's step signature (Algorithm 2 has no beliefs and never stops)."""

    def __init__(self, params: BaselineParams) -> None:
        self.core = BaselineCore(params)

    def step(self, now: float, inputs: ToolInputs) -> _Out:
        out = self.core.step(now, BaselineInputs(goal_poses=inputs.goal_poses, constraints=inputs.constraints,
                                                 goal_done=inputs.goal_done, task_done=inputs.task_done,
                                                 ee_pose=inputs.ee_pose))
        goals = _Goals(out.possible, out.constraints, out.done) if out.constraints.size else None
        return _Out([], goals, _Stop(False), _Twist(out.twist))


def replay(rec: Recorded, params: ToolParams | BaselineParams, cycle_s: float = 0.01,
           progress: Callable[[float], None] | None = None, as_seen: bool = True) -> Recomputed:
    """The controller (ToolCore, or BaselineCore for BaselineParams) over the recorded inputs, one cycle
    per ``cycle_s`` of bag time. ``as_seen`` (tracker-stamped hand timing, beliefs recorded): skip the hand
    samples the live predictor published no belief for: on a loaded machine its subscriber queue drops
    samples (a Table 1 bag on 2 busy cores: 20 in a row), and the recursive belief would differ after."""
    import time

    core: Any = _BaselineAdapter(params) if isinstance(params, BaselineParams) else ToolCore(params)
    hand_time_source = params.hand_time_source if isinstance(params, ToolParams) else "receipt"
    beliefs: dict[float, tuple[float, FloatArray]] = {}
    goals, stops, twists = [], [], []
    k_in, n_in = 0, len(rec.inputs)
    plain_hand = any(topic == "/human/hand_pose" for _, topic, _ in rec.inputs)
    skip_unseen = as_seen and hand_time_source == "stamp" and bool(rec.beliefs)
    not_seen = 0
    first_belief = min(rec.beliefs) if rec.beliefs else math.inf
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
            k_in += 1
            if skip_unseen and topic == "/human/hand_pose_stamped":
                key = _stamp_key(stamp_sec(m.header.stamp))
                if key not in rec.beliefs and key >= first_belief:   # before the first belief: no WP poses yet
                    not_seen += 1
                    continue
            _apply(inputs, topic, m, hand_time_source, plain_hand)
        w0 = time.perf_counter()
        out = core.step(now, inputs)
        core_s += time.perf_counter() - w0
        cycles += 1
        for b in out.beliefs:
            beliefs[_stamp_key(b.time_s)] = (now, np.asarray(b.probabilities, dtype=float))
        if out.goals is not None:
            g = out.goals
            goals.append((now, tuple(int(v) for v in g.possible), tuple(int(v) for v in g.constraints),
                          tuple(bool(v) for v in g.done)))
        stops.append((now, bool(out.stop.stop)))
        twists.append((now, np.asarray(out.twist.twist, dtype=float).copy()))
        if progress is not None and cycles % 500 == 0:
            progress(now)
        k += 1
    return Recomputed(beliefs, goals, stops, twists, cycles, core_s, not_seen)


def _changes(rows: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    for r in rows:
        if not out or r[1:] != out[-1][1:]:
            out.append(r)
    return out


@dataclass
class Diff:
    beliefs_compared: int = 0
    beliefs_missing: int = 0                         # recorded beliefs the replay did not produce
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
    live_holds: list[tuple[float, float, int]] = field(default_factory=list)   # live_timer_holds of the recording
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
        return (self.belief_max_err <= tol.belief_abs and self.beliefs_missing <= 0.02 * max(self.beliefs_compared, 1)
                and self.goal_sequence_equal and self.goal_max_shift_s <= tol.event_s
                and self.stop_sequence_equal and self.stop_max_shift_s <= tol.event_s
                and self.twist_match_share >= tol.twist_match)

    def report(self) -> str:
        tol = self.tolerances
        fd = self.first_divergence_s

        def mark(good: bool) -> str:
            return "ok" if good else "DIFFERS"

        lines = [
            f"beliefs: {self.beliefs_compared} hand samples compared ({self.beliefs_missing} recorded beliefs not "
            f"recomputed), max |dP| {self.belief_max_err:.2e} (tolerance {tol.belief_abs:g}) "
            f"{mark(self.belief_max_err <= tol.belief_abs and self.beliefs_missing <= 0.02 * max(self.beliefs_compared, 1))}",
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
            *([f"live Algorithm I held a running timer (belief stale at robot_goal) {len(self.live_holds)} times, "
               f"{sum(h[1] for h in self.live_holds):.2f} s in all: "
               + ", ".join(f"WP {j} at {t:.2f} s for {d:.2f} s" for t, d, j in self.live_holds[:6])
               + ("; a freeing time that differs by that much comes from the live graph's timing, not the core"
                  if self.live_holds else "")] if self.live_holds else []),
            f"verdict: {'MATCH' if self.ok else 'MISMATCH'}",
        ]
        return "\n".join(lines)


def live_timer_holds(rec: Recorded, min_s: float = 0.1) -> list[tuple[float, float, int]]:
    """(start s, duration s, WP) of each stretch in which the live Algorithm I kept a running timer (0 <
    timer < T_min) unchanged: the live robot_goal found the belief stale (late on a loaded machine, or a
    tracking gap). Offline, where a stale belief comes only from the hand samples, such holds do not
    happen: they explain a freeing time that differs."""
    t_min = None
    for _, topic, m in rec.inputs:
        if topic == "/human/min_task_time":
            t_min = np.array(m.data, dtype=float)
    out: list[tuple[float, float, int]] = []
    if t_min is None or not rec.timers:
        return out
    n = len(t_min)
    since: list[tuple[float, float] | None] = [None] * n   # (start time, value) of an unchanged running timer
    for t, timers in rec.timers:
        if timers.shape != (n,):
            continue
        for j in range(n):
            v = float(timers[j])
            running = 0.0 < v < t_min[j] - 1e-6
            s0 = since[j]
            if running and s0 is not None and abs(v - s0[1]) < 1e-9:
                continue
            if s0 is not None and t - s0[0] >= min_s:
                out.append((s0[0], t - s0[0], j))
            since[j] = (t, v) if running else None
    return sorted(out)


def _timeline_diff(rec: list[tuple[Any, ...]], new: list[tuple[Any, ...]], skip_until: float,
                   until: float = math.inf, slack: float = 0.0) -> tuple[bool, float, float | None, int, int]:
    """(same sequence, max time shift, first bad time, n recorded, n recomputed) of two change timelines,
    each taken as its state at ``skip_until`` followed by its changes after it, up to ``until`` (recorded)
    and ``until + slack`` (recomputed). A recomputed change past the recorded ones within ``slack`` before
    ``until`` is not compared: its recorded counterpart may lie just after the cut."""
    def seq(rows: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
        ch = _changes(rows)
        before = [r for r in ch if r[0] < skip_until]
        return ([(skip_until, *before[-1][1:])] if before else []) + [r for r in ch if r[0] >= skip_until]

    a, b = seq([r for r in rec if r[0] <= until]), seq([r for r in new if r[0] <= until + slack])
    while len(b) > len(a) and b[-1][0] > until - slack:
        b.pop()
    same = [r[1:] for r in a] == [r[1:] for r in b]
    n = min(len(a), len(b))
    shifts = [abs(a[i][0] - b[i][0]) for i in range(n) if a[i][1:] == b[i][1:]]
    first_bad = next((a[i][0] for i in range(n) if a[i][1:] != b[i][1:]), None)
    if first_bad is None and len(a) != len(b):
        first_bad = (a if len(a) > n else b)[n][0]
    return same, max(shifts, default=0.0), first_bad, len(a), len(b)


def compare(rec: Recorded, new: Recomputed, tol: Tolerances | None = None, warmup_s: float = 2.0,
            tail_s: float = 1.0) -> Diff:
    """Recomputed vs recorded outputs. The first ``warmup_s`` after the recorded outputs begin are skipped
    for the timelines (the live nodes start at different instants), and the last ``tail_s`` of the bag
    for everything (roslaunch stops the nodes one by one when the session ends: the last samples reach
    some nodes and not others)."""
    tol = tol or Tolerances()
    d = Diff(tolerances=tol, live_holds=live_timer_holds(rec))
    until = rec.end_s - tail_s
    for key, (t, p) in sorted(rec.beliefs.items()):
        if t > until:
            continue
        q = new.beliefs.get(key)
        if q is None or q[1].shape != p.shape:
            d.beliefs_missing += 1
            if d.belief_first_bad_s is None:
                d.belief_first_bad_s = t
            continue
        err = float(np.max(np.abs(q[1] - p)))
        d.beliefs_compared += 1
        if err > d.belief_max_err:
            d.belief_max_err = err
        if err > tol.belief_abs and d.belief_first_bad_s is None:
            d.belief_first_bad_s = t
    start = (rec.goals[0][0] if rec.goals else 0.0) + warmup_s
    same, shift, bad, na, nb = _timeline_diff(rec.goals, new.goals, start, until, tol.event_s)
    d.goal_sequence_equal, d.goal_max_shift_s, d.goal_first_bad_s, d.goal_changes = same, shift, bad, (na, nb)
    if d.goal_first_bad_s is None and shift > tol.event_s:
        d.goal_first_bad_s = start
    start_stop = (rec.stops[0][0] if rec.stops else 0.0) + warmup_s
    same, shift, bad, na, nb = _timeline_diff(rec.stops, new.stops, start_stop, until, tol.event_s)
    d.stop_sequence_equal, d.stop_max_shift_s, d.stop_first_bad_s, d.stop_changes = same, shift, bad, (na, nb)
    if new.twists:
        times = np.array([t for t, _ in new.twists])
        values = np.array([w for _, w in new.twists])
        for t, w in rec.twists:
            if t < start or t > until or w.shape != (6,):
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


def outputs_of(path: str, timing: str = "stamps") -> Recomputed:
    """The tool outputs recorded in a bag (e.g. a live replay's, replay.launch ``out``) in the form of a
    replay's result, so that ``compare`` diffs one live run against another."""
    data = read_topics(path, list(OUTPUTS))
    if not any(data.messages.get(t) for t in ("/human/goal_belief", "/robot/possible_goals", "/robot/stop")):
        raise BagError(f"{path}: no tool outputs recorded (topics: {sorted(data.types) or 'none'})")
    stamps = timing == "stamps"
    rows = data.messages
    beliefs, goals, _, stops, twists = _outputs(rows, stamps, float("inf"),
                                                stamped_twist=stamps and bool(rows.get("/robot/twist_stamped")))
    twists.sort(key=lambda r: r[0])
    return Recomputed(beliefs, goals, stops, twists, cycles=0, core_s=0.0)
