"""The fault injector: one node per fault-campaign session (hrc_tool/experiment/fault_campaign.py starts it as
``python -m hrc_tool.ros.fault_injector FAULT_JSON OUT_JSON [CONFIG_DIR]``) that applies one fault of the
catalogue (hrc_tool/experiment/faults.py) ``start_s`` of sim time after /tool/ready and measures what follows:

* the executed EE speed (finite differences of /robot/ee_pose_stamped over >= speed_min_dt_s);
* the periods in which a tool or safety input was stale (gaps between header stamps longer than the consumer's
  timeout, read from safety.yaml and tool.yaml);
* every rosout line from the fault's start until one throttle period (+ log_tail_s) after its end;
* robot_twist's status from twist_status_after_s after the fault's end (moving, or zero and why);
* /robot/possible_goals ``violations`` and stalled WPs, the constraints and T_min.

It rewrites OUT_JSON every write_period_s and at exit; the runner reads it after the session. Timeouts and
rates: config/faults.yaml (CampaignConfig). Kill: SIGKILL through the node's XML-RPC PID; freeze and dropout:
SIGSTOP of skeleton_playback (its last messages re-published with fresh stamps for a freeze); flood: the latest
inputs re-published at ``rate_factor`` times their rate; malformed: bursts of invalid messages on every input;
master restart: SIGKILL of the master and a new empty one on the same port; /clock back: one old /clock.
"""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped, TwistStamped
from rosgraph_msgs.msg import Clock, Log
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float32MultiArray, Float64MultiArray, Int32, Int32MultiArray

from hrc_common.log_throttle import fault_class
from hrc_tool.experiment.faults import CONFIG_DIR, NODE_TOPICS, CampaignConfig, Fault, SpeedTrack, StaleTracker
from hrc_tool.experiment.harness import master_pid, node_pid, port_of
from hrc_tool.msg import GoalBelief, PoseArrays, PossibleGoals, RobotStop, Skeleton, TwistStatus
from hrc_tool.ros.node_utils import ERROR_PERIOD_S, init_node_on_station_clock

Callback = Callable[[Any], None]


def fault_from_json(text: str) -> Fault:
    """The Fault of the runner's JSON (``asdict``: gaps_s as a list)."""
    doc = json.loads(text)
    return Fault(**{**doc, "gaps_s": tuple(doc.get("gaps_s", ()))})


