#!/usr/bin/env python3
"""Scenario drivers for the integration tests; each runs as its own rospy node.

Usage: drivers.py SCENARIO OUT.json '{"kwarg": value}'. Publishes a scripted input scenario
to a running tool graph, records what comes out, writes it as JSON.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from rosgraph_msgs.msg import Log
from std_msgs.msg import Bool, Float32MultiArray, Float64MultiArray, Int32, Int32MultiArray

from hrc_common.geometry import quat_from_rpy
from hrc_common.scene import load_scene
from hrc_tool.human.tracks import visit_track
from hrc_tool.msg import GoalBelief, HumanTask, PoseArrays, PossibleGoals, RobotStop, TwistStatus
from hrc_tool.robot.goal_poses import candidate_arrays, scene_goal_poses
from hrc_tool.ros import convert

SCENE = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"
DOWN = quat_from_rpy(np.pi, 0.0, 0.0)


class Recorder:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.data: dict[str, list] = {k: [] for k in ("belief", "goals", "stop", "status", "twist", "errors")}
        rospy.Subscriber("human/goal_belief", GoalBelief, self._rec("belief", lambda m: list(m.probabilities)))
        rospy.Subscriber("robot/possible_goals", PossibleGoals, self._rec("goals", lambda m: [list(m.wp_indices), list(m.constraints), list(m.done)]))
        rospy.Subscriber("robot/stop", RobotStop, self._rec("stop", lambda m: [m.stop, m.reason]))
        rospy.Subscriber("robot_twist/status", TwistStatus, self._rec("status", lambda m: [m.target_wp, m.zero, m.reason]))
        rospy.Subscriber("robot/twist", Float64MultiArray, self._rec("twist", lambda m: list(m.data)))
        rospy.Subscriber("/rosout_agg", Log, self._on_log)

    def _rec(self, key, fn):
        def cb(msg):
            with self.lock:
                self.data[key].append([rospy.get_time(), fn(msg)])
        return cb

    def _on_log(self, msg: Log) -> None:
        if msg.level >= Log.ERROR:
            with self.lock:
                self.data["errors"].append([rospy.get_time(), msg.name, msg.msg])

    def wait_for(self, key: str, timeout_s: float = 20.0) -> None:
        deadline = rospy.get_time() + timeout_s
        while not rospy.is_shutdown() and rospy.get_time() < deadline:
            with self.lock:
                if self.data[key]:
                    return
            rospy.sleep(0.05)
        raise RuntimeError(f"nothing on {key} within {timeout_s} s")


class Inputs:
    """Latched static inputs of Table 1 plus a 100 Hz EE pose publisher."""

    def __init__(self, t_min: list[float], ee_xyz: list[float]) -> None:
        self.scene = load_scene(SCENE)
        latch = dict(queue_size=1, latch=True)
        self.wp = rospy.Publisher("workpieces/poses", PoseArray, **latch)
        self.goal_poses = rospy.Publisher("workpieces/robot_goal_poses", PoseArrays, **latch)
        self.constraints = rospy.Publisher("workpieces/constraints", Int32MultiArray, **latch)
        self.t_min = rospy.Publisher("human/min_task_time", Float32MultiArray, **latch)
        self.hand = rospy.Publisher("human/hand_pose", Pose, queue_size=10)
        self.ee = rospy.Publisher("robot/ee_pose", Pose, queue_size=10)
        self.goal_done = rospy.Publisher("robot/goal_done", Int32, queue_size=10)
        self.ee_pose = convert.make_pose(np.array(ee_xyz), DOWN)
        self.publish_statics(t_min)
        self.ee_timer = rospy.Timer(rospy.Duration(0.01), lambda _e: self.ee.publish(self.ee_pose))
        # The scenarios time the hand from their first sample: on a loaded machine the prediction's connection to
        # this publisher came after it once (the dwell's timer started ~2 s late, test_tool_graph's kill -9 case).
        deadline = time.monotonic() + 20.0
        while self.hand.get_num_connections() == 0 and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.02)

    def publish_statics(self, t_min: list[float]) -> None:
        s = self.scene
        self.wp.publish(convert.make_pose_array(s.wp_positions(), s.wp_quaternions()))
        msg = PoseArrays()
        msg.arrays = [convert.make_pose_array(*candidate_arrays(c)) for c in scene_goal_poses(s)]
        self.goal_poses.publish(msg)
        self.constraints.publish(Int32MultiArray(data=s.constraints().tolist()))
        self.t_min.publish(Float32MultiArray(data=t_min))

    def play_hand(self, track, t0: float, events: dict[float, callable] | None = None) -> None:
        pending = sorted((events or {}).items())
        for t, xyz in zip(track.times_s, track.measured_xyz, strict=True):
            while pending and pending[0][0] <= t:
                pending.pop(0)[1]()
            rospy.sleep(max(0.0, t0 + t - rospy.get_time()))
            self.hand.publish(convert.make_pose(xyz, np.array([0.0, 0.0, 0.0, 1.0])))


def scenario_table1_dwell(dwell_s: float = 4.5, t_min: float = 2.0) -> dict:
    rec = Recorder()
    inputs = Inputs([t_min, 1.0, 1.0, t_min], [0.45, -0.22, 0.30])
    rec.wait_for("goals")
    rec.wait_for("status")
    rng = np.random.default_rng(3)
    track = visit_track(inputs.scene.wp_positions(), [(0, dwell_s)], inputs.scene.human_home_m, rng, work_jitter_m=0.0)
    t0 = rospy.get_time() + 0.5
    arrival = next(s.end_s for s in track.segments if s.kind == "reach" and s.wp == 0)
    leave = next(s.end_s for s in track.segments if s.kind == "dwell" and s.wp == 0)
    inputs.play_hand(track, t0, {arrival + 0.5: lambda: inputs.goal_done.publish(Int32(data=1))})
    rospy.sleep(1.0)
    with rec.lock:
        return {"t0": t0, "arrival": t0 + arrival, "leave": t0 + leave, "goal_done_1": t0 + arrival + 0.5, **rec.data}


def scenario_bad_input() -> dict:
    rec = Recorder()
    inputs = Inputs([2.0, 1.0, 1.0, 2.0], [0.45, -0.22, 0.30])
    rec.wait_for("goals")
    rec.wait_for("status")
    hand_ok = convert.make_pose(inputs.scene.wp_positions()[1] + [0, 0, 0.085], np.array([0, 0, 0, 1.0]))
    marks = {}

    def phase(name: str, seconds: float, action=None) -> None:
        marks[name] = rospy.get_time()
        end = rospy.get_time() + seconds
        while rospy.get_time() < end:
            if action:
                action()
            inputs.hand.publish(hand_ok)
            rospy.sleep(1 / 30)
        marks[name + "_end"] = rospy.get_time()

    inputs.goal_done.publish(Int32(data=1))
    phase("valid", 1.5)
    bad_hand = Pose()
    bad_hand.position.x = float("nan")
    bad_hand.orientation.w = 1.0
    phase("nan_hand", 1.0, lambda: inputs.hand.publish(bad_hand))
    phase("bad_codes", 1.0, lambda: inputs.constraints.publish(Int32MultiArray(data=[1, 3, 7, 1])))
    inputs.publish_statics([2.0, 1.0, 1.0, 2.0])
    phase("t_min_length", 1.0, lambda: inputs.t_min.publish(Float32MultiArray(data=[1.0, 2.0])))
    inputs.publish_statics([2.0, 1.0, 1.0, 2.0])
    phase("goal_done_range", 1.0, lambda: inputs.goal_done.publish(Int32(data=9)))
    phase("empty_goal_poses", 1.0, lambda: inputs.goal_poses.publish(PoseArrays()))
    inputs.publish_statics([2.0, 1.0, 1.0, 2.0])
    good_ee = inputs.ee_pose
    skewed = convert.make_pose(np.array([0.45, -0.22, 0.30]), DOWN * 1.5)
    inputs.ee_pose = skewed
    phase("bad_quaternion_ee", 1.0)
    inputs.ee_pose = good_ee
    phase("recovered", 1.5)
    rospy.sleep(0.5)
    with rec.lock:
        return {"marks": marks, **rec.data}


def scenario_restart() -> dict:
    """goal_done for WP 2, then robot_goal is killed (tool.launch respawns it)."""
    import subprocess

    rec = Recorder()
    inputs = Inputs([2.0, 1.0, 1.0, 2.0], [0.45, -0.22, 0.30])
    rec.wait_for("goals")
    hand = convert.make_pose(inputs.scene.wp_positions()[3] + [0, 0, 0.085], np.array([0, 0, 0, 1.0]))
    inputs.goal_done.publish(Int32(data=1))
    marks = {}

    def hold(seconds: float) -> None:
        end = rospy.get_time() + seconds
        while rospy.get_time() < end:
            inputs.hand.publish(hand)
            rospy.sleep(1 / 30)

    hold(1.5)
    marks["kill"] = rospy.get_time()
    subprocess.run(["rosnode", "kill", "/robot_goal"], check=True, capture_output=True)
    hold(8.0)
    with rec.lock:
        return {"marks": marks, **rec.data}


def scenario_stamped_bursts(dwell_s: float = 4.5, t_min: float = 2.0, burst: int = 15) -> dict:
    """A 30 Hz hand visiting WP 1, delivered as PoseStamped in bursts of `burst` samples (as from a
    loaded machine), then one sample whose stamp goes back in time."""
    rec = Recorder()
    stamps: list[list[float]] = []
    rospy.Subscriber("human/goal_belief", GoalBelief,
                     lambda m: stamps.append([m.header.stamp.to_sec(), list(m.probabilities)]))
    inputs = Inputs([t_min, 1.0, 1.0, t_min], [0.45, -0.22, 0.30])
    pub = rospy.Publisher("human/hand_pose_stamped", PoseStamped, queue_size=100)
    rec.wait_for("goals")
    rospy.sleep(0.5)
    track = visit_track(inputs.scene.wp_positions(), [(0, dwell_s)], inputs.scene.human_home_m,
                        np.random.default_rng(3), work_jitter_m=0.0)
    t0 = rospy.get_time() + 0.5
    sent = []
    samples = list(zip(track.times_s, track.measured_xyz, strict=True))
    for k in range(0, len(samples), burst):
        chunk = samples[k:k + burst]
        rospy.sleep(max(0.0, t0 + chunk[-1][0] - rospy.get_time()))  # the whole chunk arrives at once
        for t, xyz in chunk:
            msg = PoseStamped()
            msg.header.stamp = rospy.Time.from_sec(t0 + t)
            msg.header.frame_id = "robot_base"
            msg.pose = convert.make_pose(xyz, np.array([0.0, 0.0, 0.0, 1.0]))
            pub.publish(msg)
            sent.append(t0 + t)
    rospy.sleep(0.3)
    marks = {"stale": rospy.get_time()}
    old = PoseStamped()
    old.header.stamp = rospy.Time.from_sec(sent[-1] - 1.0)
    old.pose = convert.make_pose(track.measured_xyz[-1], np.array([0.0, 0.0, 0.0, 1.0]))
    pub.publish(old)
    rospy.sleep(0.5)
    arrival = next(seg.end_s for seg in track.segments if seg.kind == "reach" and seg.wp == 0)
    with rec.lock:
        return {"sent": sent, "belief_stamps": stamps, "arrival": t0 + arrival, "marks": marks, **rec.data}


def kill_9(node: str) -> int:
    """SIGKILL the node's process (PID through its XML-RPC API, as hrc_tool/ros/crash_watcher.py does)."""
    import os
    import signal
    import xmlrpc.client

    import rosgraph.masterapi

    uri = rosgraph.masterapi.Master(rospy.get_name()).lookupNode(node)
    pid = int(xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())[2])
    os.kill(pid, signal.SIGKILL)
    return pid


