#!/usr/bin/env python3
"""Test driver for the safety node (launch/safety.launch): plays a controller (robot/twist at 100 Hz), the
arm (joint_states at 100 Hz, the scene's home pose), a tracker (human/skeleton at 30 Hz, in robot_base) and
the WP poses, through phases; records robot/safe_twist, safety/status and the node's rosout errors.

Phases (marks in the JSON, ROS time = wall time here):
  far        hand 1.5 m from the arm                 -> the twist passes, nothing blocked
  near       hand 0.12 m beyond the EE               -> zero (protective stop)
  far2       hand away again                         -> the twist again (resumes by itself)
  on_wp      hand on WP 1, 0.35 m from the arm       -> WP 1 blocked, the twist slowed
  dropout    no skeleton for 0.8 s                   -> zero after hand_timeout_s
  flood      1 kHz of alternating malformed twists and skeletons (10x the rate) -> zero, a bounded log
  recovered  valid inputs again                      -> the twist again
Scenario "pfl" (the node launched with safety_mode:=hybrid) instead:
  hand_near  hand 0.12 m beyond the EE, still         -> the twist passes (PFL: far below the hand's cap)
  head_near  the head 0.12 m beyond the EE            -> zero, "protective_stop:head" (SSM for the head)
  hand_far   hand 1.5 m away                          -> the twist passes
and records safety/mode and safety/pfl_limit_mps too.
Usage: safety_driver.py SCENARIO OUT.json '{}'
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import rospy
from geometry_msgs.msg import Point, Pose, PoseArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String

from hrc_common.scene import load_scene
from hrc_tool.human.skeleton import JOINT_INDEX, JOINT_NAMES, N_JOINTS
from hrc_tool.msg import SafetyStatus, Skeleton
from hrc_tool.robot import jaco2
from hrc_tool.safety.ssm import arm_segments

SCENE = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"
TWIST = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]


def skeleton(hand: np.ndarray | None, n: int = N_JOINTS, head: np.ndarray | None = None) -> Skeleton:
    msg = Skeleton()
    msg.header.stamp = rospy.Time.now()
    msg.header.frame_id = "robot_base"
    msg.joint_names = list(JOINT_NAMES)[:n]
    xyz = np.full((n, 3), np.nan)
    state = np.zeros(n, dtype=np.uint8)
    if hand is not None and n == N_JOINTS:
        i = JOINT_INDEX["right_hand"]
        xyz[i], state[i] = hand, 2
    if head is not None:
        xyz[JOINT_INDEX["head"]], state[JOINT_INDEX["head"]] = head, 2
    msg.positions = [Point(*map(float, p)) for p in xyz]
    msg.tracking_state = bytes(state.tolist())
    return msg


def safety_inputs(scene: Any) -> tuple[rospy.Publisher, rospy.Publisher, rospy.Publisher]:
    """The safety node's input publishers (twist, joint states, skeleton), once it has subscribed to all of them,
    and the scene's WP poses published (latched): (twist, joints, skeleton)."""
    pub_twist = rospy.Publisher("robot/twist", Float64MultiArray, queue_size=100)
    pub_joints = rospy.Publisher("joint_states", JointState, queue_size=100)
    pub_skel = rospy.Publisher("human/skeleton", Skeleton, queue_size=100)
    pub_wp = rospy.Publisher("workpieces/poses", PoseArray, queue_size=1, latch=True)
    deadline = time.monotonic() + 30.0
    while any(p.get_num_connections() == 0 for p in (pub_twist, pub_joints, pub_skel, pub_wp)):
        if time.monotonic() > deadline:
            raise SystemExit("the safety node did not subscribe within 30 s")
        time.sleep(0.05)
    wps = PoseArray()
    wps.header.frame_id = "robot_base"
    for p in scene.wp_positions():
        pose = Pose()
        pose.position = Point(*map(float, p))
        pose.orientation.w = 1.0
        wps.poses.append(pose)
    pub_wp.publish(wps)
    return pub_twist, pub_joints, pub_skel


