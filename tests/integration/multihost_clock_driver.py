#!/usr/bin/env python3
"""A tracker host whose clock is off, against the safety node (launch/safety.launch, real time): this process
plays the robot host (robot/twist and joint_states at 100 Hz, stamped on arrival by the safety node, the WP
poses) and a tracker on another host that stamps each skeleton (30 Hz, right hand 1.5 m above the EE) with
its own clock, ``offset_s`` off this host's. Phases (offset_s, s): in sync 0, ahead 2.0, in sync, behind 0.5,
in sync, ahead 0.3, behind 0.1. Records robot/safe_twist and safety/status on arrival (ROS time = wall time),
with each phase's start and end and the send time of its first skeleton.

Usage: multihost_clock_driver.py SCENARIO OUT.json '{"phases": [[name, offset_s, seconds], ...]}'
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from safety_driver import SCENE, TWIST, safety_inputs, skeleton
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hrc_common.scene import load_scene
from hrc_tool.msg import SafetyStatus
from hrc_tool.robot import jaco2
from hrc_tool.safety.ssm import arm_segments


def main() -> None:
    out_path, cfg = sys.argv[2], json.loads(sys.argv[3])
    rospy.init_node("clock_off_driver")
    scene = load_scene(SCENE)
    q = scene.robot_home_joints_rad
    hand = arm_segments(q)[-1, 1] + np.array([0.0, 0.0, 1.5])
    lock = threading.Lock()
    rec: dict[str, list | dict] = {"safe": [], "status": [], "marks": {}}

    def on_safe(msg: Float64MultiArray) -> None:
        with lock:
            rec["safe"].append([rospy.get_time(), list(msg.data)])

    def on_status(msg: SafetyStatus) -> None:
        with lock:
            rec["status"].append([rospy.get_time(), msg.reason, list(msg.blocked_wps)])

    rospy.Subscriber("robot/safe_twist", Float64MultiArray, on_safe, queue_size=200)
    rospy.Subscriber("safety/status", SafetyStatus, on_status, queue_size=200)
    pub_twist, pub_joints, pub_skel = safety_inputs(scene)
    marks = rec["marks"]
    assert isinstance(marks, dict)
    for name, offset_s, seconds in cfg["phases"]:
        marks[name] = rospy.get_time()
        end, k = time.monotonic() + float(seconds), 0
        while time.monotonic() < end and not rospy.is_shutdown():
            pub_twist.publish(Float64MultiArray(data=TWIST))
            pub_joints.publish(JointState(name=list(jaco2.JACO2.joint_names), position=list(map(float, q))))
            if k % 3 == 0:
                msg = skeleton(hand)
                msg.header.stamp = rospy.Time.from_sec(rospy.get_time() + float(offset_s))   # the tracker host's clock
                if k == 0:
                    marks[name + "_first_skeleton"] = rospy.get_time()
                pub_skel.publish(msg)
            time.sleep(0.01)
            k += 1
        marks[name + "_end"] = rospy.get_time()
    time.sleep(0.3)
    with lock:
        Path(out_path).write_text(json.dumps(rec))


if __name__ == "__main__":
    main()
