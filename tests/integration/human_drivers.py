#!/usr/bin/env python3
"""Recorder node for the skeleton_playback integration tests.

Usage: human_drivers.py OUT.json READY_FILE '{"kwarg": value}'. Subscribes to the node's outputs,
touches READY_FILE once subscribed (the test then starts skeleton_playback), optionally plays a
robot (EE pose at 30 Hz, goal_done for given WPs at given delays after the first hand pose), and
writes what it received as JSON when `stop_event` was seen (plus `linger_s`) or after `max_s`.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import rospy
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from rosgraph_msgs.msg import Log
from std_msgs.msg import Float32MultiArray, Int32
from visualization_msgs.msg import MarkerArray

from hrc_tool.msg import HumanTask, Skeleton


def main() -> None:
    out, ready = Path(sys.argv[1]), Path(sys.argv[2])
    kw = json.loads(sys.argv[3])
    rospy.init_node("human_recorder", anonymous=True)
    lock = threading.Lock()
    data: dict[str, list] = {k: [] for k in ("hand", "hand_stamped", "skeleton", "sim_skeleton", "markers", "events",
                                            "task_done", "tmin", "warnings", "goal_done_sent")}
    first_hand: list[float] = []

    def rec(key, fn):
        def cb(msg) -> None:
            with lock:
                data[key].append(fn(msg))
        return cb

    def on_hand(msg: Pose) -> None:
        now = rospy.get_time()
        p, q = msg.position, msg.orientation
        with lock:
            if not first_hand:
                first_hand.append(now)
            data["hand"].append([now, p.x, p.y, p.z, q.x, q.y, q.z, q.w])

    rospy.Subscriber("human/hand_pose", Pose, on_hand, queue_size=100, tcp_nodelay=True)
    rospy.Subscriber("human/hand_pose_stamped", PoseStamped, rec("hand_stamped", lambda m: [
        m.header.stamp.to_sec(), m.header.frame_id, m.pose.position.x, m.pose.position.y, m.pose.position.z,
        rospy.get_time()]), queue_size=100)  # last: receipt time
    rospy.Subscriber("human/skeleton", Skeleton, rec("skeleton", lambda m: [
        m.header.stamp.to_sec(), m.header.frame_id, len(m.positions), list(m.tracking_state)]), queue_size=100)
    rospy.Subscriber("sim/human/skeleton", Skeleton, rec("sim_skeleton", lambda m: [
        m.header.stamp.to_sec(), m.header.frame_id]), queue_size=100)
    rospy.Subscriber("human/skeleton_markers", MarkerArray, rec("markers", lambda m: len(m.markers)), queue_size=20)
    rospy.Subscriber("human/task_events", HumanTask, rec("events", lambda m: [
        m.header.stamp.to_sec(), m.wp, m.event, rospy.get_time()]), queue_size=100)
    rospy.Subscriber("human/task_done", Int32, rec("task_done", lambda m: [rospy.get_time(), m.data]), queue_size=20)
    rospy.Subscriber("human/min_task_time", Float32MultiArray, rec("tmin", lambda m: list(m.data)), queue_size=2)
    rospy.Subscriber("/rosout_agg", Log, rec("warnings", lambda m: [m.level, m.name, m.msg]), queue_size=100)

    ee_pub = rospy.Publisher("robot/ee_pose", Pose, queue_size=10)
    done_pub = rospy.Publisher("robot/goal_done", Int32, queue_size=10)
    ee = kw.get("ee_xyz")
    if ee is not None:
        pose = Pose(position=Point(*ee), orientation=Quaternion(1.0, 0.0, 0.0, 0.0))
        rospy.Timer(rospy.Duration(1.0 / 30.0), lambda _e: ee_pub.publish(pose))
    pending = sorted((float(t), int(wp)) for wp, t in kw.get("goal_done_after_s", {}).items())
    time.sleep(1.0)  # let the subscriptions connect to the master before the node starts
    ready.write_text("ready")

    deadline = time.monotonic() + float(kw.get("max_s", 30.0))
    stop_event = kw.get("stop_event")
    n_hand = kw.get("n_hand")
    stop_at = None
    while not rospy.is_shutdown() and time.monotonic() < deadline:
        now = rospy.get_time()
        with lock:
            t0 = first_hand[0] if first_hand else None
            seen = [e[2] for e in data["events"]]
            count = len(data["hand"])
        after_others = kw.get("goal_done_after_others")   # {"wp": j, "n_wp": n, "delay_s": s}: once every other WP is done
        if after_others is not None and not any(wp == after_others["wp"] for _, wp in data["goal_done_sent"]):
            with lock:
                others = {e[1]: e[3] for e in data["events"] if e[2] == "task_completed" and e[1] != after_others["wp"]}
            if len(others) >= after_others["n_wp"] - 1:
                if now - max(others.values()) >= after_others["delay_s"]:
                    done_pub.publish(Int32(data=after_others["wp"]))
                    with lock:
                        data["goal_done_sent"].append([rospy.get_time(), after_others["wp"]])
        while pending and t0 is not None and now - t0 >= pending[0][0]:
            _, wp = pending.pop(0)
            done_pub.publish(Int32(data=wp))
            with lock:
                data["goal_done_sent"].append([rospy.get_time(), wp])
        if stop_at is None and ((stop_event and stop_event in seen) or (n_hand and count >= n_hand)):
            stop_at = time.monotonic() + float(kw.get("linger_s", 0.5))
        if stop_at is not None and time.monotonic() >= stop_at:
            break
        time.sleep(0.01)
    with lock:
        out.write_text(json.dumps(data))


if __name__ == "__main__":
    main()
