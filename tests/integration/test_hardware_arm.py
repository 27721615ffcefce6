"""kinova_adapter against robot_sim as a kinova-ros look-alike, on a real roscore.

robot_sim runs with ``driver_interface: kinova`` (PoseVelocity in on /j2n6s300_driver/in/cartesian_velocity,
out/tool_pose and out/joint_state at 10 Hz); kinova_adapter sits between it and robot/twist, which this file's
driver (run as its own rospy node: ``python test_hardware_arm.py SCENARIO OUT.json KWARGS``) publishes as the
tool would. Checked: a constant twist moves the simulated EE by v dt; a rotation comes out of the adapter in
the effector frame and turns the EE about the commanded base-frame axis; a stale twist gives the first zero
within two cycles of the watchdog's timeout, five zeros, then silence (and the arm stops); the relayed EE pose
and joint states; a tool pose in the wrong frame and a NaN twist are refused with a clear error.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, TransformStamped
from kinova_msgs.msg import PoseVelocity
from kortex_driver.msg import TwistCommand
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64MultiArray, Int32

from hrc_common.geometry import quat_to_matrix, rotation_vector_between
from hrc_tool.hardware.arm_kinova import POSE_VELOCITY_FIELDS
from hrc_tool.msg import PoseArrays, PossibleGoals
from hrc_tool.ros import convert

HERE = Path(__file__).resolve().parent
ROBOT = "j2n6s300"
DRIVER = f"/{ROBOT}_driver"
TIMEOUT_S = 0.1      # kinova_adapter twist_timeout_s (config/hardware.yaml)
ZERO_CYCLES = 5
CYCLE_S = 0.01

LAUNCH = """<launch>
  <include file="$(find hrc_tool)/launch/station.launch">
    <arg name="tool" value="false"/>
    <arg name="camera" value="false"/>
    <arg name="human" value="none"/>
    <arg name="monitor" value="false"/>
    <arg name="workpieces_source" value="none"/>
    <arg name="output" value="screen"/>
    <arg name="real_time_factor" value="1.0"/>
  </include>
  <param name="robot_sim/driver_interface" value="kinova"/>
  <rosparam command="load" file="$(find hrc_tool)/config/hardware.yaml"/>
  <node pkg="hrc_tool" type="kinova_adapter" name="kinova_adapter" output="screen">
    <param name="robot" value="j2n6s300"/>
  </node>
