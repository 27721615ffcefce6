"""The tool's nodes: thin drivers of ``hrc_tool.tool.core`` (time-stamp arrivals, call, publish).

The paper's graph (the default): human_goal_prediction -> robot_goal, robot_stop, robot_twist, each
node owning one step of the core. The single-process ``tool`` node runs the whole ``ToolCore`` with
the same topics (``tool.launch single_process:=true``): no transport hops between the steps.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, TwistStamped
from std_msgs.msg import Bool, Float32MultiArray, Float64MultiArray, Int32, Int32MultiArray

from hrc_common.geometry import FloatArray, yaw_of_quats
from hrc_common.log_throttle import fault_class
from hrc_tool.msg import GoalBelief, PoseArrays, PossibleGoals, RobotStop, SafetyStatus, TwistStatus
from hrc_tool.ros import convert
from hrc_tool.ros.node_utils import (
    base_frame,
    expected,
    guarded,
    init_node,
    load_params,
    note,
    param,
    parsed,
    probability_threshold,
    publish,
    report,
    warn,
)
from hrc_tool.safety.ssm import holds_arm
from hrc_tool.tool.core import (
    BeliefOut,
    GoalsOut,
    GoalStateSchedule,
    GoalStep,
    GoalStepParams,
    PredictionStep,
    ReadyDebounce,
    StopOut,
    StopStep,
    StopStepParams,
    ToolCore,
    ToolInputs,
    ToolParams,
    TwistOut,
    TwistStep,
    TwistStepParams,
    timer_cycle_due,
)
from hrc_tool.tool.policy import PolicyParams, Retreat
from hrc_tool.tool.prediction import PredictionParams
from hrc_tool.tool.robot_goals import RobotGoalParams

BELIEF_TOPIC = "human/goal_belief"
# A belief per hand sample, also a recording stream (bags, the replay comparisons): 100 messages (3 s at 30 Hz) are
# queued for a writer thread starved for a moment, so that a burst of samples on a loaded machine loses no belief.
BELIEF_QUEUE = 100
HAND_STAMPED_QUEUE = 100   # stamped hand samples kept for a starved prediction (below)
GOALS_TOPIC = "robot/possible_goals"
STOP_TOPIC = "robot/stop"
STATE_PARAM = "~state"


# --- shared plumbing -------------------------------------------------------------------------


def log_problem(why: str) -> None:
    if why:
        report(why)


def held_note(held: str) -> None:
    """Algorithm I's timers held: waiting for the first belief ("no human goal belief yet") is the start-up's
    expected state (information); a stale or mismatched belief later is a fault the user may have to act on."""
    if held.startswith("no ") and held.endswith(" yet"):
        expected(f"{held}: Algorithm I timers held")
    else:
        warn(f"{held}: Algorithm I timers held")


def subscribe_hand(time_source: str, on_hand: Callable[[Pose], None], on_stamped: Callable[[PoseStamped], None]) -> None:
    """receipt (paper): human/hand_pose (Pose), timed on arrival. stamp: human/hand_pose_stamped, timed by its
    header.stamp, so that bursts from a loaded machine or network keep the tracker's real sample spacing."""
    if time_source == "receipt":
        rospy.Subscriber("human/hand_pose", Pose, guarded(on_hand), queue_size=10, tcp_nodelay=True)
    else:
        # Each stamped sample is folded in at its own stamp, however late it is handled: 3 s of a 30 Hz tracker are
        # kept while the node is starved.
        rospy.Subscriber("human/hand_pose_stamped", PoseStamped, guarded(on_stamped), queue_size=HAND_STAMPED_QUEUE,
                         tcp_nodelay=True)


def belief_msg(out: BeliefOut, frame: str) -> GoalBelief:
    msg = GoalBelief()
    msg.header.stamp = rospy.Time.from_sec(out.time_s)
    msg.header.frame_id = frame
    msg.probabilities = out.probabilities.tolist()
    msg.most_likely = out.most_likely
    msg.hand_seq = out.hand_seq
    msg.new_reach = out.new_reach
    msg.start_point = Point(*map(float, out.start_point))
    return msg


