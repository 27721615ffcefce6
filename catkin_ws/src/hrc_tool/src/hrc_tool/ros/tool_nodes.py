"""The four tool nodes: parameter loading, message conversion, one core call, publishing."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, TwistStamped
from std_msgs.msg import Float32MultiArray, Float64MultiArray, Int32, Int32MultiArray

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, IntArray
from hrc_tool.msg import GoalBelief, PoseArrays, PossibleGoals, RobotStop, TwistStatus
from hrc_tool.ros import convert
from hrc_tool.ros.node_utils import Latest, base_frame, load_params, param, parsed, probability_threshold, report, warn
from hrc_tool.tool.policy import PolicyParams, TwistPolicy
from hrc_tool.tool.prediction import GoalPredictor, PredictionParams
from hrc_tool.tool.robot_goals import PossibleRobotGoals, RobotGoalParams
from hrc_tool.tool.robot_stop import decide_stop

BELIEF_TOPIC = "human/goal_belief"
GOALS_TOPIC = "robot/possible_goals"
STOP_TOPIC = "robot/stop"


def subscribe_belief(node: Any, timeout_s: float, then: Callable[[], None] | None = None) -> Latest:
    """The belief input shared by robot_goal, robot_stop and robot_twist: validated, stamped on
    arrival (node.lock held), optionally followed by `then()`."""
    latest = Latest(timeout_s)

    def on_belief(msg: GoalBelief) -> None:
        probs = parsed(BELIEF_TOPIC, validation.probabilities, list(msg.probabilities))
        if probs is None:
            return
        with node.lock:
            latest.set(probs, rospy.get_time())
            latest.seq = msg.hand_seq
        if then is not None:
            then()

    rospy.Subscriber(BELIEF_TOPIC, GoalBelief, on_belief, queue_size=10, tcp_nodelay=True)
    return latest


class HumanGoalPredictionNode:
    def __init__(self) -> None:
        self.base_frame = base_frame()
        self.params = load_params(PredictionParams)
        self.lock = threading.Lock()
        self.predictor: GoalPredictor | None = None
        self.pub = rospy.Publisher(BELIEF_TOPIC, GoalBelief, queue_size=10)
        # receipt (paper): human/hand_pose (Pose), timed on arrival. stamp: human/hand_pose_stamped, timed by
        # header.stamp, so bursts from a loaded machine or network keep the tracker's real sample spacing.
        self.time_source = str(param("hand_time_source", "receipt"))
        if self.time_source not in ("receipt", "stamp"):
            rospy.logfatal(f"{rospy.get_name()}: ~hand_time_source must be 'receipt' or 'stamp', got {self.time_source!r}")
            raise SystemExit(2)
        self.last_stamp: float | None = None
        rospy.Subscriber("workpieces/poses", PoseArray, self.on_workpieces, queue_size=1)
        if self.time_source == "receipt":
            rospy.Subscriber("human/hand_pose", Pose, self.on_hand, queue_size=10, tcp_nodelay=True)
        else:
            rospy.Subscriber("human/hand_pose_stamped", PoseStamped, self.on_hand_stamped, queue_size=30, tcp_nodelay=True)
        rospy.loginfo(f"{rospy.get_name()}: {self.params}, hand time source {self.time_source}")

    def on_workpieces(self, msg: PoseArray) -> None:
        arrays = parsed("workpieces/poses", convert.pose_array_to_arrays, "workpieces/poses", msg)
        if arrays is None:
            return
        xyz = arrays[0]
        with self.lock:
            if self.predictor is None:
                self.predictor = GoalPredictor(self.params, xyz)
            else:
                self.predictor.set_workpieces(xyz)
        rospy.loginfo(f"{rospy.get_name()}: {len(xyz)} workpieces")

    def on_hand_stamped(self, msg: PoseStamped) -> None:
        stamp = msg.header.stamp.to_sec()
        if stamp <= 0.0:
            report("ignoring human/hand_pose_stamped: zero stamp (hand_time_source is 'stamp')")
            return
        with self.lock:
            if self.last_stamp is not None and stamp <= self.last_stamp:
                report(f"ignoring human/hand_pose_stamped: stamp {stamp:.3f} s not after the previous {self.last_stamp:.3f} s")
                return
            self.last_stamp = stamp
        self.on_hand(msg.pose, stamp)

    def on_hand(self, msg: Pose, stamp: float | None = None) -> None:
        now = rospy.get_time() if stamp is None else stamp
        try:
            q = msg.orientation
            if (q.x, q.y, q.z, q.w) != (0.0, 0.0, 0.0, 0.0):  # all-zero = "orientation unknown"
                convert.pose_to_arrays("human/hand_pose", msg)
            hand = convert.point_of(msg)
        except InputError as exc:
            report(f"ignoring human/hand_pose: {exc}")
            return
        with self.lock:
            if self.predictor is None:
                warn("no workpieces/poses yet: cannot predict")
                return
            belief = self.predictor.update(now, hand)
        out = GoalBelief()
        out.header.stamp = rospy.Time.from_sec(now)
        out.header.frame_id = self.base_frame
        out.probabilities = belief.probabilities.tolist()
        out.most_likely = belief.most_likely
        out.hand_seq = belief.hand_seq
        out.new_reach = belief.new_reach
        out.start_point = Point(*map(float, belief.start_point))
        self.pub.publish(out)


class RobotGoalNode:
    """Algorithm I at `rate_hz`; done goals and freed constraints survive a node restart
    through the parameter server (~state)."""

    def __init__(self) -> None:
        self.params = dataclasses.replace(load_params(RobotGoalParams), probability_threshold=probability_threshold())
        rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.core: PossibleRobotGoals | None = None
        self.codes: IntArray | None = None
        self.t_min: FloatArray | None = None
        self.belief = subscribe_belief(self, param("belief_timeout_s", 0.5, positive=True))
        self.pub = rospy.Publisher(GOALS_TOPIC, PossibleGoals, queue_size=10)
        rospy.Subscriber("workpieces/constraints", Int32MultiArray, self.on_constraints, queue_size=1)
        rospy.Subscriber("human/min_task_time", Float32MultiArray, self.on_min_task_time, queue_size=1)
        rospy.Subscriber("robot/goal_done", Int32, self.on_goal_done, queue_size=20)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate_hz), _guard(self.on_timer))

    def on_constraints(self, msg: Int32MultiArray) -> None:
        self._on_static("workpieces/constraints", "codes", lambda: validation.constraints(convert.int_array(msg)))

    def on_min_task_time(self, msg: Float32MultiArray) -> None:
        self._on_static("human/min_task_time", "t_min", lambda: validation.min_task_times(convert.float_array(msg)))

    def _on_static(self, topic: str, attr: str, parse: Callable[[], Any]) -> None:
        """A latched task-definition input: validate, store, and (re)configure Algorithm I."""
        value = parsed(topic, parse)
        if value is None:
            return
        with self.lock:
            setattr(self, attr, value)
            self._configure()

    def _configure(self) -> None:
        if self.codes is None or self.t_min is None:
            return
        if self.codes.size != self.t_min.size:
            report(f"constraints has {self.codes.size} entries but min_task_time {self.t_min.size}: waiting for a match")
            return
        if self.core is None:
            self.core = PossibleRobotGoals(self.params, self.codes, self.t_min)
            self._restore()
        elif self.core.configure(self.codes, self.t_min):
            rospy.logwarn(f"{rospy.get_name()}: new task definition {self.codes.tolist()}: state reset")
            self._save()

    def _restore(self) -> None:
        assert self.core is not None and self.codes is not None  # called by _configure once both are set
        saved = rospy.get_param("~state", None)
        if not saved or list(saved.get("codes", [])) != self.codes.tolist():
            return
        for j in saved.get("done", []):
            self.core.goal_done(int(j))
        self.core.free(saved.get("freed", []))
        rospy.logwarn(f"{rospy.get_name()}: restored state after restart: done {saved.get('done')}, freed {saved.get('freed')}")

    def _save(self) -> None:
        assert self.core is not None and self.codes is not None  # called only once configured
        state = self.core.state()
        freed = [int(j) for j in np.flatnonzero((self.codes == validation.ROBOT_CONSTRAINT) & (state.constraints != validation.ROBOT_CONSTRAINT))]
        rospy.set_param("~state", {"codes": self.codes.tolist(), "done": [int(j) for j in np.flatnonzero(state.done)], "freed": freed})

    def on_goal_done(self, msg: Int32) -> None:
        with self.lock:
            if self.core is None:
                report(f"robot/goal_done {msg.data} before constraints and min_task_time: ignored")
                return
            try:
                if self.core.goal_done(msg.data):
                    rospy.loginfo(f"{rospy.get_name()}: robot goal on WP {msg.data} done")
                    self._save()
            except InputError as exc:
                report(f"ignoring robot/goal_done: {exc}")

    def on_timer(self, _event: Any) -> None:
        now = rospy.get_time()
        with self.lock:
            if self.core is None:
                warn("waiting for workpieces/constraints and human/min_task_time")
                return
            before = self.core.state().constraints
            problem = self.belief.problem("human goal belief", now)
            if not problem and self.belief.value.size != self.core.n_wp:
                problem = f"belief has {self.belief.value.size} WPs, constraints {self.core.n_wp}"
            if problem:
                warn(f"{problem}: Algorithm I timers held")
                state = self.core.hold(now)
            else:
                state = self.core.step(now, self.belief.value)
            if not np.array_equal(before, state.constraints):
                rospy.loginfo(f"{rospy.get_name()}: constraints now {state.constraints.tolist()}")
                self._save()
        out = PossibleGoals()
        out.header.stamp = rospy.Time.from_sec(now)
        out.wp_indices = list(state.possible)
        out.constraints = state.constraints.tolist()
        out.timers_s = state.timers_s.tolist()
        out.done = state.done.tolist()
        out.all_done = state.all_done
        self.pub.publish(out)


class RobotStopNode:
    def __init__(self) -> None:
        self.threshold = probability_threshold()
        rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.belief = subscribe_belief(self, param("belief_timeout_s", 0.5, positive=True))
        self.goals = Latest(param("goals_timeout_s", 0.5, positive=True))
        self.last: tuple[bool, str] | None = None
        self.pub = rospy.Publisher(STOP_TOPIC, RobotStop, queue_size=10)
        rospy.Subscriber(GOALS_TOPIC, PossibleGoals, self.on_goals, queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate_hz), _guard(self.on_timer))

    def on_goals(self, msg: PossibleGoals) -> None:
        with self.lock:
            self.goals.set(tuple(msg.wp_indices), rospy.get_time())

    def on_timer(self, _event: Any) -> None:
        now = rospy.get_time()
        with self.lock:
            problem = self.goals.problem("possible robot goals", now) or self.belief.problem("human goal belief", now)
            if problem:
                stop, reason = True, problem
            elif any(not 0 <= j < self.belief.value.size for j in self.goals.value):
                stop, reason = True, f"possible goals {list(self.goals.value)} do not fit a belief over {self.belief.value.size} WPs"
            else:
                decision = decide_stop(self.goals.value, self.belief.value, self.threshold)
                stop, reason = decision.stop, decision.reason
        if (stop, reason) != self.last:
            rospy.loginfo(f"{rospy.get_name()}: stop={stop} {reason}")
            self.last = (stop, reason)
        out = RobotStop()
        out.header.stamp = rospy.Time.from_sec(now)
        out.stop = stop
        out.reason = reason
        self.pub.publish(out)


class RobotTwistNode:
    """Publishes on every EE pose and belief message, and at `rate_hz` when neither arrives."""

    def __init__(self) -> None:
        self.base_frame = base_frame()
        self.policy = TwistPolicy(load_params(PolicyParams))
        self.rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.ee = Latest(param("ee_pose_timeout_s", 0.2, positive=True))
        self.goals = Latest(param("goals_timeout_s", 0.5, positive=True))
        self.stop = Latest(param("stop_timeout_s", 0.5, positive=True))
        self.goal_poses = Latest(None)
        self.last_publish = -np.inf
        self.pub = rospy.Publisher("robot/twist", Float64MultiArray, queue_size=10)
        self.pub_stamped = rospy.Publisher("robot/twist_stamped", TwistStamped, queue_size=10)
        self.pub_status = rospy.Publisher("robot_twist/status", TwistStatus, queue_size=10)
        rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, self.on_goal_poses, queue_size=1)
        rospy.Subscriber(GOALS_TOPIC, PossibleGoals, self.on_goals, queue_size=10, tcp_nodelay=True)
        rospy.Subscriber(STOP_TOPIC, RobotStop, self.on_stop, queue_size=10, tcp_nodelay=True)
        self.belief = subscribe_belief(self, param("belief_timeout_s", 0.5, positive=True), then=self.cycle)
        rospy.Subscriber("robot/ee_pose", Pose, self.on_ee_pose, queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.rate_hz), _guard(self.on_timer))

    def on_goal_poses(self, msg: PoseArrays) -> None:
        poses = parsed("workpieces/robot_goal_poses", convert.pose_arrays_to_list, msg)
        if poses is None:
            return
        with self.lock:
            self.goal_poses.set(poses, rospy.get_time())

    def on_goals(self, msg: PossibleGoals) -> None:
        with self.lock:
            self.goals.set(tuple(msg.wp_indices), rospy.get_time())

    def on_stop(self, msg: RobotStop) -> None:
        with self.lock:
            self.stop.set((bool(msg.stop), msg.reason), rospy.get_time())

    def on_ee_pose(self, msg: Pose) -> None:
        pose = parsed("robot/ee_pose", convert.pose_to_arrays, "robot/ee_pose", msg)
        if pose is None:
            return
        with self.lock:
            self.ee.set(pose, rospy.get_time())
        self.cycle()

    def on_timer(self, _event: Any) -> None:
        if rospy.get_time() - self.last_publish >= 0.9 / self.rate_hz:
            self.cycle()

    def cycle(self) -> None:
        now = rospy.get_time()
        twist: FloatArray = np.zeros(6)
        target, reason = -1, ""
        with self.lock:
            reason = (
                self.ee.problem("robot/ee_pose", now)
                or self.goal_poses.problem("robot goal poses", now)
                or self.goals.problem("possible robot goals", now)
                or self.belief.problem("human goal belief", now)
                or self.stop.problem("robot stop", now)
            )
            if not reason and self.stop.value[0]:
                reason = f"stopped: {self.stop.value[1]}"
            if not reason:
                try:
                    (xyz, quat), poses = self.ee.value, self.goal_poses.value
                    result = self.policy.compute(xyz, quat, self.belief.value, self.goals.value, poses)
                    twist, target = result.twist, result.target_wp
                    if target < 0:
                        reason = "no allowed target"
                except InputError as exc:
                    reason = f"invalid input: {exc}"
                    report(reason)
            seq = self.belief.seq
            self.last_publish = now
        stamp = rospy.Time.from_sec(now)
        self.pub.publish(Float64MultiArray(data=twist.tolist()))
        stamped = TwistStamped()
        stamped.header.stamp = stamp
        stamped.header.frame_id = self.base_frame
        stamped.twist = convert.make_twist(twist)
        self.pub_stamped.publish(stamped)
        status = TwistStatus()
        status.header.stamp = stamp
        status.belief_hand_seq = seq
        status.target_wp = target
        status.zero = bool(reason)
        status.reason = reason
        self.pub_status.publish(status)


def _guard(callback: Callable[[Any], None]) -> Callable[[Any], None]:
    """Timer callbacks: publishing races with shutdown; that is not an error.

    rospy closes the publishers in its shutdown hooks *before* `is_shutdown()` turns true, so the
    test is `is_shutdown_requested()` (true from the start of the shutdown)."""

    def wrapped(event: Any) -> None:
        try:
            callback(event)
        except rospy.ROSException:
            if not rospy.core.is_shutdown_requested():
                raise

    return wrapped


def _run(name: str, cls: type) -> None:
    rospy.init_node(name)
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
