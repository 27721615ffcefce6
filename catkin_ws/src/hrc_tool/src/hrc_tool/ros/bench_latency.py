"""The tool benchmark's ROS side (scripts/bench_tool): end-to-end latency from /human/hand_pose to the
/robot/twist_stamped it causes through a running tool graph (matched through robot_twist/status.belief_hand_seq
and the shared stamp), and the transport's floor through a relay node that does no work (run as
``python -m hrc_tool.ros.bench_latency``: one rospy hop each way). Wall-clock times (s, time.time())."""

from __future__ import annotations

import subprocess
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import rospy
from geometry_msgs.msg import Pose, PoseArray, TwistStamped
from std_msgs.msg import Float32MultiArray, Int32MultiArray

from hrc_common.geometry import FloatArray, quat_from_rpy
from hrc_tool.experiment.harness import stop_process
from hrc_tool.msg import PoseArrays, TwistStatus
from hrc_tool.ros import convert

DOWN = quat_from_rpy(np.pi, 0.0, 0.0)   # the EE pointing down


def latency_run(wp: FloatArray, goals: list[tuple[FloatArray, FloatArray]], codes: npt.NDArray[np.int_], rng: np.random.Generator,
                messages: int, start_graph: Callable[[], subprocess.Popen[Any]]) -> dict[str, float]:
    """One configuration (WP positions, goal poses per WP, constraint codes; hand samples drawn with ``rng``)
    through a graph started for it (``start_graph``) after its latched inputs are out: the tool keeps a
    session's WP count, so a graph that saw another configuration's scene would refuse this one."""
    n_wp = len(wp)
    latch = dict(queue_size=1, latch=True)
    pubs = [
        (rospy.Publisher("workpieces/poses", PoseArray, **latch), convert.make_pose_array(wp, np.tile([0, 0, 0, 1.0], (n_wp, 1)))),
        (rospy.Publisher("workpieces/constraints", Int32MultiArray, **latch), Int32MultiArray(data=codes.tolist())),
        (rospy.Publisher("human/min_task_time", Float32MultiArray, **latch), Float32MultiArray(data=[2.0] * n_wp)),
    ]
    arrays = PoseArrays()
    arrays.arrays = [convert.make_pose_array(*g) for g in goals]
    pubs.append((rospy.Publisher("workpieces/robot_goal_poses", PoseArrays, **latch), arrays))
    for pub, msg in pubs:
        pub.publish(msg)
    graph = start_graph()
    time.sleep(3.0)
    hand_pub = rospy.Publisher("human/hand_pose", Pose, queue_size=100, tcp_nodelay=True)
    ee_pub = rospy.Publisher("robot/ee_pose", Pose, queue_size=100, tcp_nodelay=True)
    lock = threading.Lock()
    arrivals: dict[float, float] = {}
    first_for_seq: dict[int, float] = {}
    twist_times: list[float] = []

    def on_twist(msg: TwistStamped) -> None:
        now = time.time()
        with lock:
            arrivals[msg.header.stamp.to_sec()] = now
            twist_times.append(now)

    def on_status(msg: TwistStatus) -> None:
        with lock:
            if msg.belief_hand_seq not in first_for_seq and not msg.zero:
                first_for_seq[msg.belief_hand_seq] = msg.header.stamp.to_sec()

    subs = [
        rospy.Subscriber("robot/twist_stamped", TwistStamped, on_twist, queue_size=1000, tcp_nodelay=True),
        rospy.Subscriber("robot_twist/status", TwistStatus, on_status, queue_size=1000, tcp_nodelay=True),
    ]
    ee_msg = convert.make_pose(np.array([0.3, 0.0, 0.35]), DOWN)
    stop_ee = threading.Event()

    def ee_loop() -> None:
        while not stop_ee.is_set():
            ee_pub.publish(ee_msg)
            time.sleep(0.01)

    threading.Thread(target=ee_loop, daemon=True).start()
    # Warm up until the twist is non-zero (all inputs fresh), then note the seq offset.
    hand_points = wp[rng.integers(n_wp, size=messages + 400)] + [0, 0, 0.08]
    warm = 0
    deadline = time.time() + 30
    while time.time() < deadline:
        # Modulo: a slow start (a loaded machine) may need more warm-up samples than the 400 spare ones.
        hand_pub.publish(convert.make_pose(hand_points[warm % len(hand_points)], np.array([0, 0, 0, 1.0])))
        warm += 1
        time.sleep(0.01)
        with lock:
            if first_for_seq:
                break
    time.sleep(0.5)
    with lock:
        base = max(first_for_seq) if first_for_seq else 0
        n_twists_before = len(twist_times)
    sends = []
    t_start = time.time()
    for i in range(messages):
        target = t_start + i * 0.01
        time.sleep(max(0.0, target - time.time()))
        sends.append(time.time())
        hand_pub.publish(convert.make_pose(hand_points[(warm + i) % len(hand_points)], np.array([0, 0, 0, 1.0])))
    time.sleep(0.5)
    stop_ee.set()
    t_end = time.time()
    with lock:
        lat = []
        for i, sent in enumerate(sends):
            stamp = first_for_seq.get(base + 1 + i)
            if stamp is not None and stamp in arrivals:
                lat.append(arrivals[stamp] - sent)
        rate = (len(twist_times) - n_twists_before) / (t_end - t_start)
    for s in subs:
        s.unregister()
    stop_graph(graph)
    for pub, _ in pubs:
        pub.unregister()   # no latched message of this configuration for the next graph
    lat_ms = np.array(lat) * 1e3
    return {"p50_ms": float(np.median(lat_ms)), "p99_ms": float(np.percentile(lat_ms, 99)), "matched": len(lat), "sent": messages, "twist_hz": rate}