def goals_msg(out: GoalsOut, now: float) -> PossibleGoals:
    msg = PossibleGoals()
    msg.header.stamp = rospy.Time.from_sec(now)
    msg.wp_indices = list(out.possible)
    msg.constraints = out.constraints.tolist()
    msg.timers_s = out.timers_s.tolist()
    msg.done = out.done.tolist()
    msg.all_done = out.all_done
    msg.violations = out.violations
    msg.stalled = list(out.stalled)
    return msg


def stop_msg(out: StopOut, now: float) -> RobotStop:
    msg = RobotStop()
    msg.header.stamp = rospy.Time.from_sec(now)
    msg.stop = out.stop
    msg.reason = out.reason
    return msg


class TwistPublisher:
    """robot/twist (Float64MultiArray), its REP 147 twin robot/twist_stamped, and robot_twist/status."""

    def __init__(self) -> None:
        self.frame = base_frame()
        self.pub = rospy.Publisher("robot/twist", Float64MultiArray, queue_size=10)
        self.pub_stamped = rospy.Publisher("robot/twist_stamped", TwistStamped, queue_size=10)
        self.pub_status = rospy.Publisher("robot_twist/status", TwistStatus, queue_size=10)
        # tool/ready: true while the tool has every input fresh (the operator's "go" for the human).
        self.pub_ready = rospy.Publisher(READY_TOPIC, Bool, queue_size=1, latch=True)
        self.readiness = ReadyDebounce()

    def publish_ready(self, out: TwistOut, now: float) -> None:
        """Latch tool/ready on every change of ``ReadyDebounce``."""
        first = self.readiness.ready is None
        ready = self.readiness.update(out.waiting, now)
        if ready is None:
            return
        if ready:
            note("tool ready (every input present)")   # throttled: a flood can make it flap
        elif not first:
            warn(f"tool not ready: {out.waiting}")
        publish(self.pub_ready, Bool(data=ready))

    def publish(self, out: TwistOut, now: float) -> None:
        self.publish_ready(out, now)
        stamp = rospy.Time.from_sec(now)
        publish(self.pub, Float64MultiArray(data=out.twist.tolist()))
        stamped = TwistStamped()
        stamped.header.stamp = stamp
        stamped.header.frame_id = self.frame
        stamped.twist = convert.make_twist(out.twist)
        publish(self.pub_stamped, stamped)
        status = TwistStatus()
        status.header.stamp = stamp
        status.belief_hand_seq = out.belief_seq
        status.target_wp = out.target_wp
        status.zero = out.zero
        status.reason = out.reason
        publish(self.pub_status, status)


READY_TOPIC = "tool/ready"


TOOL_BLOCKS = ("human_goal_prediction", "robot_goal", "robot_stop", "robot_twist")


def parsed_ee_pose(msg: Pose) -> tuple[FloatArray, FloatArray] | None:
    """The EE pose as (xyz, quat), or None after a rate-limited error."""
    return parsed("robot/ee_pose", lambda: convert.pose_to_arrays("robot/ee_pose", msg))


class CycleOnInputOrRate:
    """A controller node that runs ``cycle()`` on each triggering input (an EE pose) and, when none comes, at
    ``rate_hz``: the timer fires every 1 / rate_hz s and cycles when ``timer_cycle_due`` says so."""

    rate_hz: float
    last_publish: float

    def cycle(self) -> None:
        raise NotImplementedError

    def on_timer(self, _event: Any) -> None:
        if timer_cycle_due(rospy.get_time(), self.last_publish, self.rate_hz):
            self.cycle()


def load_tool_params() -> ToolParams:
    """The four nodes' parameter blocks as one ToolParams, for the single-process node: tool.launch loads
    the same YAML at the launch namespace, so the blocks sit relative to this node's namespace, exactly
    where the four nodes find them as private parameters. Built by the same ``ToolParams.from_config``
    as a lockstep run from tool.yaml; an unknown or invalid key is fatal."""
    config: dict[str, Any] = {name: dict(rospy.get_param(name, {})) for name in TOOL_BLOCKS}
    config["robot_goal"].pop(STATE_PARAM.lstrip("~"), None)   # robot_goal's saved restart state, not a parameter
    config["human_goal_prediction"].pop(INSTANCE_PARAM.lstrip("~"), None)   # the four-node prediction's restart mark
    config["probability_threshold"] = probability_threshold()
    try:
        return ToolParams.from_config(config)
    except ValueError as exc:
        raise _fatal(f"invalid parameter: {exc}") from exc


