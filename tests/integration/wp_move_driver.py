#!/usr/bin/env python3
"""Driver of tests/integration/test_wp_move.py, its own rospy node on sim time.

Usage: wp_move_driver.py SCENARIO OUT.json '{"kwarg": value}'. Records the world camera's image stamps,
perception's /workpieces/poses and /workpieces/robot_goal_poses, robot_sim's ground truth and
/perception/status, sends robot_sim moves of a WP (bad ones first), writes what it saw as JSON.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from pathlib import Path

import rospy
from geometry_msgs.msg import PoseArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import Image
from station_drivers import sleep_sim, wait_for_sim_time
from std_msgs.msg import Float64MultiArray

from hrc_common.geometry import quat_from_rpy
from hrc_tool.msg import MoveWorkpiece, PerceptionStatus, PoseArrays
from hrc_tool.ros import convert


def _poses(m: PoseArray) -> list[list[float]]:
    return [[p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
             p.orientation.w] for p in m.poses]


class Record:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.images: list[float] = []
        self.poses: list[dict] = []
        self.goals: list[dict] = []
        self.truth: list[dict] = []
        self.status: list[dict] = []
        self.errors: list[str] = []
        rospy.Subscriber("camera/color/image_raw", Image, self._image, queue_size=50, buff_size=1 << 26)
        rospy.Subscriber("workpieces/poses", PoseArray, self._wp, queue_size=50)
        rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, self._goals, queue_size=50)
        rospy.Subscriber("sim/workpieces/poses", PoseArray, self._truth, queue_size=1000)
        rospy.Subscriber("perception/status", PerceptionStatus, self._status, queue_size=20)
        rospy.Subscriber("/rosout_agg", Log, self._log, queue_size=100)

    def _image(self, m: Image) -> None:
        with self.lock:
            self.images.append(m.header.stamp.to_sec())

    def _wp(self, m: PoseArray) -> None:
        with self.lock:
            self.poses.append({"stamp": m.header.stamp.to_sec(), "t": rospy.get_time(), "poses": _poses(m)})

    def _goals(self, m: PoseArrays) -> None:
        with self.lock:
            self.goals.append({"stamps": [a.header.stamp.to_sec() for a in m.arrays], "t": rospy.get_time(),
                               "xyz": [[[p.position.x, p.position.y, p.position.z] for p in a.poses] for a in m.arrays]})

    def _truth(self, m: PoseArray) -> None:
        with self.lock:
            self.truth.append({"stamp": m.header.stamp.to_sec(), "poses": _poses(m)})

    def _status(self, m: PerceptionStatus) -> None:
        with self.lock:
            self.status.append({"t": m.header.stamp.to_sec(), "causes": {w.name: w.stale_cause for w in m.workpieces}})

    def _log(self, m: Log) -> None:
        if m.level >= Log.ERROR:
            with self.lock:
                self.errors.append(f"{m.name}: {m.msg}")

    def dump(self) -> dict:
        with self.lock:
            return {"images": self.images, "poses": self.poses, "goals": self.goals, "truth": self.truth,
                    "status": self.status, "errors": self.errors}


def move(pub: rospy.Publisher, name: str, xyz: list[float], yaw_rad: float, duration_s: float, lift_m: float = 0.0) -> None:
    m = MoveWorkpiece(name=name, duration_s=duration_s, lift_m=lift_m)
    m.header.frame_id = "robot_base"
    m.pose = convert.make_pose(xyz, quat_from_rpy(0.0, 0.0, yaw_rad))
    pub.publish(m)


def move_wp(moves: list[dict], settle_s: float = 1.5, park_joints: list[float] | None = None, park_wp: int = -1,
            park_timeout_s: float = 15.0, timeout_s: float = 90.0) -> dict:
    """Wait for perception's first WP poses; send two bad moves, then each of ``moves`` ({wp, dx_m, dy_m,
    dyaw_deg, duration_s, lift_m}) in turn, ``settle_s`` after each came to rest; then optionally park the arm at
    ``park_joints`` until /perception/status says WP ``park_wp`` is stale (at most ``park_timeout_s``) and 0.5 s more."""
    wall0 = time.monotonic()
    rec = Record()
    pub = rospy.Publisher("sim/move_workpiece", MoveWorkpiece, queue_size=10)
    joint_pub = rospy.Publisher("robot/joint_goal", Float64MultiArray, queue_size=1, latch=True)
    deadline = time.monotonic() + timeout_s
    while not rec.poses or not rec.truth or pub.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise RuntimeError(f"no /workpieces/poses ({len(rec.poses)}) or ground truth ({len(rec.truth)}) in time")
        time.sleep(0.05)
    sleep_sim(0.3)
    first = rec.truth[-1]["poses"][0]
    move(pub, "wp9", first[:3], 0.0, 1.0)                                   # unknown WP
    move(pub, "wp1", [math.nan, first[1], first[2]], 0.0, 1.0)              # NaN
    move(pub, "wp1", [first[0], first[1] + 2.0, first[2]], 0.0, 1.0)        # off the table
    sleep_sim(0.2)
    done = []
    for m in moves:
        start = rec.truth[-1]["poses"][m["wp"]]
        yaw0 = 2.0 * math.atan2(start[5], start[6])
        target = [start[0] + m.get("dx_m", 0.0), start[1] + m.get("dy_m", 0.0), start[2]]
        t_cmd = rospy.get_time()
        move(pub, rec_name(m["wp"]), target, yaw0 + math.radians(m.get("dyaw_deg", 0.0)), m["duration_s"],
             m.get("lift_m", 0.0))
        done.append({**m, "t_cmd": t_cmd, "target": target, "yaw0": yaw0})
        while rospy.get_time() < t_cmd + m["duration_s"] + settle_s:
            if time.monotonic() > deadline:
                raise RuntimeError("the move did not finish in time")
            time.sleep(0.01)
    t_park = -1.0
    if park_joints is not None:
        t_park = rospy.get_time()
        joint_pub.publish(Float64MultiArray(data=park_joints))
        name = rec_name(park_wp)
        while rospy.get_time() < t_park + park_timeout_s and not any(st["causes"].get(name) for st in rec.status
                                                                       if st["t"] > t_park):
            time.sleep(0.01)
        sleep_sim(0.5)
    out = rec.dump()
    out.update(moves=done, t_park=t_park, wall_s=time.monotonic() - wall0)
    return out


def rec_name(wp: int) -> str:
    return f"wp{wp + 1}"


SCENARIOS = {"move_wp": move_wp}


def main() -> None:
    scenario, out, kwargs = sys.argv[1], Path(sys.argv[2]), json.loads(sys.argv[3])
    wait_for_sim_time()
    out.write_text(json.dumps(SCENARIOS[scenario](**kwargs)))


if __name__ == "__main__":
    main()