</launch>
"""


def _log(ros, text: str, timeout_s: float = 15.0) -> str:
    deadline = time.monotonic() + timeout_s
    while True:
        log = (ros.tmp / "roslaunch_0.log").read_text(errors="replace")
        if text in log or time.monotonic() > deadline:
            return log
        time.sleep(0.5)


def _rotvec(q_from: list[float], q_to: list[float]) -> np.ndarray:
    return rotation_vector_between(np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float))


@pytest.mark.solo  # wall-clock watchdog timing (the adapter's 100 Hz loop against the twist's arrival)
@pytest.mark.timeout(120)
def test_kinova_adapter_moves_the_lookalike_arm_stops_on_a_stale_twist_and_refuses_bad_input(ros) -> None:
    launch = ros.tmp / "arm.launch"
    launch.write_text(LAUNCH)
    ros.launch(str(launch))
    r = ros.drive("phases", timeout_s=90.0, script=Path(__file__).name)
    m = r["marks"]
    cmds = np.array(r["commands"])      # sim arrival s (the adapter's clock under /use_sim_time), 6 PoseVelocity values
    poses = [p for p in r["tool_pose"] if p[1] != "world"]   # sim stamp s, frame, xyz, quat (not the driver's bad one)

    # The driver's feedback: PoseStamped in j2n6s300_link_base, relayed to robot/ee_pose_stamped in robot_base
    # (identity T_base_driver: the same coordinates), joint_state relayed with the JACO2 model's names.
    assert {p[1] for p in poses} == {f"{ROBOT}_link_base"} and len(r["tool_pose"]) == len(poses) + 1
    relayed = {round(e[0], 3): e for e in r["ee_stamped"]}
    matched = [p for p in poses if round(p[0], 3) in relayed]
    assert len(matched) >= 0.9 * len(poses) > 30
    for p in matched:
        e = relayed[round(p[0], 3)]
        assert e[1] == "robot_base" and np.allclose(e[2], p[2], atol=1e-9)
    assert r["joint_names"] == [f"jaco2_joint_{i}" for i in range(1, 7)]
    assert r["driver_joint_names"][:6] == [f"{ROBOT}_joint_{i}" for i in range(1, 7)]

    # Constant twist: after the 0.08 s acceleration ramp, displacement = v dt in sim time (the feedback's stamps).
    v = np.array(r["linear"])
    seg = [p for p in poses if m["linear_sim"] + 0.4 <= p[0] <= m["linear_end_sim"] - 0.05]
    dt = seg[-1][0] - seg[0][0]
    assert dt > 1.2
    moved = np.array(seg[-1][2]) - np.array(seg[0][2])
    assert np.linalg.norm(moved - v * dt) < 1.5e-3, (moved, v * dt)

    # Stale twist: the first zero within two cycles of the timeout, exactly ZERO_CYCLES zeros, then silence.
    after = cmds[(cmds[:, 0] > m["linear_last_twist"]) & (cmds[:, 0] < m["silence_end_sim"])]
    zero = np.all(after[:, 1:] == 0.0, axis=1)
    first_zero = int(np.argmax(zero))
    assert zero.any() and not zero[:first_zero].any() and zero[first_zero:].all()
    assert int(zero.sum()) == ZERO_CYCLES
    assert after[first_zero, 0] - m["linear_last_twist"] <= TIMEOUT_S + 2 * CYCLE_S + 0.01
    # Not sooner than the timeout, less one cycle: each process keeps its own copy of the sim clock (the last /clock it
    # received), and on a loaded machine the adapter's may be a tick behind this one's (measured: 0.09 s).
    assert after[first_zero, 0] - m["linear_last_twist"] >= TIMEOUT_S - CYCLE_S - 0.005
    assert after[-1, 0] < m["silence_end_sim"] - 0.5, "silence after the zeros"
    # ... and the arm stops (the look-alike's own watchdog, as the driver's: commands stopped).
    rest = [p for p in poses if m["silence_sim"] + 0.4 <= p[0] <= m["silence_end_sim"]]
    assert len(rest) >= 4 and np.abs(np.array([p[2] for p in rest]) - rest[0][2]).max() < 1e-5

    # Rotation: the adapter sends the base-frame w in the effector frame (R^T w with the tool pose it had), and
    # the EE turns about the commanded base axis by w dt.
    w = np.array(r["angular"])
    first_rot = cmds[(cmds[:, 0] > m["angular_sim"]) & np.any(cmds[:, 4:] != 0.0, axis=1)][0]
    R = quat_to_matrix(np.asarray(r["pose_before_rotation"][3]))
    assert np.allclose(first_rot[4:], R.T @ w, atol=1e-5), (first_rot[4:], R.T @ w)
    assert np.allclose(first_rot[1:4], 0.0)
    seg = [p for p in poses if m["angular_sim"] + 0.4 <= p[0] <= m["angular_end_sim"] - 0.05]
    dt = seg[-1][0] - seg[0][0]
    turned = _rotvec(seg[0][3], seg[-1][3])
    assert np.linalg.norm(turned - w * dt) < 0.01, (turned, w * dt)

    # A tool pose in another frame: refused, the arm held (zeros), a clear error; the next good one resumes.
    bad = cmds[(cmds[:, 0] > m["bad_frame"]) & (cmds[:, 0] < m["bad_frame"] + 0.15)]
    assert np.any(np.all(bad[:, 1:] == 0.0, axis=1))
    late = cmds[(cmds[:, 0] > m["bad_frame"] + 0.3) & (cmds[:, 0] < m["bad_end_sim"])]
    assert np.any(late[:, 1] != 0.0)
    log = _log(ros, "twist refused")
    assert "tool pose refused: tool pose in frame 'world', expected 'j2n6s300_link_base'" in log
    # A NaN twist: refused with a clear error, the arm held.
    assert "twist refused: twist contains NaN or infinite values" in log
    # From the mark on, inclusive (on a loaded machine the sim clock stands still for a few cycles, so the first zero
    # can arrive at the very sim time of the mark): the moving commands sent before the first NaN arrived (at most
    # three cycles), then exactly ZERO_CYCLES zeros, then silence.
    nan = cmds[(cmds[:, 0] >= m["nan_sim"]) & (cmds[:, 0] < m["nan_sim"] + 0.7)]
    zero = np.all(nan[:, 1:] == 0.0, axis=1)
    first_zero = int(np.argmax(zero))
    assert zero.any() and int(zero.sum()) == ZERO_CYCLES and zero[first_zero:].all() and first_zero <= 3, nan


@pytest.mark.timeout(60)
def test_kortex_adapter_sends_base_frame_twists_explicit_zeros_and_a_zero_on_shutdown(ros) -> None:
    adapter = ros.session.popen(["rosrun", "hrc_tool", "kortex_adapter", "_robot:=my_gen3"], ros.tmp / "kortex_adapter.log")
    r = ros.drive("kortex", timeout_s=45.0, script=Path(__file__).name, pid=adapter.pid)
    cmds = r["commands"]   # wall s, reference_frame, duration, 6 twist values
    assert {c[1] for c in cmds} == {3} and {c[2] for c in cmds} == {0}   # CARTESIAN_REFERENCE_FRAME_BASE, no duration
    moving = [c for c in cmds if c[0] < r["last_twist"] + TIMEOUT_S and any(c[3:])]
    assert len(moving) > 10 and all(np.allclose(c[3:], r["twist"]) for c in moving)   # rad/s: the driver converts
    after = [c for c in cmds if r["last_twist"] < c[0] < r["second"]]
    zeros = [c for c in after if not any(c[3:])]
    assert len(zeros) == 3 and after[-1] is zeros[-1], "three explicit zeros, then silence"
    shut = [c for c in cmds if c[0] > r["sigint"]]
    assert shut and not any(shut[-1][3:]), "a zero on shutdown: the Gen3 keeps its last command"
    assert adapter.wait(timeout=10.0) == 0


@pytest.mark.timeout(60)
def test_the_photo_task_holds_the_arm_for_hold_s_then_reports_goal_done_and_the_wrist_image(ros) -> None:
    adapter = ros.session.popen(["rosrun", "hrc_tool", "kinova_adapter", "_robot:=j2n6s300", "_photo_task:=true",
                                 "_photo_guard:=false", "_wrist_image_topic:=/wrist/image_raw"], ros.tmp / "kinova_adapter.log")
    r = ros.drive("photo", timeout_s=45.0, script=Path(__file__).name)
    cmds = np.array(r["commands"])
    assert [wp for _, wp in r["done"]] == [1], "goal_done once, for the WP whose goal pose the tool is at"
    t_done = r["done"][0][0]
    # From the goal becoming possible to goal_done: zeros only (the hold), for hold_s (1 s) of wall time.
    held = cmds[(cmds[:, 0] > r["possible"] + 0.15) & (cmds[:, 0] < t_done - 0.02)]
    assert len(held) > 50 and np.all(held[:, 1:] == 0.0)
    assert 1.0 - 0.05 <= t_done - r["possible"] <= 1.0 + 0.3
    before = cmds[(cmds[:, 0] > r["possible"] - 0.5) & (cmds[:, 0] < r["possible"])]
    after = cmds[cmds[:, 0] > t_done + 0.05]
    assert np.all(before[:, 1] != 0.0) and len(after) > 20 and np.all(after[:, 1] != 0.0), "moving before and after"
    assert r["photos"] == [[4, 3, "rgb8"]], "the wrist camera's newest image is the photo"
    adapter.terminate()


# --- the drivers (their own rospy nodes) --------------------------------------------------------------------


def _wait_for_sim_time(timeout_s: float = 30.0) -> None:
    from station_drivers import wait_for_sim_time  # this file's directory is on sys.path when it runs as a driver

    wait_for_sim_time(timeout_s, node="arm_driver")


def _phases(linear: list[float], angular: list[float]) -> dict:
    lock = threading.Lock()
    out: dict = {"commands": [], "tool_pose": [], "ee_stamped": [], "joint_names": None, "driver_joint_names": None,
                 "marks": {}, "linear": linear, "angular": angular}

    def on_cmd(msg: PoseVelocity) -> None:
        with lock:
            out["commands"].append([rospy.get_time(), *[float(getattr(msg, k)) for k in POSE_VELOCITY_FIELDS]])

    def on_tool(msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        with lock:
            out["tool_pose"].append([msg.header.stamp.to_sec(), msg.header.frame_id, [p.x, p.y, p.z], [q.x, q.y, q.z, q.w]])

    def on_ee(msg: PoseStamped) -> None:
        p = msg.pose.position
        with lock:
            out["ee_stamped"].append([msg.header.stamp.to_sec(), msg.header.frame_id, [p.x, p.y, p.z]])

    def on_joints(msg: JointState) -> None:
        out["joint_names"] = list(msg.name)

    def on_driver_joints(msg: JointState) -> None:
        out["driver_joint_names"] = list(msg.name)

    rospy.Subscriber(f"{DRIVER}/in/cartesian_velocity", PoseVelocity, on_cmd, queue_size=100, tcp_nodelay=True)
    rospy.Subscriber(f"{DRIVER}/out/tool_pose", PoseStamped, on_tool, queue_size=100)
    rospy.Subscriber("/robot/ee_pose_stamped", PoseStamped, on_ee, queue_size=100)
    rospy.Subscriber("/joint_states", JointState, on_joints, queue_size=10)
    rospy.Subscriber(f"{DRIVER}/out/joint_state", JointState, on_driver_joints, queue_size=10)
    twist_pub = rospy.Publisher("/robot/twist", Float64MultiArray, queue_size=10, tcp_nodelay=True)
    bad_pub = rospy.Publisher(f"{DRIVER}/out/tool_pose", PoseStamped, queue_size=1)
    deadline = time.monotonic() + 30.0
    while (not out["tool_pose"] or out["joint_names"] is None or twist_pub.get_num_connections() == 0
           or bad_pub.get_num_connections() == 0):
        if time.monotonic() > deadline:
            raise RuntimeError("no tool pose / joint states from the look-alike through the adapter")
        time.sleep(0.05)
    time.sleep(0.5)

    def mark(name: str) -> None:
        out["marks"][name] = time.monotonic()
        out["marks"][name + "_sim"] = rospy.get_time()

    def elapsed(start: float, start_sim: float, duration_s: float) -> bool:
        """``duration_s`` passed in wall and in sim time (a loaded machine runs the simulator slower)."""
        return time.monotonic() - start >= duration_s and rospy.get_time() - start_sim >= duration_s

    def wait(duration_s: float) -> None:
        start, start_sim = time.monotonic(), rospy.get_time()
        while not elapsed(start, start_sim, duration_s):
            time.sleep(0.01)

    def publish_for(twist: list[float], duration_s: float, hook: tuple[float, object] | None = None) -> float:
        """The twist at 50 Hz (a tool's rate is at least that) for duration_s of wall and sim time; the last send
        (sim time)."""
        start, start_sim = time.monotonic(), rospy.get_time()
        last = start_sim
        hooked = False
        while not elapsed(start, start_sim, duration_s):
            twist_pub.publish(Float64MultiArray(data=list(twist)))
            last = rospy.get_time()
            if hook is not None and not hooked and time.monotonic() - start >= hook[0]:
                hook[1]()  # type: ignore[operator]
                hooked = True
            time.sleep(0.02)
        return last

    mark("linear")
    out["marks"]["linear_last_twist"] = publish_for([*linear, 0.0, 0.0, 0.0], 2.0)
    mark("linear_end")
    mark("silence")
    wait(1.0)
    mark("silence_end")
    with lock:
        out["pose_before_rotation"] = out["tool_pose"][-1]
    mark("angular")
    publish_for([0.0, 0.0, 0.0, *angular], 1.5)
    mark("angular_end")
    wait(1.0)

    def bad_frame() -> None:
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = rospy.Time.now(), "world"
        msg.pose.orientation.w = 1.0
        out["marks"]["bad_frame"] = rospy.get_time()
        bad_pub.publish(msg)

    mark("bad")
    publish_for([-linear[0], -linear[1], -linear[2], 0.0, 0.0, 0.0], 1.2, hook=(0.4, bad_frame))
    mark("bad_end")
    time.sleep(0.5)
    publish_for([*linear, 0.0, 0.0, 0.0], 0.5)   # moving when the NaNs come
    mark("nan")
    for _ in range(3):
        twist_pub.publish(Float64MultiArray(data=[float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0]))
        time.sleep(0.03)
    wait(0.8)   # in wall *and* sim time: under load the simulator's clock runs slower, its last zeros come later
    return out


def _kortex(pid: int) -> dict:
    """The Gen3 driver's side: TF of tool_frame in base_link at 20 Hz, a twist at 50 Hz for 1 s, silence, then a
    twist again and SIGINT to the adapter while it moves."""
    rospy.init_node("kortex_driver_stand_in")
    lock = threading.Lock()
    out: dict = {"commands": [], "twist": [0.03, -0.02, 0.01, 0.1, 0.0, -0.2]}

    def on_cmd(msg: TwistCommand) -> None:
        t = msg.twist
        with lock:
            out["commands"].append([time.monotonic(), msg.reference_frame, msg.duration, t.linear_x, t.linear_y,
                                    t.linear_z, t.angular_x, t.angular_y, t.angular_z])

    rospy.Subscriber("/my_gen3/in/cartesian_velocity", TwistCommand, on_cmd, queue_size=100, tcp_nodelay=True)
    twist_pub = rospy.Publisher("/robot/twist", Float64MultiArray, queue_size=10, tcp_nodelay=True)
    tf = tf2_ros.TransformBroadcaster()
    stop = threading.Event()

    def broadcast() -> None:
        msg = TransformStamped()
        msg.header.frame_id, msg.child_frame_id = "base_link", "tool_frame"
        msg.transform.translation.x, msg.transform.translation.z = 0.5, 0.3
        msg.transform.rotation.x = 1.0
        while not stop.is_set():
            msg.header.stamp = rospy.Time.now()
            tf.sendTransform(msg)
            time.sleep(0.05)

    threading.Thread(target=broadcast, daemon=True).start()
    deadline = time.monotonic() + 20.0
    while twist_pub.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise RuntimeError("kortex_adapter did not subscribe robot/twist")
        time.sleep(0.05)
    time.sleep(1.0)

    def publish_for(duration_s: float) -> float:
        start = last = time.monotonic()
        while time.monotonic() - start < duration_s:
            twist_pub.publish(Float64MultiArray(data=out["twist"]))
            last = time.monotonic()
            time.sleep(0.02)
        return last

    out["last_twist"] = publish_for(1.0)
    time.sleep(1.0)
    out["second"] = time.monotonic()
    publish_for(0.5)
    out["sigint"] = time.monotonic()
    os.kill(pid, signal.SIGINT)
    time.sleep(1.5)
    stop.set()
    return out


def _photo() -> dict:
    """The driver's tool pose (10 Hz) at WP 1's goal pose, a wrist camera, the tool's twist at 50 Hz; WP 1 becomes
    possible after 1 s."""
    rospy.init_node("photo_stand_in")
    lock = threading.Lock()
    out: dict = {"commands": [], "done": [], "photos": []}

    def on_cmd(msg: PoseVelocity) -> None:
        with lock:
            out["commands"].append([time.monotonic(), *[float(getattr(msg, k)) for k in POSE_VELOCITY_FIELDS]])

    rospy.Subscriber(f"{DRIVER}/in/cartesian_velocity", PoseVelocity, on_cmd, queue_size=100, tcp_nodelay=True)
    rospy.Subscriber("/robot/goal_done", Int32, lambda m: out["done"].append([time.monotonic(), m.data]), queue_size=10)
    rospy.Subscriber("/robot/photo", Image, lambda m: out["photos"].append([m.width, m.height, m.encoding]), queue_size=10)
    twist_pub = rospy.Publisher("/robot/twist", Float64MultiArray, queue_size=10, tcp_nodelay=True)
    pose_pub = rospy.Publisher(f"{DRIVER}/out/tool_pose", PoseStamped, queue_size=2)
    image_pub = rospy.Publisher("/wrist/image_raw", Image, queue_size=1, latch=True)
    latch = dict(queue_size=1, latch=True)
    goals_pub = rospy.Publisher("/workpieces/robot_goal_poses", PoseArrays, **latch)
    possible_pub = rospy.Publisher("/robot/possible_goals", PossibleGoals, **latch)
    at = np.array([[0.45, 0.1, 0.25]]), np.array([[1.0, 0.0, 0.0, 0.0]])
    away = np.array([[0.2, -0.3, 0.25]]), np.array([[1.0, 0.0, 0.0, 0.0]])
    goals = PoseArrays()
    goals.arrays = [convert.make_pose_array(*away), convert.make_pose_array(*at)]
    goals_pub.publish(goals)
    possible_pub.publish(PossibleGoals(wp_indices=[0]))
    image_pub.publish(Image(width=4, height=3, encoding="rgb8", step=12, data=bytes(36)))
    stop = threading.Event()

    def feedback() -> None:
        msg = PoseStamped()
        msg.header.frame_id = f"{ROBOT}_link_base"
        msg.pose = convert.make_pose(at[0][0], at[1][0])
        while not stop.is_set():
            msg.header.stamp = rospy.Time.now()
            pose_pub.publish(msg)
            time.sleep(0.1)

    threading.Thread(target=feedback, daemon=True).start()
    deadline = time.monotonic() + 20.0
    while twist_pub.get_num_connections() == 0 or pose_pub.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise RuntimeError("kinova_adapter did not connect")
        time.sleep(0.05)
    time.sleep(1.0)
    start = time.monotonic()
    while time.monotonic() - start < 3.5:
        if "possible" not in out and time.monotonic() - start > 1.0:
            possible_pub.publish(PossibleGoals(wp_indices=[0, 1]))
            out["possible"] = time.monotonic()
        twist_pub.publish(Float64MultiArray(data=[0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))
        time.sleep(0.02)
    stop.set()
    return out


def main() -> None:
    scenario, path, kwargs = sys.argv[1], Path(sys.argv[2]), json.loads(sys.argv[3])
    if scenario == "photo":
        result = _photo()
    elif scenario == "kortex":
        result = _kortex(int(kwargs["pid"]))
    else:
        _wait_for_sim_time()
        result = _phases(kwargs.get("linear", [0.05, 0.0, 0.0]), kwargs.get("angular", [0.0, 0.25, 0.15]))
    path.write_text(json.dumps(result))
    rospy.signal_shutdown("done")


if __name__ == "__main__":
    main()