def _fatal(message: str) -> SystemExit:
    rospy.logfatal(f"{rospy.get_name()}: {message}")
    return SystemExit(2)


class GoalStateSaver:
    """robot_goal's restart state on the parameter server (``~state``): ``GoalStateSchedule`` decides
    when and what; this writes it, outside the step's lock (one call to the master)."""

    def __init__(self, step: GoalStep) -> None:
        self.schedule = GoalStateSchedule(step)
        self.store_lock = threading.Lock()

    def state(self, now: float, force: bool = False) -> tuple[int, dict[str, Any]] | None:
        """Under the step's lock: the record to store now (numbered), or None if nothing needs saving."""
        return self.schedule.record(now, force)

    def store(self, record: tuple[int, dict[str, Any]] | None) -> None:
        """Outside the step's lock; skips a record older than one already stored."""
        if record is None:
            return
        with self.store_lock:
            if self.schedule.claim(record[0]):
                try:
                    rospy.set_param(STATE_PARAM, record[1])
                except OSError as exc:
                    # The master is down (killed, restarting): keep the node's timer thread alive (it publishes
                    # every possible-goals message); the next record is stored again.
                    report(f"restart state not saved, the master is unreachable ({exc}): retried on the next change",
                           fault="restart state not saved")
                    return
                self.schedule.stored(record[0])


INSTANCE_PARAM = "~instance"   # the master's run id, set by a node that started under it (not a parameter)


def is_respawn() -> bool:
    """True if this node already ran under this master's run (a respawn after a crash or a kill). Marks
    ``~instance`` with the run id, so that the next start of the node knows."""
    run_id = str(rospy.get_param("/run_id", ""))
    before = rospy.get_param(INSTANCE_PARAM, None)
    rospy.set_param(INSTANCE_PARAM, run_id)
    return before is not None and str(before) == run_id


# --- the paper's four nodes ------------------------------------------------------------------