def scenario_kill_9_mid_dwell(node: str = "/human_goal_prediction", t_min: float = 5.0, before_s: float = 2.5,
                              after_s: float = 7.0) -> dict:
    """The hand rests on WP 1 (robot constraint, T_min `t_min`); after `before_s` `node` is killed with
    SIGKILL (tool.launch respawns it) while the hand stays; records robot_goal's timers."""
    rec = Recorder()
    timers: list = []
    rospy.Subscriber("robot/possible_goals", PossibleGoals,
                     lambda m: timers.append([rospy.get_time(), list(m.timers_s), list(m.constraints)]))
    inputs = Inputs([t_min, 1.0, 1.0, t_min], [0.45, -0.22, 0.30])
    rec.wait_for("goals")
    rec.wait_for("status")
    hand = convert.make_pose(inputs.scene.wp_positions()[0] + [0, 0, 0.085], np.array([0, 0, 0, 1.0]))
    rng = np.random.default_rng(5)
    marks = {}

    def hold(seconds: float) -> None:
        end = rospy.get_time() + seconds
        while rospy.get_time() < end:
            hand.position.x = float(inputs.scene.wp_positions()[0][0] + rng.normal(0.0, 0.003))
            inputs.hand.publish(hand)
            rospy.sleep(1 / 30)

    marks["start"] = rospy.get_time()
    hold(before_s)
    marks["kill"] = rospy.get_time()
    marks["pid"] = kill_9(node)
    hold(after_s)
    marks["end"] = rospy.get_time()
    with rec.lock:
        return {"marks": marks, "timers": list(timers), **rec.data}


