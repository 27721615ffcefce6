"""Nodes of the kinematic stand-in station (scene statics, scripted human, kinematic robot).
They are replaced by perception, skeleton_playback and robot_sim; session_monitor lives in
session_nodes.py."""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from std_msgs.msg import Float32MultiArray, Float64MultiArray, Int32, Int32MultiArray

from hrc_common.geometry import FloatArray, quat_from_rpy
from hrc_common.scene import Scene, SceneError, load_scene
from hrc_tool.human.scripted import ScriptedHuman
from hrc_tool.msg import PoseArrays, PossibleGoals, RobotStop
from hrc_tool.robot.goal_poses import candidate_arrays, scene_goal_poses
from hrc_tool.ros import convert
from hrc_tool.ros.node_utils import base_frame, init_node, load_params, param, parsed
from hrc_tool.sim.kinematic_arm import KinematicArm, KinematicArmParams


def _scene() -> Scene:
    path = param("scene", "")
    try:
        return load_scene(path)
    except SceneError as exc:
        rospy.logfatal(f"{rospy.get_name()}: {exc}")
        raise SystemExit(2) from exc


def main_scene_publisher() -> None:
    init_node("scene_publisher")
    scene = _scene()
    latch = dict(queue_size=1, latch=True)
    pubs = {
        "wp": rospy.Publisher("workpieces/poses", PoseArray, **latch),
        "goals": rospy.Publisher("workpieces/robot_goal_poses", PoseArrays, **latch),
        "codes": rospy.Publisher("workpieces/constraints", Int32MultiArray, **latch),
    }
    # One owner per topic: human/min_task_time belongs to the human side (skeleton_playback or
    # scripted_human, which know the task-time scale). Only a tool-only setup without one asks for it here.
    if bool(param("publish_min_task_time", False)):
        pubs["tmin"] = rospy.Publisher("human/min_task_time", Float32MultiArray, **latch)
    pubs["wp"].publish(convert.make_pose_array(scene.wp_positions(), scene.wp_quaternions()))
    msg = PoseArrays()
    msg.arrays = [convert.make_pose_array(*candidate_arrays(c)) for c in scene_goal_poses(scene)]
    pubs["goals"].publish(msg)
    pubs["codes"].publish(Int32MultiArray(data=scene.constraints().tolist()))
    if "tmin" in pubs:
        pubs["tmin"].publish(Float32MultiArray(data=scene.min_task_times().tolist()))
    rospy.loginfo(f"scene_publisher: {scene.name}: {scene.n_wp} WPs, constraints {scene.constraints().tolist()}")
    rospy.spin()


def main_scripted_human() -> None:
    init_node("scripted_human")
    scene = _scene()
    order = param("order", list(range(scene.n_wp)))
    human = ScriptedHuman(scene, list(order), np.random.default_rng(param("seed", 0)), task_time_scale=param("task_time_scale", 1.0))
    lock = threading.Lock()
    robot_done: set[int] = set()
    ee: list[FloatArray | None] = [None]
    hand = rospy.Publisher("human/hand_pose", Pose, queue_size=10)
    done_pub = rospy.Publisher("human/task_done", Int32, queue_size=10)
    # The human side owns T_min (scaled like the task times it draws).
    tmin_pub = rospy.Publisher("human/min_task_time", Float32MultiArray, queue_size=1, latch=True)
    tmin_pub.publish(Float32MultiArray(data=(scene.min_task_times() * float(human.task_time_scale)).tolist()))
    rospy.Subscriber("robot/goal_done", Int32, lambda m: robot_done.add(int(m.data)))
    rospy.Subscriber("robot/ee_pose", Pose, lambda m: ee.__setitem__(0, np.array([m.position.x, m.position.y, m.position.z])))
    rate = rospy.Rate(param("rate_hz", 30.0, positive=True))
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    while not rospy.is_shutdown():
        with lock:
            events = human.step(rospy.get_time(), set(robot_done), ee[0])
        for kind, wp in events:
            rospy.loginfo(f"scripted_human: {kind} {'' if wp < 0 else scene.workpieces[wp].name}")
            if kind == "done":
                done_pub.publish(Int32(data=wp))
        hand.publish(convert.make_pose(human.position, identity))
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


def main_kinematic_robot() -> None:
    init_node("kinematic_robot")
    params = load_params(KinematicArmParams)
    start = np.array(param("start_xyz", [0.25, 0.0, 0.35]), dtype=float)
    arm = KinematicArm(params, start, quat_from_rpy(np.pi, 0.0, 0.0))
    lock = threading.Lock()
    state: dict[str, Any] = {"stop": True, "possible": (), "goal_poses": None, "reported": set()}

    def on_twist(msg: Float64MultiArray) -> None:
        twist = parsed("robot/twist", convert.twist_from_float_array, msg, then="holding still")
        if twist is None:
            return
        with lock:
            arm.set_command(rospy.get_time(), twist)

    def on_goal_poses(msg: PoseArrays) -> None:
        poses = parsed("robot goal poses", convert.pose_arrays_to_list, msg)
        if poses is None:
            return
        with lock:
            state["goal_poses"] = poses

    rospy.Subscriber("robot/twist", Float64MultiArray, on_twist, queue_size=10, tcp_nodelay=True)
    rospy.Subscriber("robot/stop", RobotStop, lambda m: state.__setitem__("stop", bool(m.stop)), queue_size=10)
    rospy.Subscriber("robot/possible_goals", PossibleGoals, lambda m: state.__setitem__("possible", tuple(m.wp_indices)))
    rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, on_goal_poses, queue_size=1)
    ee_pub = rospy.Publisher("robot/ee_pose", Pose, queue_size=10)
    ee_stamped = rospy.Publisher("robot/ee_pose_stamped", PoseStamped, queue_size=10)
    done_pub = rospy.Publisher("robot/goal_done", Int32, queue_size=10)
    rate_hz = param("rate_hz", 100.0, positive=True)
    rate = rospy.Rate(rate_hz)
    while not rospy.is_shutdown():
        now = rospy.get_time()
        with lock:
            arm.step(now, 1.0 / rate_hz, state["stop"])
            done = -1
            if state["goal_poses"] is not None:
                possible = tuple(j for j in state["possible"] if j not in state["reported"] and j < len(state["goal_poses"]))
                done = arm.check_goal(now, possible, state["goal_poses"])
            if done >= 0:
                state["reported"].add(done)
            pose = convert.make_pose(arm.xyz, arm.quat)
        ee_pub.publish(pose)
        out = PoseStamped(pose=pose)
        out.header.stamp = rospy.Time.from_sec(now)
        out.header.frame_id = base_frame()
        ee_stamped.publish(out)
        if done >= 0:
            rospy.loginfo(f"kinematic_robot: photo of WP {done} taken")
            done_pub.publish(Int32(data=done))
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