class HumanGoalPredictionNode:
    """The belief per hand sample. After a respawn (the node ran before under this master) the predictor
    starts from the prior, and its first beliefs are near uniform: in the paper's continuous timer mode
    they would restart robot_goal's timer of the WP the human is working on (who may then leave before a
    second T_min: the constraint stalls). So a respawned node publishes no belief until it has folded in
    ``~restart_warmup_s`` of hand samples (sample time) and the belief is decided (some WP above P^T), or
    ``~restart_warmup_max_s`` have passed (a hand on no WP); meanwhile the consumers see a stale belief:
    robot_goal holds its timers, robot_stop stops, the twist is zero. ``restart_warmup_s`` 0 = at once.
    The rule is ``PredictionStep.start_warmup`` (the single-process node uses it too)."""

    def __init__(self) -> None:
        self.frame = base_frame()
        params = load_params(PredictionParams)
        warmup_s = float(param("restart_warmup_s", 0.3))
        warmup_max_s = float(param("restart_warmup_max_s", 1.0))
        threshold = probability_threshold()
        # receipt (paper): human/hand_pose (Pose), timed on arrival. stamp: human/hand_pose_stamped, timed by
        # header.stamp, so bursts from a loaded machine or network keep the tracker's real sample spacing.
        time_source = str(param("hand_time_source", "receipt"))
        try:
            self.step = PredictionStep(params, time_source)
            self.step.start_warmup(warmup_s, warmup_max_s, threshold)   # checks the values on every start
        except ValueError as exc:
            raise _fatal(f"~hand_time_source / ~restart_warmup_s: {exc}") from exc
        if not is_respawn():
            self.step.start_warmup(0.0, warmup_max_s, threshold)
        elif warmup_s > 0.0:
            rospy.logwarn(f"{rospy.get_name()}: restart: no belief until {warmup_s:g} s of hand samples are folded in "
                          f"and some WP is above P^T {threshold:g} (at most {warmup_max_s:g} s)")
        self.lock = threading.Lock()
        self.pub = rospy.Publisher(BELIEF_TOPIC, GoalBelief, queue_size=BELIEF_QUEUE)
        rospy.Subscriber("workpieces/poses", PoseArray, guarded(self.on_workpieces), queue_size=1)
        subscribe_hand(time_source, self.on_hand, self.on_hand_stamped)
        rospy.loginfo(f"{rospy.get_name()}: {params}, hand time source {time_source}")

    def on_workpieces(self, msg: PoseArray) -> None:
        arrays = parsed("workpieces/poses", lambda: convert.pose_array_to_arrays("workpieces/poses", msg))
        if arrays is None:
            return
        xyz, quat = arrays
        with self.lock:
            why = self.step.workpieces(xyz, yaw_of_quats(quat))
        log_problem(why)
        if not why:
            note(f"{len(xyz)} workpieces")   # on every accepted message: throttled (10 Hz under a flood)

    def on_hand(self, msg: Pose, stamp: float | None = None) -> None:
        now = rospy.get_time()
        xyz = parsed("human/hand_pose", lambda: convert.hand_position("human/hand_pose", msg))
        if xyz is None:
            return
        with self.lock:
            out, why = self.step.hand(now, xyz, stamp)
            warmed_up, self.step.warmed_up = self.step.warmed_up, ""
        if out is None:
            if why:   # no reason: held back by the restart warm-up
                # Hand samples before the first WP poses are the start-up's race (the tracker starts first);
                # a WP source that never comes is the warning of /tool/ready ("tool not ready: ...").
                (expected if why.startswith("no workpieces") else report)(why)
            return
        if warmed_up:
            rospy.loginfo(f"{rospy.get_name()}: {warmed_up}")
        publish(self.pub, belief_msg(out, self.frame))

    def on_hand_stamped(self, msg: PoseStamped) -> None:
        self.on_hand(msg.pose, msg.header.stamp.to_sec())


def subscribe_belief(lock: threading.Lock, feed: Callable[[float, list[float], int], str],
                     then: Callable[[], None] | None = None) -> None:
    """The belief input of robot_goal, robot_stop and robot_twist: stamped on arrival, validated by the step."""

    def on_belief(msg: GoalBelief) -> None:
        with lock:
            why = feed(rospy.get_time(), list(msg.probabilities), int(msg.hand_seq))
        log_problem(why)
        if then is not None and not why:
            then()

    rospy.Subscriber(BELIEF_TOPIC, GoalBelief, guarded(on_belief), queue_size=10, tcp_nodelay=True)