def scenario_safety_paths() -> dict:
    """Each input of the safety gates taken away in turn, with a valid phase between: the EE pose, the hand
    (so the belief), a belief over the wrong number of WPs, then robot_goal and robot_stop SIGKILLed
    (tool.launch respawns them). The hand rests over WP 2 (free), so with everything present the robot moves."""
    rec = Recorder()
    inputs = Inputs([2.0, 1.0, 1.0, 2.0], [0.45, -0.22, 0.30])
    rec.wait_for("goals")
    rec.wait_for("status")
    hand = convert.make_pose(inputs.scene.wp_positions()[1] + [0, 0, 0.085], np.array([0, 0, 0, 1.0]))
    belief_pub = rospy.Publisher("human/goal_belief", GoalBelief, queue_size=10)
    two_wps = GoalBelief(probabilities=[0.5, 0.5], most_likely=0, hand_seq=1)
    marks: dict[str, float] = {}

    def phase(name: str, seconds: float, hand_on: bool = True, action=None) -> None:
        marks[name] = rospy.get_time()
        end = marks[name] + seconds
        while rospy.get_time() < end:
            if hand_on:
                inputs.hand.publish(hand)
            if action:
                action()
            rospy.sleep(1 / 30)
        marks[name + "_end"] = rospy.get_time()

    phase("valid", 2.0)
    inputs.ee_timer.shutdown()
    phase("no_ee", 1.2)
    inputs.ee_timer = rospy.Timer(rospy.Duration(0.01), lambda _e: inputs.ee.publish(inputs.ee_pose))
    phase("valid_after_ee", 1.2)
    phase("no_hand", 1.2, hand_on=False)
    phase("valid_after_hand", 1.2)
    phase("two_wp_belief", 1.2, hand_on=False, action=lambda: belief_pub.publish(two_wps))
    phase("valid_after_belief", 1.5)
    for node in ("robot_goal", "robot_stop"):
        marks[f"kill_{node}"] = rospy.get_time()
        marks[f"pid_{node}"] = kill_9(node)
        phase(f"after_kill_{node}", 5.0)
    with rec.lock:
        return {"marks": marks, **rec.data}



