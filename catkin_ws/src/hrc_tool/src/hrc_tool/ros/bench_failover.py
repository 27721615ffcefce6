"""The ROS side of ``scripts/bench_multihost --failover``: the tracker host dropping out, against the safety node
(safety.launch, real time). Run inside a namespace host as ``python -m hrc_tool.ros.bench_failover``:

* ``tracker``: a tracker, human/skeleton at 30 Hz stamped with this host's clock, the right hand 1.5 m above
  the arm's EE at home (far outside every protective distance, so the twist passes while it is seen);
* ``robot OUT.json CFG``: the controller and the arm (robot/twist, joint_states at 100 Hz), one WP; waits for
  the twist to pass, then for each outage of CFG's ``outages`` (s), ``repeats`` times, runs ``down_cmd``, waits
  the outage, runs ``up_cmd`` (the cable pulled or the path cut, and mended) and measures, by the safety node's
  stamps: the break to the first status with every WP blocked (the zero), the last skeleton before it to that
  zero, the non-zero safe twists while held, and the mend to the first skeleton and to the twist passing again.

Wall-clock ROS time (s). OUT.json: ``{"rows": [...]}`` or ``{"error": ...}``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import rospy
from geometry_msgs.msg import PoseArray, TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hrc_common.geometry import FloatArray
from hrc_common.scene import load_scene
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS
from hrc_tool.msg import SafetyStatus, Skeleton
from hrc_tool.robot import jaco2
from hrc_tool.ros import convert
from hrc_tool.ros.human_nodes import skeleton_msg
from hrc_tool.ros.process_node import init_process_node
from hrc_tool.safety.ssm import arm_segments

SCENE = Path(__file__).resolve().parents[3] / "config/scenes/table1.yaml"   # the home pose of the arm
TRACKER_HZ = 30.0
ARM_HZ = 100.0
TWIST = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]


def home_joints() -> FloatArray:
    return load_scene(SCENE).robot_home_joints_rad


def far_skeleton() -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Positions (15, 3) in robot_base and tracking states: the right hand and elbow 1.5-1.7 m above the EE."""
    ee = arm_segments(home_joints())[-1, 1]
    positions, tracking = np.zeros((N_JOINTS, 3)), np.zeros(N_JOINTS, dtype=np.int64)
    for joint, offset in (("right_hand", [0.0, 0.0, 1.5]), ("right_elbow", [0.0, 0.2, 1.7])):
        positions[JOINT_INDEX[joint]], tracking[JOINT_INDEX[joint]] = ee + offset, 2
    return positions, tracking


def tracker() -> None:
    init_process_node("bench_tracker")
    pub = rospy.Publisher("human/skeleton", Skeleton, queue_size=10, tcp_nodelay=True)
    positions, tracking = far_skeleton()
    while not rospy.is_shutdown():
        pub.publish(skeleton_msg(rospy.get_time(), "robot_base", "1", positions, tracking))
        time.sleep(1.0 / TRACKER_HZ)


def _nonzero(m: TwistStamped) -> bool:
    lin, ang = m.twist.linear, m.twist.angular
    return any((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z))


def robot(cfg: dict[str, Any]) -> dict[str, Any]:
    init_process_node("bench_robot")
    lock = threading.Lock()
    status: list[tuple[float, str, int]] = []
    skeletons: list[float] = []
    safe: list[tuple[float, bool]] = []

    def on_status(m: SafetyStatus) -> None:
        with lock:
            status.append((m.header.stamp.to_sec(), m.reason, len(m.blocked_wps)))

    def on_safe(m: TwistStamped) -> None:
        with lock:
            safe.append((m.header.stamp.to_sec(), _nonzero(m)))

    def on_skeleton(_: Skeleton) -> None:
        with lock:
            skeletons.append(rospy.get_time())

    rospy.Subscriber("safety/status", SafetyStatus, on_status, queue_size=200)
    rospy.Subscriber("human/skeleton", Skeleton, on_skeleton, queue_size=200)
    # The safe twist and the status by the safety node's stamps (its clock at the step): their order is exact.
    rospy.Subscriber("robot/safe_twist_stamped", TwistStamped, on_safe, queue_size=200)
    pub_twist = rospy.Publisher("robot/twist", Float64MultiArray, queue_size=100)
    pub_joints = rospy.Publisher("joint_states", JointState, queue_size=100)
    pub_wp = rospy.Publisher("workpieces/poses", PoseArray, queue_size=1, latch=True)
    pub_wp.publish(convert.make_pose_array(np.array([[0.5, 0.0, 0.02]]), np.array([[0.0, 0.0, 0.0, 1.0]])))
    q = list(map(float, home_joints()))

    def arm() -> None:
        while not rospy.is_shutdown():
            pub_twist.publish(Float64MultiArray(data=TWIST))
            pub_joints.publish(JointState(name=list(jaco2.JACO2.joint_names), position=q))
            time.sleep(1.0 / ARM_HZ)

    threading.Thread(target=arm, daemon=True).start()

    def first_free(after: float, timeout_s: float) -> float | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with lock:
                hit = next((t for t, r, _ in status if t > after and r == "free"), None)
            if hit is not None:
                return hit
            time.sleep(0.05)
        return None

    if first_free(0.0, 60.0) is None:
        return {"error": "the twist never passed before the first outage (is safety.launch up?)"}
    time.sleep(2.0)
    rows = []
    for outage in cfg["outages"]:
        for _ in range(int(cfg["repeats"])):
            t_break = rospy.get_time()
            subprocess.run(cfg["down_cmd"], check=True)
            time.sleep(float(outage))
            t_mend = rospy.get_time()
            subprocess.run(cfg["up_cmd"], check=True)
            t_free = first_free(t_mend, 120.0)
            time.sleep(1.0)
            with lock:
                last = max((t for t in skeletons if t <= t_break), default=math.nan)
                hold = next((t for t, r, n in status if t > t_break and n == 1 and r != "free"), math.nan)
                seen = next((t for t in skeletons if t > t_mend), math.nan)
                moved = sum(1 for t, nonzero in safe if hold < t < (t_free or math.inf) and nonzero)
            rows.append({"outage_s": outage, "hold_s": hold - t_break, "hold_after_last_s": hold - last,
                         "moved_while_held": moved, "seen_s": seen - t_mend,
                         "free_s": (t_free - t_mend) if t_free is not None else math.nan})
            time.sleep(1.0)
    return {"rows": rows}


def main(argv: list[str]) -> int:
    if argv[:1] == ["tracker"]:
        tracker()
        return 0
    if argv[:1] == ["robot"] and len(argv) == 3:
        Path(argv[1]).write_text(json.dumps(robot(json.loads(argv[2]))))
        os._exit(0)   # rospy's threads
    print("usage: python -m hrc_tool.ros.bench_failover tracker | robot OUT.json CFG_JSON", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
