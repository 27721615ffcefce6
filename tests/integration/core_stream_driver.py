#!/usr/bin/env python3
"""Plays a recorded tool input stream (tool_stream.py) into the live tool on sim time and records its outputs.

Usage: core_stream_driver.py STREAM.json OUT.json RATE. This node owns /clock: it advances sim time in
1 ms ticks, RATE sim seconds per wall second, publishing each tick's clock before the inputs due at it.
Sim time starts at OFFSET_S (warm-up: the tool's nodes connect while the clock runs up to it).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float32MultiArray, Int32, Int32MultiArray
from tool_stream import EE_QUAT, EE_XYZ, OFFSET_S

from hrc_tool.msg import GoalBelief, PoseArrays, PossibleGoals
from hrc_tool.ros import convert

TICK_S = 0.001


def main() -> None:
    stream = json.loads(Path(sys.argv[1]).read_text())
    out_path, rate = Path(sys.argv[2]), float(sys.argv[3])
    rospy.init_node("core_stream_driver", disable_signals=True)
    latch = dict(queue_size=1, latch=True)
    clock = rospy.Publisher("/clock", Clock, queue_size=10)
    wp = rospy.Publisher("workpieces/poses", PoseArray, **latch)
    goal_poses = rospy.Publisher("workpieces/robot_goal_poses", PoseArrays, **latch)
    codes = rospy.Publisher("workpieces/constraints", Int32MultiArray, **latch)
    t_min = rospy.Publisher("human/min_task_time", Float32MultiArray, **latch)
    hand = rospy.Publisher("human/hand_pose_stamped", PoseStamped, queue_size=50, tcp_nodelay=True)
    ee = rospy.Publisher("robot/ee_pose", Pose, queue_size=50, tcp_nodelay=True)
    done = rospy.Publisher("robot/goal_done", Int32, queue_size=10)
    lock = threading.Lock()
    rec: dict[str, list] = {"goals": [], "twist": [], "belief": []}

    def on_goals(m: PossibleGoals) -> None:
        with lock:
            rec["goals"].append([m.header.stamp.to_sec() - OFFSET_S, list(m.wp_indices), list(m.constraints), list(m.done)])

    def on_twist(m: TwistStamped) -> None:
        t = m.twist
        with lock:
            rec["twist"].append([m.header.stamp.to_sec() - OFFSET_S,
                                 [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]])

    def on_belief(m: GoalBelief) -> None:
        with lock:
            rec["belief"].append([m.header.stamp.to_sec() - OFFSET_S, int(m.hand_seq), list(m.probabilities)])

    rospy.Subscriber("human/goal_belief", GoalBelief, on_belief, queue_size=1000)
    rospy.Subscriber("robot/possible_goals", PossibleGoals, on_goals, queue_size=1000)
    rospy.Subscriber("robot/twist_stamped", TwistStamped, on_twist, queue_size=1000)

    def tick(t: float) -> None:
        clock.publish(Clock(clock=rospy.Time.from_sec(t)))

    # Warm-up on sim time 0..OFFSET_S: wait (wall time) until every tool input has its subscriber.
    tick(0.0)
    deadline = time.monotonic() + 60.0
    pubs = (wp, goal_poses, codes, t_min, hand, ee, done)
    while any(p.get_num_connections() == 0 for p in pubs) and time.monotonic() < deadline:
        time.sleep(0.1)
    wp.publish(convert.make_pose_array(np.array(stream["wp_xyz"]), np.array(stream["wp_quat"])))
    msg = PoseArrays()
    msg.arrays = [convert.make_pose_array(np.array(x).reshape(-1, 3), np.array(q).reshape(-1, 4)) for x, q in stream["goal_poses"]]
    goal_poses.publish(msg)
    codes.publish(Int32MultiArray(data=stream["constraints"]))
    t_min.publish(Float32MultiArray(data=stream["t_min"]))
    time.sleep(1.0)
    n_warm = int(round(OFFSET_S / TICK_S))
    for i in range(n_warm):
        tick(i * TICK_S)
        time.sleep(TICK_S / rate)

    hands, events = stream["hands"], sorted(stream["goal_done"])
    k_hand = k_done = 0
    ee_pose = convert.make_pose(np.array(EE_XYZ), np.array(EE_QUAT))
    n = int(round(stream["end_s"] / TICK_S))
    wall0 = time.monotonic()
    for i in range(n + 1):
        t = round(i * TICK_S, 6)
        tick(OFFSET_S + t)
        while k_hand < len(hands) and hands[k_hand][0] <= t + 1e-9:
            m = PoseStamped()
            m.header.stamp = rospy.Time.from_sec(OFFSET_S + hands[k_hand][0])  # = tool_stream.tracker_stamp
            m.pose = convert.make_pose(np.array(hands[k_hand][1]), np.array([0.0, 0.0, 0.0, 0.0]))
            hand.publish(m)
            k_hand += 1
        while k_done < len(events) and events[k_done][0] <= t + 1e-9:
            done.publish(Int32(data=int(events[k_done][1])))
            k_done += 1
        if i % 10 == 0:
            ee.publish(ee_pose)
        ahead = wall0 + (i + 1) * TICK_S / rate - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
    time.sleep(0.5)
    with lock:
        out_path.write_text(json.dumps(rec))


if __name__ == "__main__":
    main()