def scenario_monitor_go(wait_s: float = 15.0) -> dict:
    """session_monitor (wait_for_ready) before and after the operator's go: is it subscribed to the participant's
    events before tool/ready? Then the go and, 50 ms later, the participant's first reach and, at 0.5 s, its task start
    on WP 0, as the participant sends them (its reach comes 1 s of sim time after the go: a fraction of a second of
    wall time when the station runs as fast as possible)."""
    ready = rospy.Publisher("tool/ready", Bool, queue_size=1, latch=True)
    events = rospy.Publisher("human/task_events", HumanTask, queue_size=10)
    t_wait = rospy.get_time()
    while not rospy.is_shutdown() and events.get_num_connections() == 0 and rospy.get_time() - t_wait < wait_s:
        rospy.sleep(0.02)
    subscribed_before_go = events.get_num_connections() > 0
    ready.publish(Bool(data=True))

    def event(kind: str, wp: int) -> None:
        msg = HumanTask(event=kind, wp=wp)
        msg.header.stamp = rospy.Time.now()
        events.publish(msg)

    rospy.sleep(0.05)
    event("reach_started", 0)
    rospy.sleep(0.45)
    event("task_started", 0)
    rospy.sleep(1.0)
    return {"subscribed_before_go": subscribed_before_go}


if __name__ == "__main__":
    name, out = sys.argv[1], sys.argv[2]
    kwargs = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    rospy.init_node(f"driver_{name}", anonymous=True)
    result = globals()[f"scenario_{name}"](**kwargs)
    Path(out).write_text(json.dumps(result))
