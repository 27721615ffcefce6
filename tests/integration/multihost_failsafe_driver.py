#!/usr/bin/env python3
"""The robot host's recorder of a link-down session (test_multihost_failsafe.py): waits for the station's /clock
and tool/ready, pulls the tracker host's cable ``down_after_s`` of sim time after the human starts a task on one
of the WPs ``down_on_wps`` (human/task_events) and plugs it back in ``outage_s`` later (the Lab's link commands, run from here so that both are stamped with this host's sim
clock), and records meanwhile, stamped with sim time: safety/status (its stamp, reason, blocked WPs),
robot/safe_twist (what robot_sim executes, on arrival), whether the controller's robot/twist was non-zero, human/skeleton (arrival and capture stamp),
robot/goal_done, the EE position, robot_twist/status arrivals, and the PIDs of the robot host's nodes before
the link goes down and after it is back. Rewrites OUT.json every second and at shutdown.

Usage: multihost_failsafe_driver.py OUT.json '{"down_on_wps": [..], "down_after_s": .., "outage_s": .., "down_cmd": [..], "up_cmd": [..],
"nodes": [..]}'
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from typing import Any

import rosgraph
import rospy
from geometry_msgs.msg import PoseStamped
from station_drivers import wait_for_sim_time
from std_msgs.msg import Bool, Float64MultiArray, Int32

from hrc_tool.experiment.harness import node_pid
from hrc_tool.msg import HumanTask, SafetyStatus, Skeleton, TwistStatus


def main() -> None:
    out_path, cfg = sys.argv[1], json.loads(sys.argv[2])
    wait_for_sim_time(90.0, node="failsafe_recorder")
    lock = threading.Lock()
    doc: dict[str, Any] = {"status": [], "safe": [], "command": [], "skeleton": [], "done": [], "ee": [], "twist_status": [],
                           "marks": {}, "pids_before": {}, "pids_after": {}, "cmd_errors": []}
    ready, started = threading.Event(), threading.Event()

    def rec(key: str, row: list[Any]) -> None:
        with lock:
            doc[key].append(row)

    def on_ready(msg: Bool) -> None:
        if msg.data and not ready.is_set():
            doc["marks"]["ready"] = rospy.get_time()
            ready.set()

    def on_event(msg: HumanTask) -> None:
        if msg.event == "task_started" and msg.wp in cfg["down_on_wps"] and not started.is_set():
            doc["marks"]["task_started"] = rospy.get_time()
            doc["marks"]["task_wp"] = int(msg.wp)
            started.set()

    rospy.Subscriber("tool/ready", Bool, on_ready)
    rospy.Subscriber("human/task_events", HumanTask, on_event, queue_size=20)
    rospy.Subscriber("safety/status", SafetyStatus,
                     lambda m: rec("status", [m.header.stamp.to_sec(), m.reason, list(m.blocked_wps)]), queue_size=200)
    rospy.Subscriber("robot/safe_twist", Float64MultiArray, lambda m: rec("safe", [rospy.get_time(), list(m.data)]),
                     queue_size=200, tcp_nodelay=True)
    rospy.Subscriber("robot/twist", Float64MultiArray, lambda m: rec("command", [rospy.get_time(), any(m.data)]),
                     queue_size=200, tcp_nodelay=True)
    rospy.Subscriber("human/skeleton", Skeleton, lambda m: rec("skeleton", [rospy.get_time(), m.header.stamp.to_sec()]),
                     queue_size=200)
    rospy.Subscriber("robot/goal_done", Int32, lambda m: rec("done", [rospy.get_time(), int(m.data)]), queue_size=20)
    rospy.Subscriber("robot/ee_pose_stamped", PoseStamped,
                     lambda m: rec("ee", [m.header.stamp.to_sec(), m.pose.position.x, m.pose.position.y, m.pose.position.z]),
                     queue_size=200)
    rospy.Subscriber("robot_twist/status", TwistStatus, lambda _: rec("twist_status", [rospy.get_time()]), queue_size=200)
    master = rosgraph.Master("/failsafe_recorder")

    def pids() -> dict[str, int]:
        found = {}
        for name in cfg["nodes"]:
            try:
                found[name] = node_pid(master.lookupNode(name))
            except Exception as exc:  # noqa: BLE001 - a node not there is what this records
                found[name] = -1
                rec("cmd_errors", [f"{name}: {exc}"])
        return found

    written = threading.Lock()

    def dump() -> None:
        # The main loop and the shutdown hook both dump: one writer at a time, and the file replaced whole, so the
        # test never reads two documents run together or a half-written one.
        with lock:
            text = json.dumps(doc)
        with written:
            with open(out_path + ".tmp", "w") as f:
                f.write(text)
            os.replace(out_path + ".tmp", out_path)

    def link(cmd: list[str], mark: str) -> None:
        doc["marks"][mark] = rospy.get_time()
        done = subprocess.run(cmd, capture_output=True, text=True)
        doc["marks"][mark + "_done"] = rospy.get_time()
        if done.returncode != 0:
            rec("cmd_errors", [f"{' '.join(cmd)}: {done.stderr.strip()}"])

    rospy.on_shutdown(dump)
    while not (ready.is_set() and started.wait(1.0)):
        if rospy.is_shutdown():
            return
        dump()
    t_down = doc["marks"]["task_started"] + float(cfg["down_after_s"])
    doc["pids_before"] = pids()
    rospy.sleep(max(0.0, t_down - rospy.get_time()))
    link(cfg["down_cmd"], "down")
    rospy.sleep(max(0.0, doc["marks"]["down"] + float(cfg["outage_s"]) - rospy.get_time()))
    link(cfg["up_cmd"], "up")
    dump()
    resumed_pids = False
    while not rospy.is_shutdown():
        time.sleep(1.0)
        if not resumed_pids and rospy.get_time() > doc["marks"]["up"] + 3.0:
            doc["pids_after"] = pids()
            resumed_pids = True
        dump()


if __name__ == "__main__":
    main()