class RobotGoalNode:
    """Algorithm I. Done goals and freed constraints are kept across a node restart through the
    parameter server (``~state``), restored when the same task definition arrives again."""

    def __init__(self) -> None:
        algorithm = load_params(RobotGoalParams)
        params = GoalStepParams(RobotGoalParams(probability_threshold(), algorithm.timer_mode),
                                param("belief_timeout_s", 0.5, positive=True), param("stall_after_s", 10.0, positive=True),
                                param("stall_min_dwell_s", 1.0, positive=True), bool(param("accept_task_done", False)))
        rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.step = GoalStep(params)
        self.saver = GoalStateSaver(self.step)
        saved = rospy.get_param(STATE_PARAM, None)
        if saved:
            self.step.restore(saved)
            timers = {j: round(t, 2) for j, t in enumerate(saved.get("timers", [])) if t > 0}
            rospy.logwarn(f"{rospy.get_name()}: restart: will restore done {saved.get('done')}, freed {saved.get('freed')}, "
                          f"timers {timers} s when the same constraints arrive")
        self.pub = rospy.Publisher(GOALS_TOPIC, PossibleGoals, queue_size=10)
        subscribe_belief(self.lock, lambda now, p, _seq: self.step.belief_in(now, p))
        rospy.Subscriber("workpieces/constraints", Int32MultiArray, guarded(self.on_constraints), queue_size=1)
        rospy.Subscriber("human/min_task_time", Float32MultiArray, guarded(self.on_min_task_time), queue_size=1)
        rospy.Subscriber("robot/goal_done", Int32, guarded(self.on_goal_done), queue_size=20)
        if params.accept_task_done:  # the participant always reports task_done; only a configured recovery listens
            rospy.Subscriber("human/task_done", Int32, guarded(self.on_task_done), queue_size=20)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate_hz), guarded(self.on_timer), reset=True)

    def on_task_done(self, msg: Int32) -> None:
        with self.lock:
            why = self.step.task_done(int(msg.data))
            record = self.saver.state(rospy.get_time(), force=True)
        self.saver.store(record)
        if why.startswith("human/task_done"):
            rospy.logwarn(f"{rospy.get_name()}: {why}")
        else:
            report(why)

    def on_constraints(self, msg: Int32MultiArray) -> None:
        with self.lock:
            log_problem(self.step.constraints(convert.int_array(msg)))
            record = self.saver.state(rospy.get_time(), force=True)
        self.saver.store(record)

    def on_min_task_time(self, msg: Float32MultiArray) -> None:
        with self.lock:
            log_problem(self.step.min_task_time(convert.float_array(msg)))
            record = self.saver.state(rospy.get_time(), force=True)
        self.saver.store(record)

    def on_goal_done(self, msg: Int32) -> None:
        with self.lock:
            result = self.step.goal_done(int(msg.data))
            record = self.saver.state(rospy.get_time(), force=True) if result.accepted else None
        self.saver.store(record)
        if result.error:
            rospy.logerr(f"{rospy.get_name()}: {result.error}") if result.violation else report(result.error)
        if result.accepted:
            rospy.loginfo(f"{rospy.get_name()}: robot goal on WP {msg.data} done")
        elif not self.step.configured and not result.error:
            rospy.logwarn(f"{rospy.get_name()}: robot/goal_done {msg.data} before the task definition: kept, applied when "
                          "constraints and min_task_time arrive")

    def on_timer(self, _event: Any) -> None:
        now = rospy.get_time()
        with self.lock:
            out = self.step.cycle(now)
            record = self.saver.schedule.after_cycle(now, out)
        self.saver.store(record)
        if out is None:
            expected("waiting for workpieces/constraints and human/min_task_time")
            return
        if out.held:
            held_note(out.held)
        if out.freed:
            rospy.loginfo(f"{rospy.get_name()}: constraints now {out.constraints.tolist()}")
        for why in out.new_stalled:
            rospy.logerr(f"{rospy.get_name()}: {why}")
        publish(self.pub, goals_msg(out, now))


RETREAT_PARAM = "robot_twist/retreat"   # robot_twist's block: the stops robot_stop hands to robot_twist's waiting pose


class RobotStopNode:
    """The stop rule; with robot_twist's ``retreat`` (read from its block, so the two nodes cannot disagree) the
    rule's stops after which robot_twist takes the arm to its waiting pose are published as false."""

    def __init__(self) -> None:
        try:
            params = StopStepParams(probability_threshold(), param("belief_timeout_s", 0.5, positive=True),
                                    param("goals_timeout_s", 0.5, positive=True), param("rule", "threshold"),
                                    release=Retreat(str(rospy.get_param(RETREAT_PARAM, "off"))))
        except ValueError as exc:
            rospy.logfatal(f"{rospy.get_name()}: invalid parameter: {exc}")
            raise SystemExit(2) from exc
        rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.step = StopStep(params)
        self.last: tuple[bool, str] | None = None
        self.pub = rospy.Publisher(STOP_TOPIC, RobotStop, queue_size=10)
        subscribe_belief(self.lock, lambda now, p, _seq: self.step.belief_in(now, p))
        rospy.Subscriber(GOALS_TOPIC, PossibleGoals, guarded(self.on_goals), queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate_hz), guarded(self.on_timer), reset=True)

    def on_goals(self, msg: PossibleGoals) -> None:
        with self.lock:
            self.step.goals_in(rospy.get_time(), msg.wp_indices, bool(msg.all_done))

    def on_timer(self, _event: Any) -> None:
        now = rospy.get_time()
        with self.lock:
            out = self.step.cycle(now)
        if (out.stop, fault_class(out.reason)) != self.last:   # a reason's numbers (an age) are no new state
            note(f"stop={out.stop} {out.reason}")
            self.last = (out.stop, fault_class(out.reason))
        publish(self.pub, stop_msg(out, now))


