"""The kill-plan watcher: one node per kill-plan session of the fault campaign (hrc_tool/experiment/fault_campaign.py
starts it as ``python -m hrc_tool.ros.crash_watcher PLAN OUT_JSON [CONFIG_DIR]``). It follows /clock and, at each
planned time of the plan (NODE@T,..., T = s of sim time after the first /clock; hrc_tool.experiment.faults.parse_plan),
gets the node's PID through its XML-RPC API (lookupNode, getPid) and sends it SIGKILL; roslaunch respawns it.

It records per kill the sim time until the respawned node's first message on its topic (NODE_TOPICS), the
maximum of /robot/possible_goals ``violations``, stalled WPs, samples of the robot-constraint timers (every
goal_sample_s), error lines of the watched nodes, the constraints and T_min; OUT_JSON is rewritten every
write_period_s and at exit (config/faults.yaml).
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rospy
from rosgraph_msgs.msg import Clock, Log
from std_msgs.msg import Float32MultiArray, Int32MultiArray

from hrc_tool.experiment.faults import CONFIG_DIR, PLAN_NODES, CampaignConfig, parse_plan
from hrc_tool.experiment.harness import node_pid
from hrc_tool.msg import GoalBelief, PerceptionStatus, PossibleGoals, RobotStop, TwistStatus
from hrc_tool.ros.node_utils import init_node_on_station_clock


def watch(plan: str, out_path: str, cfg: CampaignConfig) -> None:
    kills = parse_plan(plan)
    master = init_node_on_station_clock("crash_watcher")
    lock = threading.Lock()
    doc: dict[str, Any] = {"plan": plan, "kills": [], "violations": 0, "stalled": [], "goals": [], "errors": [],
                 "constraints": None, "t_min": None, "t0": None}
    last_seen: dict[str, float] = {}
    last_goal_sample = [-1.0]

    def seen(node: str) -> Callable[[Any], None]:
        def cb(_msg: Any) -> None:
            now = time.monotonic()
            with lock:
                last_seen[node] = rospy.get_time()
                for k in doc["kills"]:
                    if k["node"] == node and k["respawn_s"] is None and now > k["wall"] + cfg.respawn_min_s:
                        k["respawn_s"] = rospy.get_time() - k["t"]
        return cb

    def on_goals(msg: PossibleGoals) -> None:
        seen("robot_goal")(msg)
        t = rospy.get_time()
        with lock:
            doc["violations"] = max(doc["violations"], int(msg.violations))
            for j in msg.stalled:
                if j not in [s["wp"] for s in doc["stalled"]]:
                    doc["stalled"].append({"wp": int(j), "t": t})
            if t - last_goal_sample[0] >= cfg.goal_sample_s:
                last_goal_sample[0] = t
                doc["goals"].append([t, list(msg.timers_s), list(msg.constraints), list(msg.wp_indices)])

    def on_log(msg: Log) -> None:
        if msg.level >= Log.ERROR and any(n in msg.name for n in PLAN_NODES):
            with lock:
                if len(doc["errors"]) < 40:
                    doc["errors"].append([rospy.get_time(), msg.name, msg.msg[:300]])

    def on_clock(msg: Clock) -> None:
        with lock:
            if doc["t0"] is None and not msg.clock.is_zero():
                doc["t0"] = msg.clock.to_sec()

    def store(key: str, fn: Callable[[Any], object]) -> Callable[[Any], None]:
        def cb(msg: Any) -> None:
            with lock:
                doc[key] = fn(msg)
        return cb

    rospy.Subscriber("/clock", Clock, on_clock, queue_size=1)
    rospy.Subscriber("/robot/possible_goals", PossibleGoals, on_goals, queue_size=20)
    rospy.Subscriber("/perception/status", PerceptionStatus, seen("perception"), queue_size=5)
    rospy.Subscriber("/human/goal_belief", GoalBelief, seen("human_goal_prediction"), queue_size=20)
    rospy.Subscriber("/robot_twist/status", TwistStatus, seen("robot_twist"), queue_size=20)
    rospy.Subscriber("/robot/stop", RobotStop, seen("robot_stop"), queue_size=20)
    rospy.Subscriber("/workpieces/constraints", Int32MultiArray, store("constraints", lambda m: list(m.data)), queue_size=1)
    rospy.Subscriber("/human/min_task_time", Float32MultiArray, store("t_min", lambda m: list(m.data)), queue_size=1)
    rospy.Subscriber("/rosout_agg", Log, on_log, queue_size=50)

    def write() -> None:
        with lock:
            text = json.dumps(doc)
        Path(out_path).write_text(text)

    pending = list(kills)
    last_write = time.monotonic()
    while not rospy.is_shutdown():
        with lock:
            t0 = doc["t0"]
        if t0 is not None and pending and rospy.get_time() - t0 >= pending[0][1]:
            node, t_plan = pending.pop(0)
            entry: dict[str, Any] = {"node": node, "planned": t_plan, "t": rospy.get_time(), "wall": time.monotonic(),
                     "respawn_s": None, "pid": None, "error": ""}
            try:
                uri = master.lookupNode("/" + node)
                entry["pid"] = node_pid(uri, "/crash_watcher")
                os.kill(entry["pid"], signal.SIGKILL)
            except Exception as exc:  # noqa: BLE001 - recorded, the session goes on
                entry["error"] = f"{type(exc).__name__}: {exc}"
            with lock:
                doc["kills"].append(entry)
        if time.monotonic() - last_write > cfg.write_period_s:
            write()
            last_write = time.monotonic()
        time.sleep(cfg.watcher_period_s)
    write()


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (2, 3):
        raise SystemExit("usage: python -m hrc_tool.ros.crash_watcher PLAN OUT_JSON [CONFIG_DIR]")
    cfg = CampaignConfig.load(Path(argv[2]) if len(argv) == 3 else CONFIG_DIR)
    watch(argv[0], argv[1], cfg)


if __name__ == "__main__":
    main()
