"""baseline: the Algorithm 2 node (hrc_tool.baseline.fixed_order), a thin driver like the tool's nodes.

It replaces the four tool nodes (``station.launch algorithm:=2``) and drives the same robot action module
through the same topics: robot/twist (+ twist_stamped), robot/possible_goals, robot/stop (always false) and
tool/ready. Its only knowledge of the human is human/task_done. Publishes on every EE pose and at
``~rate_hz`` when none arrives.
"""

from __future__ import annotations

import threading

import numpy as np
import rospy
from geometry_msgs.msg import Pose
from std_msgs.msg import Int32, Int32MultiArray

from hrc_tool.baseline.fixed_order import BaselineCore, BaselineInputs, BaselineOut, BaselineParams
from hrc_tool.msg import PoseArrays, PossibleGoals, RobotStop
from hrc_tool.ros import convert
from hrc_tool.ros.node_utils import guarded, init_node, load_params, param, parsed, publish, report
from hrc_tool.ros.tool_nodes import GOALS_TOPIC, STOP_TOPIC, CycleOnInputOrRate, TwistPublisher, parsed_ee_pose
from hrc_tool.tool.core import TwistOut

NO_STOP = "Algorithm 2 has no stop (the baseline waits on a zero twist)"


def goals_msg(out: BaselineOut, now: float) -> PossibleGoals:
    msg = PossibleGoals()
    msg.header.stamp = rospy.Time.from_sec(now)
    msg.wp_indices = list(out.possible)
    msg.constraints = out.constraints.tolist()
    msg.timers_s = [0.0] * len(out.constraints)
    msg.done = out.done.tolist()
    msg.all_done = out.all_done
    msg.violations = out.violations
    msg.stalled = []
    return msg


class BaselineNode(CycleOnInputOrRate):
    def __init__(self) -> None:
        self.params = load_params(BaselineParams)
        self.rate_hz = param("rate_hz", 100.0, positive=True)
        self.lock = threading.Lock()
        self.core = BaselineCore(self.params)
        self.pending = BaselineInputs()
        self.out = TwistPublisher()
        self.pub_goals = rospy.Publisher(GOALS_TOPIC, PossibleGoals, queue_size=10)
        self.pub_stop = rospy.Publisher(STOP_TOPIC, RobotStop, queue_size=10)
        self.last_publish = -np.inf
        self.last_reason: str | None = None
        rospy.Subscriber("workpieces/constraints", Int32MultiArray, guarded(self.on_constraints), queue_size=1)
        rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, guarded(self.on_goal_poses), queue_size=1)
        rospy.Subscriber("robot/goal_done", Int32, guarded(self.on_goal_done), queue_size=20)
        rospy.Subscriber("human/task_done", Int32, guarded(self.on_task_done), queue_size=20)
        rospy.Subscriber("robot/ee_pose", Pose, guarded(self.on_ee_pose), queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.rate_hz), guarded(self.on_timer), reset=True)
        rospy.loginfo(f"{rospy.get_name()}: Algorithm 2 baseline, {self.params}")

    def on_constraints(self, msg: Int32MultiArray) -> None:
        with self.lock:
            self.pending.constraints = convert.int_array(msg)

    def on_goal_poses(self, msg: PoseArrays) -> None:
        poses = parsed("workpieces/robot_goal_poses", lambda: convert.pose_arrays_to_list(msg))
        if poses is not None:
            with self.lock:
                self.pending.goal_poses = poses

    def on_goal_done(self, msg: Int32) -> None:
        with self.lock:
            self.pending.goal_done.append(int(msg.data))

    def on_task_done(self, msg: Int32) -> None:
        with self.lock:
            self.pending.task_done.append(int(msg.data))

    def on_ee_pose(self, msg: Pose) -> None:
        pose = parsed_ee_pose(msg)
        if pose is None:
            return
        with self.lock:
            self.pending.ee_pose = pose
        self.cycle()

    def cycle(self) -> None:
        now = rospy.get_time()
        with self.lock:
            inputs, self.pending = self.pending, BaselineInputs()
            out = self.core.step(now, inputs)
            self.last_publish = now
        self.out.publish(TwistOut(out.twist, out.target_wp, bool(out.reason), out.reason, 0, waiting=out.waiting), now)
        for why in out.errors:
            rospy.logerr(f"{rospy.get_name()}: {why}") if "violation" in why else report(why)
        if out.reason != self.last_reason:
            rospy.loginfo(f"{rospy.get_name()}: " + (out.reason or f"moving to WP {out.target_wp}"))
            self.last_reason = out.reason
        if out.constraints.size:
            publish(self.pub_goals, goals_msg(out, now))
        stop = RobotStop(stop=False, reason="")   # NO_STOP: Algorithm 2 never stops the arm
        stop.header.stamp = rospy.Time.from_sec(now)
        publish(self.pub_stop, stop)


def main_baseline() -> None:
    init_node("baseline")
    BaselineNode()
    rospy.spin()
