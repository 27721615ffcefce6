#!/usr/bin/env python3
"""Test driver for the perception node's restart: plays rendered frames as a camera, or only listens.

Usage: perception_restart_driver.py SCENARIO OUT.json FRAMES.npz
  publish  CameraInfo + the full Table 1 frame at 5 Hz until /workpieces/poses (and the goal poses)
           arrive, then 1 s more; records them.
  listen   publishes no image at all for LISTEN_S: records the latched /workpieces/poses and
           /workpieces/robot_goal_poses (first message, receipt time) and /perception/status.
"""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path

import numpy as np
import rospy
from geometry_msgs.msg import PoseArray
from perception_driver import RATE_HZ, camera_info, image, status_dict
from sensor_msgs.msg import CameraInfo, Image

from hrc_tool.msg import PerceptionStatus, PoseArrays

LISTEN_S = 4.0


def pose_list(m: PoseArray) -> list[list[float]]:
    return [[p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
            for p in m.poses]


def main() -> None:
    scenario, out_path, frames_path = sys.argv[1], Path(sys.argv[2]), sys.argv[3]
    rospy.init_node("perception_restart_driver")
    lock = threading.Lock()
    rec: dict[str, list] = {"poses": [], "goals": [], "status": []}
    t0 = rospy.get_time()

    def on(key, fn):
        def cb(msg):
            with lock:
                rec[key].append([rospy.get_time() - t0, fn(msg)])
        return cb

    rospy.Subscriber("workpieces/poses", PoseArray, on("poses", pose_list))
    rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, on("goals", lambda m: [pose_list(a) for a in m.arrays]))
    rospy.Subscriber("perception/status", PerceptionStatus, on("status", status_dict))
    images = 0
    if scenario == "publish":
        frames = np.load(frames_path)
        full, K = frames["full"], frames["K"]
        info, img = camera_info(K, full.shape[1], full.shape[0]), image(full)
        pub_img = rospy.Publisher("camera/color/image_raw", Image, queue_size=1)
        pub_info = rospy.Publisher("camera/color/camera_info", CameraInfo, queue_size=1)
        deadline = rospy.get_time() + 30.0
        while (pub_img.get_num_connections() == 0 or pub_info.get_num_connections() == 0) and rospy.get_time() < deadline:
            rospy.sleep(0.1)
        rate, done_at = rospy.Rate(RATE_HZ), None
        deadline = rospy.get_time() + 60.0
        while not rospy.is_shutdown() and rospy.get_time() < deadline:
            pub_info.publish(info)
            rospy.sleep(0.02)
            pub_img.publish(img)
            images += 1
            with lock:
                have = bool(rec["poses"]) and bool(rec["goals"])
            if have and done_at is None:
                done_at = rospy.get_time() + 1.0
            if done_at is not None and rospy.get_time() > done_at:
                break
            rate.sleep()
    elif scenario == "listen":
        rospy.sleep(LISTEN_S)
    else:
        raise SystemExit(f"unknown scenario {scenario!r}")
    with lock:
        out_path.write_text(json.dumps({**rec, "images_sent": images}))


if __name__ == "__main__":
    main()