def inject(fault: Fault, out_path: str, cfg: CampaignConfig) -> None:  # noqa: C901 - one node, one loop, one branch per fault kind
    master = init_node_on_station_clock("fault_injector")
    lock = threading.Lock()
    doc: dict[str, Any] = {"fault": asdict(fault), "t_ready": None, "held": [], "held_wall": [0.0, 0.0], "stale": [],
                 "speeds": [], "rosout": [], "violations": 0, "constraints": None, "t_min": None, "notes": [],
                 "cannot_complete": False, "reason": "", "log_period_s": ERROR_PERIOD_S, "new_master_pid": None,
                 "published": 0, "after": {}, "stalled": []}
    # The consumers' own timeouts (safety.yaml on skeleton, joints, twist; tool.yaml's robot_twist on EE pose,
    # belief, goals, stop): a gap longer than that is a period in which the consumer saw no input.
    stale = {topic: StaleTracker(t) for topic, t in cfg.stale_timeouts_s.items()}
    speed = SpeedTrack(min_dt_s=cfg.speed_min_dt_s)
    last: dict[str, Any] = {}
    state: dict[str, Any] = {"active": False, "log_until": None, "back": None, "kill_wall": None, "after": None}

    def arrival(topic: str) -> Callback:   # staleness from the header stamps (the injector's own lag does not count)
        def cb(msg: Any) -> None:
            with lock:
                if doc["t_ready"] is not None:
                    stale[topic].arrival(msg.header.stamp.to_sec())
        return cb

    def keep(name: str, also_stale: str | None = None) -> Callback:
        def cb(msg: Any) -> None:
            with lock:
                if not state["active"]:
                    last[name] = msg
                if also_stale and doc["t_ready"] is not None:
                    stale[also_stale].arrival(msg.header.stamp.to_sec())
        return cb

    def on_ready(msg: Bool) -> None:
        with lock:
            if msg.data and doc["t_ready"] is None:
                doc["t_ready"] = rospy.get_time()

    def on_ee(msg: PoseStamped) -> None:
        p = msg.pose.position
        with lock:
            speed.pose(msg.header.stamp.to_sec(), p.x, p.y, p.z)
            if doc["t_ready"] is not None:
                stale["/robot/ee_pose_stamped"].arrival(msg.header.stamp.to_sec())

    def on_goals(msg: PossibleGoals) -> None:
        with lock:
            doc["violations"] = max(doc["violations"], int(msg.violations))
            for j in msg.stalled:
                if int(j) not in doc["stalled"]:
                    doc["stalled"].append(int(j))
            if doc["t_ready"] is not None:
                stale["/robot/possible_goals"].arrival(msg.header.stamp.to_sec())

    def on_log(msg: Log) -> None:
        w = time.monotonic()
        with lock:
            if state["log_until"] is not None and doc["held_wall"][0] <= w <= state["log_until"] and len(doc["rosout"]) < 20000:
                doc["rosout"].append([w, msg.name, msg.msg[:300]])

    def store(key: str, fn: Callable[[Any], object]) -> Callback:
        def cb(msg: Any) -> None:
            with lock:
                doc[key] = fn(msg)
                if not state["active"]:
                    last[key] = msg
        return cb

    def back(_msg: Any) -> None:
        with lock:
            if state["kill_wall"] is not None and state["back"] is None and time.monotonic() > state["kill_wall"] + cfg.respawn_min_s:
                state["back"] = rospy.get_time()

    rospy.Subscriber("/tool/ready", Bool, on_ready, queue_size=1)
    rospy.Subscriber("/robot/ee_pose_stamped", PoseStamped, on_ee, queue_size=1000)
    rospy.Subscriber("/robot/ee_pose", Pose, keep("ee"), queue_size=50)
    rospy.Subscriber("/human/hand_pose", Pose, keep("hand"), queue_size=50)
    rospy.Subscriber("/human/hand_pose_stamped", PoseStamped, keep("hand_st"), queue_size=50)
    rospy.Subscriber("/human/skeleton", Skeleton, keep("skeleton", "/human/skeleton"), queue_size=1000)
    for topic, kind in (("/joint_states", JointState), ("/robot/twist_stamped", TwistStamped), ("/human/goal_belief", GoalBelief),
                        ("/robot/stop", RobotStop)):
        rospy.Subscriber(topic, kind, arrival(topic), queue_size=1000)   # deep: a lagging injector must not drop (a false gap)
    rospy.Subscriber("/robot/possible_goals", PossibleGoals, on_goals, queue_size=1000)
    rospy.Subscriber("/workpieces/constraints", Int32MultiArray, store("constraints", lambda m: list(m.data)), queue_size=1)
    rospy.Subscriber("/human/min_task_time", Float32MultiArray, store("t_min", lambda m: list(m.data)), queue_size=1)
    rospy.Subscriber("/workpieces/poses", PoseArray, store("wps", lambda m: len(m.poses)), queue_size=1)
    rospy.Subscriber("/workpieces/robot_goal_poses", PoseArrays, store("goal_poses", lambda m: len(m.arrays)), queue_size=1)
    rospy.Subscriber("/rosout_agg", Log, on_log, queue_size=500)

    def on_twist_status(msg: TwistStatus) -> None:   # after the fault: is the tool still deciding?
        with lock:
            if state["after"] is not None and rospy.get_time() >= state["after"]:
                key = f"zero: {fault_class(msg.reason)}" if msg.zero else "moving"
                doc["after"][key] = doc["after"].get(key, 0) + 1

    rospy.Subscriber("/robot_twist/status", TwistStatus, on_twist_status, queue_size=50)
    if fault.kind == "kill":
        rospy.Subscriber(NODE_TOPICS[fault.target], rospy.AnyMsg, back, queue_size=5)
    # Publishers made at start, so that their connections stand before the fault.
    pubs: dict[str, Any] = {}
    if fault.kind in ("freeze", "flood", "malformed"):
        pubs = {"hand": rospy.Publisher("/human/hand_pose", Pose, queue_size=50),
                "hand_st": rospy.Publisher("/human/hand_pose_stamped", PoseStamped, queue_size=50),
                "skeleton": rospy.Publisher("/human/skeleton", Skeleton, queue_size=50),
                "ee": rospy.Publisher("/robot/ee_pose", Pose, queue_size=100)}
    if fault.kind in ("flood", "malformed"):
        pubs.update({"wps": rospy.Publisher("/workpieces/poses", PoseArray, queue_size=10),
                     "goal_poses": rospy.Publisher("/workpieces/robot_goal_poses", PoseArrays, queue_size=10),
                     "constraints": rospy.Publisher("/workpieces/constraints", Int32MultiArray, queue_size=10),
                     "t_min": rospy.Publisher("/human/min_task_time", Float32MultiArray, queue_size=10)})
    if fault.kind == "malformed":
        pubs.update({"joints": rospy.Publisher("/joint_states", JointState, queue_size=10),
                     "twist": rospy.Publisher("/robot/twist", Float64MultiArray, queue_size=10),
                     "done": rospy.Publisher("/robot/goal_done", Int32, queue_size=10),
                     "task_done": rospy.Publisher("/human/task_done", Int32, queue_size=10),
                     "belief": rospy.Publisher("/human/goal_belief", GoalBelief, queue_size=10),
                     "goals": rospy.Publisher("/robot/possible_goals", PossibleGoals, queue_size=10)})
    clock_pub = rospy.Publisher("/clock", Clock, queue_size=1) if fault.kind == "clock_back" else None

    def write() -> None:
        with lock:
            t_end = rospy.get_time()
            doc["stale"] = sorted([a, b, topic] for topic, tr in stale.items() for a, b in tr.close(t_end))
            doc["speeds"] = [list(s) for s in speed.samples]
            text = json.dumps(doc)
        Path(out_path).write_text(text)

    def pid_of(node: str) -> int:
        uri = master.lookupNode("/" + node)
        return node_pid(uri, "/fault_injector")

    def publish(name: str, msg: Any) -> None:
        try:
            pubs[name].publish(msg)
            doc["published"] += 1
        except rospy.ROSException:
            pass

    def malformed(k: int) -> None:
        nan = float("nan")
        p = Pose()
        # NaN or inf: a finite position would be a valid (spoofed) hand, not a malformed one (the belief would
        # jump between the real and the fake hand: a fault of the input, not a refusal of it)
        p.position.x, p.position.y, p.position.z = (nan, 0.0, 0.1) if k % 2 else (float("inf"), 0.0, 0.1)
        p.orientation.w = 1.0 if k % 2 else 0.0             # a zero quaternion on the other half
        publish("hand", p)
        st = PoseStamped(pose=p)
        st.header.stamp, st.header.frame_id = rospy.Time.now(), "robot_base" if k % 3 else "camera"
        publish("hand_st", st)
        sk = copy.deepcopy(last.get("skeleton")) or Skeleton()
        sk.header.stamp = rospy.Time.now()
        if k % 3 == 0:
            sk.header.frame_id = "kinect_wrong_frame"
        elif k % 3 == 1:
            sk.positions = sk.positions[:3]
        else:
            sk.positions = [copy.deepcopy(q) for q in sk.positions]
            for q in sk.positions:
                q.x = nan
        publish("skeleton", sk)
        e = Pose()
        e.position.x = nan
        e.orientation.w = 1.0
        publish("ee", e)
        bad = PoseArray()
        bad.header.frame_id = "robot_base"
        bad.poses = [Pose() for _ in range(1 + k % 3)]
        for q in bad.poses[: k % 2 * 3]:        # odd bursts: valid poses, too few of them
            q.orientation.w = 1.0
        publish("wps", bad)
        publish("goal_poses", PoseArrays(arrays=[PoseArray()]))
        publish("constraints", Int32MultiArray(data=[1, 7, 2, 1] if k % 2 else [1, 2]))
        publish("t_min", Float32MultiArray(data=[12.0, -1.0, nan, 12.0]))
        js = JointState()
        js.header.stamp = rospy.Time.now()
        js.position = [0.0, nan, 0.0] if k % 2 else [nan] * 6
        publish("joints", js)
        publish("twist", Float64MultiArray(data=[nan, 0.0, 0.0, 0.0, 0.0, 0.0] if k % 2 else [0.1, 0.0]))
        publish("done", Int32(data=99 if k % 2 else -3))
        publish("task_done", Int32(data=99))
        b = GoalBelief(probabilities=[nan, 0.5] if k % 2 else [0.9, 0.9, 0.9, 0.9], most_likely=11)
        b.header.stamp = rospy.Time.now()
        publish("belief", b)
        g = PossibleGoals(wp_indices=[42], constraints=[9], timers_s=[nan])
        g.header.stamp = rospy.Time.now()
        publish("goals", g)

    def flood_thread(name: str, rate_hz: float, stop: threading.Event, restamp: bool = False) -> None:
        period, nxt, n = 1.0 / rate_hz, time.monotonic(), 0
        t0 = time.monotonic()
        while not stop.is_set() and not rospy.is_shutdown():
            with lock:
                msg = last.get(name)
            if msg is not None:
                publish(name, msg)
                n += 1
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))
        span = time.monotonic() - t0
        with lock:
            doc.setdefault("flood_hz", {})[name] = [round(n / span if span > 0 else 0.0), rate_hz]

    stopped_pid: list[int] = []

    def sigstop(node: str) -> None:
        pid = pid_of(node)
        os.kill(pid, signal.SIGSTOP)
        stopped_pid.append(pid)

    def sigcont() -> None:
        while stopped_pid:
            try:
                os.kill(stopped_pid.pop(), signal.SIGCONT)
            except ProcessLookupError:
                pass

    rate_wall = cfg.poll_s
    try:
        while not rospy.is_shutdown() and doc["t_ready"] is None:
            time.sleep(0.05)
        t_ready = doc["t_ready"]
        windows = [(t_ready + a, t_ready + b) for a, b in fault.windows()]
        while not rospy.is_shutdown() and rospy.get_time() < windows[0][0]:
            time.sleep(rate_wall)
        with lock:
            state["active"] = True
            doc["held_wall"][0] = time.monotonic()
            state["log_until"] = float("inf")
        t_start = rospy.get_time()
        try:
            if fault.kind == "kill":
                pid = pid_of(fault.target)
                with lock:
                    state["kill_wall"] = time.monotonic()
                os.kill(pid, signal.SIGKILL)
                rospy.logwarn(f"fault_injector: SIGKILL /{fault.target} (pid {pid})")
                deadline = time.monotonic() + cfg.respawn_wait_s
                while not rospy.is_shutdown() and state["back"] is None and time.monotonic() < deadline:
                    time.sleep(0.02)
                t_back = state["back"]
                doc["held"] = [[t_start, t_back if t_back is not None else rospy.get_time()]]
                if t_back is None:
                    doc["cannot_complete"] = True
                    doc["reason"] = (f"/{fault.target} is not respawned (respawn=false"
                                     f"{', required=true: the launch ends' if fault.target == 'robot_sim' else ''})")
                else:
                    doc["notes"].append(f"/{fault.target} back after {t_back - t_start:.1f} s")
            elif fault.kind in ("freeze", "dropout"):
                for a, b in windows:
                    while not rospy.is_shutdown() and rospy.get_time() < a:
                        time.sleep(rate_wall)
                    with lock:
                        state["active"] = True
                        frozen: dict[str, Any] = {k: copy.deepcopy(last.get(k)) for k in ("hand", "hand_st", "skeleton")}
                    sigstop("skeleton_playback")
                    doc["held"].append([rospy.get_time(), b])
                    nxt = rospy.get_time()
                    while not rospy.is_shutdown() and rospy.get_time() < b:
                        if fault.kind == "freeze" and rospy.get_time() >= nxt:
                            now = rospy.Time.now()
                            if frozen["hand"] is not None:
                                publish("hand", frozen["hand"])
                            for key in ("hand_st", "skeleton"):
                                if frozen[key] is not None:
                                    frozen[key].header.stamp = now
                                    publish(key, frozen[key])
                            nxt += 1.0 / cfg.freeze_rate_hz
                        time.sleep(rate_wall)
                    sigcont()
                    with lock:
                        state["active"] = False
            elif fault.kind == "flood":
                stop = threading.Event()
                f = fault.rate_factor
                # each input at rate_factor x its nominal rate: hand and skeleton 30 Hz, EE 100 Hz, latched 1 Hz
                threads = [threading.Thread(target=flood_thread, args=(n, r * f, stop), daemon=True)
                           for n, r in (("hand", 30.0), ("hand_st", 30.0), ("skeleton", 30.0), ("ee", 100.0),
                                        ("wps", 1.0), ("goal_poses", 1.0), ("constraints", 1.0), ("t_min", 1.0))]
                for th in threads:
                    th.start()
                t_end = windows[0][1]
                while not rospy.is_shutdown() and rospy.get_time() < t_end:
                    time.sleep(0.02)
                stop.set()
                for th in threads:
                    th.join(timeout=2.0)
                doc["held"] = [[t_start, rospy.get_time()]]
                rates = doc.get("flood_hz", {})
                doc["notes"].append("achieved Hz (asked): " + ", ".join(f"{k} {a} ({b:g})" for k, (a, b) in sorted(rates.items())))
            elif fault.kind == "malformed":
                burst, t_end, nxt = 0, windows[0][1], rospy.get_time()
                while not rospy.is_shutdown() and rospy.get_time() < t_end:
                    if rospy.get_time() >= nxt:   # behind schedule (a busy core): the next burst at once
                        malformed(burst)
                        burst += 1
                        nxt += 1.0 / cfg.malformed_rate_hz
                    else:
                        time.sleep(rate_wall)
                doc["held"] = [[t_start, rospy.get_time()]]
                doc["notes"].append(f"{burst} bursts, {doc['published']} messages")
            elif fault.kind == "master_restart":
                uri = os.environ["ROS_MASTER_URI"]
                port = port_of(uri)
                os.kill(master_pid(uri), signal.SIGKILL)
                time.sleep(cfg.master_restart_delay_s)
                proc = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, start_new_session=True)
                with lock:
                    doc["new_master_pid"] = proc.pid
                write()
                t_end = windows[0][1]
                while not rospy.is_shutdown() and rospy.get_time() < t_end:
                    time.sleep(0.02)
                doc["held"] = [[t_start, rospy.get_time()]]
            elif fault.kind == "clock_back":
                now = rospy.get_time()
                assert clock_pub is not None
                clock_pub.publish(Clock(clock=rospy.Time.from_sec(max(0.0, now - cfg.clock_back_s))))
                t_end = now + fault.duration_s
                deadline = time.monotonic() + cfg.clock_back_wait_s
                while not rospy.is_shutdown() and rospy.get_time() < t_end and time.monotonic() < deadline:
                    time.sleep(0.02)
                doc["held"] = [[now, max(rospy.get_time(), now)]]
        finally:
            sigcont()
        with lock:
            doc["held_wall"][1] = time.monotonic()
            state["log_until"] = doc["held_wall"][1] + ERROR_PERIOD_S + cfg.log_tail_s
            state["active"] = False
            state["after"] = rospy.get_time() + cfg.twist_status_after_s
        last_write = 0.0
        while not rospy.is_shutdown():
            if time.monotonic() - last_write > cfg.write_period_s:
                write()
                last_write = time.monotonic()
            time.sleep(0.05)
    except Exception as exc:  # noqa: BLE001 - the injector's own failure is part of the result
        with lock:
            doc["notes"].append(f"injector: {type(exc).__name__}: {exc}")
        if not math.isfinite(doc["held_wall"][1]) or doc["held_wall"][1] == 0.0:
            doc["held_wall"][1] = time.monotonic()
    finally:
        sigcont()
        write()


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (2, 3):
        raise SystemExit("usage: python -m hrc_tool.ros.fault_injector FAULT_JSON OUT_JSON [CONFIG_DIR]")
    cfg = CampaignConfig.load(Path(argv[2]) if len(argv) == 3 else CONFIG_DIR)
    inject(fault_from_json(argv[0]), argv[1], cfg)


if __name__ == "__main__":
    main()