class RobotTwistNode(CycleOnInputOrRate):
    """Publishes on every EE pose and belief message, and at ``rate_hz`` when neither arrives. With
    ``human_aware`` it also takes human/hand_pose or human/hand_pose_stamped (a stale hand: the paper's goal
    choice, logged once)."""

    def __init__(self) -> None:
        params = TwistStepParams(load_params(PolicyParams), param("ee_pose_timeout_s", 0.2, positive=True),
                                 param("belief_timeout_s", 0.5, positive=True), param("goals_timeout_s", 0.5, positive=True),
                                 param("stop_timeout_s", 0.5, positive=True), param("hand_timeout_s", 0.5, positive=True))
        self.rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.step = TwistStep(params)
        self.out = TwistPublisher()
        self.last_publish = -np.inf
        rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, guarded(self.on_goal_poses), queue_size=1)
        rospy.Subscriber(GOALS_TOPIC, PossibleGoals, guarded(self.on_goals), queue_size=10, tcp_nodelay=True)
        rospy.Subscriber(STOP_TOPIC, RobotStop, guarded(self.on_stop), queue_size=10, tcp_nodelay=True)
        subscribe_belief(self.lock, self.step.belief_in, then=self.cycle)
        rospy.Subscriber("robot/ee_pose", Pose, guarded(self.on_ee_pose), queue_size=10, tcp_nodelay=True)
        if params.policy.held_switch_s > 0:   # the held-goal set-aside listens to the safety layer's verdicts
            rospy.Subscriber("safety/status", SafetyStatus, guarded(self.on_safety), queue_size=10, tcp_nodelay=True)
        if params.policy.human_aware:   # either hand topic (human_goal_prediction's hand_time_source picks one), timed on arrival
            rospy.Subscriber("human/hand_pose", Pose, guarded(self.on_hand), queue_size=10, tcp_nodelay=True)
            rospy.Subscriber("human/hand_pose_stamped", PoseStamped, guarded(lambda m: self.on_hand(m.pose)), queue_size=10,
                             tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.rate_hz), guarded(self.on_timer), reset=True)
        rospy.loginfo(f"{rospy.get_name()}: {params.policy}")

    def on_goal_poses(self, msg: PoseArrays) -> None:
        poses = parsed("workpieces/robot_goal_poses", lambda: convert.pose_arrays_to_list(msg))
        if poses is None:
            return
        with self.lock:
            log_problem(self.step.goal_poses_in(rospy.get_time(), poses))

    def on_goals(self, msg: PossibleGoals) -> None:
        with self.lock:
            self.step.goals_in(rospy.get_time(), msg.wp_indices, list(msg.constraints), bool(msg.all_done))

    def on_hand(self, msg: Pose) -> None:
        xyz = parsed("human/hand_pose", lambda: convert.hand_position("human/hand_pose", msg))
        if xyz is None:
            return
        with self.lock:
            self.step.hand_in(rospy.get_time(), xyz)

    def on_stop(self, msg: RobotStop) -> None:
        with self.lock:
            self.step.stop_in(rospy.get_time(), bool(msg.stop), msg.reason)

    def on_safety(self, msg: SafetyStatus) -> None:
        held = bool(msg.enabled) and holds_arm(float(msg.scale), msg.reason)
        with self.lock:
            self.step.safety_in(rospy.get_time(), held)

    def on_ee_pose(self, msg: Pose) -> None:
        parsed_value = parsed_ee_pose(msg)
        if parsed_value is None:
            return
        xyz, quat = parsed_value
        with self.lock:
            why = self.step.ee_pose(rospy.get_time(), xyz, quat)
        log_problem(why)
        self.cycle()

    def cycle(self) -> None:
        now = rospy.get_time()
        with self.lock:
            out, why = self.step.cycle(now)
            notice, self.step.notice = self.step.notice, ""
            info, self.step.info = self.step.info, ""
            self.last_publish = now
        log_problem(why)
        if notice:
            rospy.logwarn(f"{rospy.get_name()}: {notice}")
        if info:
            rospy.loginfo(f"{rospy.get_name()}: {info}")
        self.out.publish(out, now)