def stop_graph(graph: subprocess.Popen[Any]) -> None:
    """SIGINT to the graph's roslaunch (SIGKILL after 20 s), then 1 s for its nodes to leave the master."""
    stop_process(graph, wait_s=20.0)
    time.sleep(1.0)


def relay_node() -> None:
    """The relay node (``python -m hrc_tool.ros.bench_latency``): republish each human/hand_pose as
    robot/twist_stamped stamped with position.x."""
    rospy.init_node("bench_relay")
    pub = rospy.Publisher("robot/twist_stamped", TwistStamped, queue_size=10)

    def on_hand(msg: Pose) -> None:
        out = TwistStamped()
        out.header.stamp = rospy.Time.from_sec(msg.position.x)
        pub.publish(out)

    rospy.Subscriber("human/hand_pose", Pose, on_hand, queue_size=10, tcp_nodelay=True)
    rospy.spin()


def relay_latency(messages: int) -> dict[str, float]:
    """Hand poses at 100 Hz to the relay node and back: the transport's floor (ms)."""
    lock = threading.Lock()
    arrivals: dict[float, float] = {}

    def on_twist(msg: TwistStamped) -> None:
        with lock:
            arrivals[msg.header.stamp.to_sec()] = time.time()

    pub = rospy.Publisher("human/hand_pose", Pose, queue_size=100, tcp_nodelay=True)
    sub = rospy.Subscriber("robot/twist_stamped", TwistStamped, on_twist, queue_size=1000, tcp_nodelay=True)
    time.sleep(2.0)
    sent: dict[float, float] = {}
    for i in range(messages):
        msg = Pose()
        msg.position.x = float(i + 1)
        sent[float(i + 1)] = time.time()
        pub.publish(msg)
        time.sleep(0.01)
    time.sleep(0.5)
    sub.unregister()
    with lock:
        lat_ms = np.array([arrivals[k] - v for k, v in sent.items() if k in arrivals]) * 1e3
    return {"p50_ms": float(np.median(lat_ms)), "p99_ms": float(np.percentile(lat_ms, 99)), "matched": len(lat_ms),
            "sent": messages}


if __name__ == "__main__":
    relay_node()