def main() -> None:
    out_path = sys.argv[2]
    rospy.init_node("safety_driver")
    scene = load_scene(SCENE)
    q = scene.robot_home_joints_rad
    last = arm_segments(q)[-1]
    ee, u = last[1], (last[1] - last[0]) / np.linalg.norm(last[1] - last[0])
    wp1 = scene.wp_positions()[1]
    hands = {"far": ee + np.array([0.0, 0.0, 1.5]), "near": ee + 0.12 * u, "on_wp": wp1 + np.array([0.0, 0.0, 0.05])}
    lock = threading.Lock()
    rec: dict[str, list] = {"safe": [], "status": [], "errors": [], "marks": {}, "mode": [], "limit": []}

    def on(key, fn):
        def cb(msg):
            with lock:
                rec[key].append([rospy.get_time(), fn(msg)])
        return cb

    rospy.Subscriber("robot/safe_twist", Float64MultiArray, on("safe", lambda m: list(m.data)))
    rospy.Subscriber("safety/status", SafetyStatus, on("status", lambda m: [m.reason, list(m.blocked_wps), m.scale,
                                                                             m.separation_m]))

    def on_log(msg: Log) -> None:
        if msg.level >= Log.ERROR and "safety" in msg.name:
            with lock:
                rec["errors"].append([rospy.get_time(), msg.msg])

    rospy.Subscriber("/rosout_agg", Log, on_log)
    rospy.Subscriber("safety/mode", String, on("mode", lambda m: m.data))
    rospy.Subscriber("safety/pfl_limit_mps", Float64, on("limit", lambda m: m.data))
    pub_twist, pub_joints, pub_skel = safety_inputs(scene)

    def run(phase: str, seconds: float, hand: np.ndarray | None, flood: bool = False,
            head: np.ndarray | None = None) -> None:
        rec["marks"][phase] = rospy.get_time()
        end, k = time.monotonic() + seconds, 0
        while time.monotonic() < end and not rospy.is_shutdown():
            if flood:      # 10 x 100 Hz: NaN twists, short twists, short skeletons, alternating
                kind = k % 3
                if kind == 0:
                    pub_twist.publish(Float64MultiArray(data=[float("nan")] * 6))
                elif kind == 1:
                    pub_twist.publish(Float64MultiArray(data=[0.1, 0.0]))
                else:
                    pub_skel.publish(skeleton(hands["far"], n=k % 14 + 1))
                pub_joints.publish(JointState(name=list(jaco2.JACO2.joint_names), position=list(map(float, q))))
                time.sleep(0.001)
            else:
                pub_twist.publish(Float64MultiArray(data=TWIST))
                pub_joints.publish(JointState(name=list(jaco2.JACO2.joint_names), position=list(map(float, q))))
                if hand is not None and k % 3 == 0:
                    pub_skel.publish(skeleton(hand, head=head))
                time.sleep(0.01)
            k += 1
        rec["marks"][phase + "_end"] = rospy.get_time()

    if sys.argv[1] == "pfl":
        run("warmup", 1.0, hands["far"])
        run("hand_near", 1.0, hands["near"])
        run("head_near", 1.0, hands["far"], head=ee + 0.12 * u)
        run("hand_far", 1.0, hands["far"])
        time.sleep(0.3)
        with lock:
            Path(out_path).write_text(json.dumps(rec))
        return
    run("warmup", 1.0, hands["far"])
    run("far", 1.0, hands["far"])
    run("near", 1.0, hands["near"])
    run("far2", 1.0, hands["far"])
    run("on_wp", 1.0, hands["on_wp"])
    run("dropout", 0.8, None)
    run("flood", 1.5, None, flood=True)
    run("recovered", 1.0, hands["far"])
    time.sleep(0.3)
    with lock:
        Path(out_path).write_text(json.dumps(rec))


if __name__ == "__main__":
    main()