# --- the single-process node -----------------------------------------------------------------


class ToolNode:
    """All four steps in one process (``ToolCore``), the same topics as the four nodes.

    A hand sample runs prediction and the twist at once (as the four-node graph does on each belief); an
    EE pose runs the twist; the ``rate_hz`` timer runs Algorithm I and stop (publishing possible goals and
    stop) and the twist unless one was computed within 0.9 cycle (as robot_twist's timer). Parameters: the
    four nodes' blocks, read where they sit (the launch namespace)."""

    def __init__(self) -> None:
        params = load_tool_params()
        self.rate_hz = float(rospy.get_param("robot_goal/rate_hz", 100.0))
        self.frame = base_frame()
        self.lock = threading.Lock()
        self.core = ToolCore(params)
        self.saver = GoalStateSaver(self.core.goal)
        saved = rospy.get_param(STATE_PARAM, None)
        if saved:
            self.core.goal.restore(saved)
        if is_respawn():   # the prediction's warm-up as in human_goal_prediction (its parameter block)
            try:
                self.core.prediction.start_warmup(float(rospy.get_param("human_goal_prediction/restart_warmup_s", 0.3)),
                                                  float(rospy.get_param("human_goal_prediction/restart_warmup_max_s", 1.0)),
                                                  params.goal.algorithm.probability_threshold)
            except ValueError as exc:
                raise _fatal(f"human_goal_prediction/restart_warmup_s: {exc}") from exc
            rospy.logwarn(f"{rospy.get_name()}: restart: Algorithm I state restored, beliefs held back until decided")
        self.pending = ToolInputs()
        self.pub_belief = rospy.Publisher(BELIEF_TOPIC, GoalBelief, queue_size=BELIEF_QUEUE)
        self.pub_goals = rospy.Publisher(GOALS_TOPIC, PossibleGoals, queue_size=10)
        self.pub_stop = rospy.Publisher(STOP_TOPIC, RobotStop, queue_size=10)
        self.out = TwistPublisher()
        self.last_stop: tuple[bool, str] | None = None
        self.last_twist_s = -np.inf
        rospy.Subscriber("workpieces/poses", PoseArray, guarded(self.on_workpieces), queue_size=1)
        rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, guarded(self.on_goal_poses), queue_size=1)
        rospy.Subscriber("workpieces/constraints", Int32MultiArray, guarded(self.on_constraints), queue_size=1)
        rospy.Subscriber("human/min_task_time", Float32MultiArray, guarded(self.on_min_task_time), queue_size=1)
        rospy.Subscriber("robot/goal_done", Int32, guarded(self.on_goal_done), queue_size=20)
        if params.goal.accept_task_done:  # the participant always reports task_done; only a configured recovery listens
            rospy.Subscriber("human/task_done", Int32, guarded(self.on_task_done), queue_size=20)
        subscribe_hand(params.hand_time_source, self.on_hand, self.on_hand_stamped)
        rospy.Subscriber("robot/ee_pose", Pose, guarded(self.on_ee_pose), queue_size=10, tcp_nodelay=True)
        if params.twist.policy.held_switch_s > 0:
            rospy.Subscriber("safety/status", SafetyStatus, guarded(self.on_safety), queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.rate_hz), guarded(self.on_timer), reset=True)
        rospy.loginfo(f"{rospy.get_name()}: single-process tool, {params}")

    def on_safety(self, msg: SafetyStatus) -> None:
        with self.lock:
            self.pending.safety_held = bool(msg.enabled) and holds_arm(float(msg.scale), msg.reason)

    def on_workpieces(self, msg: PoseArray) -> None:
        arrays = parsed("workpieces/poses", lambda: convert.pose_array_to_arrays("workpieces/poses", msg))
        if arrays is None:
            return
        with self.lock:
            self.pending.workpieces_xyz, quat = arrays
            self.pending.workpieces_yaw = yaw_of_quats(quat)

    def on_goal_poses(self, msg: PoseArrays) -> None:
        poses = parsed("workpieces/robot_goal_poses", lambda: convert.pose_arrays_to_list(msg))
        if poses is None:
            return
        with self.lock:
            self.pending.goal_poses = poses

    def on_constraints(self, msg: Int32MultiArray) -> None:
        with self.lock:
            self.pending.constraints = convert.int_array(msg)

    def on_min_task_time(self, msg: Float32MultiArray) -> None:
        with self.lock:
            self.pending.min_task_time_s = convert.float_array(msg)

    def on_task_done(self, msg: Int32) -> None:
        with self.lock:
            self.pending.task_done.append(int(msg.data))

    def on_goal_done(self, msg: Int32) -> None:
        with self.lock:
            self.pending.goal_done.append(int(msg.data))

    def on_hand(self, msg: Pose, stamp: float | None = None) -> None:
        xyz = parsed("human/hand_pose", lambda: convert.hand_position("human/hand_pose", msg))
        if xyz is None:
            return
        with self.lock:
            self.pending.hands.append((xyz, stamp))
        self.run(full=False)

    def on_hand_stamped(self, msg: PoseStamped) -> None:
        self.on_hand(msg.pose, msg.header.stamp.to_sec())

    def on_ee_pose(self, msg: Pose) -> None:
        pose = parsed_ee_pose(msg)
        if pose is None:
            return
        with self.lock:
            self.pending.ee_pose = pose
        self.run(full=False)

    def on_timer(self, _event: Any) -> None:
        self.run(full=True)

    def run(self, full: bool) -> None:
        now = rospy.get_time()
        with self.lock:
            inputs, self.pending = self.pending, ToolInputs()
            # The timer's cycle computes a twist only when no hand sample or EE pose has lately (as
            # robot_twist's timer): the twist stays >= rate_hz without doubling the work.
            twist = not full or timer_cycle_due(now, self.last_twist_s, self.rate_hz)
            out = self.core.step(now, inputs, full=full, twist=twist)
            if twist:
                self.last_twist_s = now
            record = self.saver.schedule.after_step(now, out, full)
        if twist:
            self.out.publish(out.twist, now)   # first: the latency that matters is hand -> twist
        self.saver.store(record)
        for why in out.errors:
            rospy.logerr(f"{rospy.get_name()}: {why}") if "violation" in why else report(why)
        for info in out.infos:
            rospy.loginfo(f"{rospy.get_name()}: {info}")
        for belief in out.beliefs:
            publish(self.pub_belief, belief_msg(belief, self.frame))
        if full:
            if out.goals is None:
                expected("waiting for workpieces/constraints and human/min_task_time")
            else:
                if out.goals.held:
                    held_note(out.goals.held)
                if out.goals.freed:
                    rospy.loginfo(f"{rospy.get_name()}: constraints now {out.goals.constraints.tolist()}")
                for why in out.goals.new_stalled:
                    rospy.logerr(f"{rospy.get_name()}: {why}")
                publish(self.pub_goals, goals_msg(out.goals, now))
            if (out.stop.stop, fault_class(out.stop.reason)) != self.last_stop:
                note(f"stop={out.stop.stop} {out.stop.reason}")
                self.last_stop = (out.stop.stop, fault_class(out.stop.reason))
            publish(self.pub_stop, stop_msg(out.stop, now))


# --- entry points ----------------------------------------------------------------------------


def _run(name: str, cls: type) -> None:
    init_node(name)
    cls()
    rospy.spin()


def main_human_goal_prediction() -> None:
    _run("human_goal_prediction", HumanGoalPredictionNode)


def main_robot_goal() -> None:
    _run("robot_goal", RobotGoalNode)


def main_robot_stop() -> None:
    _run("robot_stop", RobotStopNode)


def main_robot_twist() -> None:
    _run("robot_twist", RobotTwistNode)


def main_tool() -> None:
    _run("tool", ToolNode)
