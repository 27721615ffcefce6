#!/usr/bin/env python3
"""Test driver for the perception node: plays rendered frames as a camera, records the outputs.

Usage: perception_driver.py FRAMES.npz OUT.json
FRAMES.npz holds ``full`` (H, W, 3) rgb8, ``masked`` (the same frame with the last WP's tag painted
over), ``duplicate`` (the first WP's tag pasted a second time elsewhere) and ``K`` (3, 3). Phases
(marks in the JSON, ROS time):
  no_info  images without any CameraInfo               -> refused quietly (said in the status), nothing published
  masked   valid info, last WP's tag hidden            -> nothing published (a WP never seen)
  valid    full frames                                  -> poses published
  garbage, encoding, zero_focal, fisheye, size, empty, old -> bad inputs, each logged; poses kept
  duplicate one tag id twice in the frame                -> said in the status and rosout; that WP not updated
  recovered full frames again, as bgr8 and then mono8
"""

from __future__ import annotations

import json
import sys
import threading
from pathlib import Path

import numpy as np
import rospy
from geometry_msgs.msg import PoseArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Int32MultiArray
from tf2_msgs.msg import TFMessage

from hrc_perception.image import array_to_image_fields
from hrc_tool.msg import PerceptionStatus, PoseArrays, TagDetectionArray

RATE_HZ = 5.0
MASKED_S = 4.0   # the "masked" phase: the 2 s nominal fallback of the fast-mode run plus four 2 Hz status periods


def camera_info(K: np.ndarray, width: int, height: int) -> CameraInfo:
    msg = CameraInfo()
    msg.header.frame_id = "camera_color_optical_frame"
    msg.width, msg.height = width, height
    msg.distortion_model = "plumb_bob"
    msg.D = [0.0] * 5
    msg.K = [float(v) for v in K.ravel()]
    msg.P = [float(K[0, 0]), 0.0, float(K[0, 2]), 0.0, 0.0, float(K[1, 1]), float(K[1, 2]), 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def image(array: np.ndarray, encoding: str = "rgb8") -> Image:
    msg = Image(**array_to_image_fields(array, encoding))
    msg.header.frame_id = "camera_color_optical_frame"
    return msg


def status_dict(msg: PerceptionStatus) -> dict:
    """The status message as plain data (None where the message says never seen / no error)."""
    return {
        "duplicate_tag_ids": list(msg.duplicate_tag_ids), "published": msg.published, "frames": msg.frames, "bad_frames": msg.bad_frames, "last_error": msg.last_error,
        "last_frame_age_s": msg.last_frame_age_s if msg.last_frame_age_s >= 0 else None,
        "workpieces": [
            {"name": w.name, "tag_id": w.tag_id, "seen": w.seen, "stale": w.stale,
             "age_s": w.age_s if w.seen else None, "n_samples": w.n_samples, "method": w.method,
             "restored": w.restored, "stale_cause": w.stale_cause,
             "position_m": [w.position.x, w.position.y, w.position.z] if w.seen else None}
            for w in msg.workpieces
        ],
    }


def main() -> None:
    frames = np.load(sys.argv[1])
    out_path = Path(sys.argv[2])
    full, masked, duplicate, K = frames["full"], frames["masked"], frames["duplicate"], frames["K"]
    h, w = full.shape[:2]
    rospy.init_node("perception_driver")
    lock = threading.Lock()
    rec: dict[str, list] = {"poses": [], "goals": [], "constraints": [], "status": [], "errors": [], "warnings": [],
                            "tf_static": [], "tags": []}

    def on(key, fn):
        def cb(msg):
            with lock:
                rec[key].append([rospy.get_time(), fn(msg)])
        return cb

    rospy.Subscriber("workpieces/poses", PoseArray, on("poses", lambda m: [
        [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
        for p in m.poses] + [m.header.frame_id]))
    rospy.Subscriber("workpieces/robot_goal_poses", PoseArrays, on("goals", lambda m: [
        [[p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
         for p in a.poses] for a in m.arrays]))
    rospy.Subscriber("workpieces/constraints", Int32MultiArray, on("constraints", lambda m: list(m.data)))
    rospy.Subscriber("perception/status", PerceptionStatus, on("status", status_dict))
    rospy.Subscriber("perception/tag_detections", TagDetectionArray, on("tags", lambda m: [
        {"frame": m.header.frame_id, "id": list(d.id), "size": list(d.size), "pose_frame": d.pose.header.frame_id,
         "xyz": [d.pose.pose.pose.position.x, d.pose.pose.pose.position.y, d.pose.pose.pose.position.z],
         "cov_diag": [d.pose.pose.covariance[7 * i] for i in range(6)]} for d in m.detections]))
    rospy.Subscriber("/tf_static", TFMessage, on("tf_static", lambda m: [
        [t.header.frame_id, t.child_frame_id, t.transform.translation.x, t.transform.translation.y,
         t.transform.translation.z, t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
         t.transform.rotation.w] for t in m.transforms]))

    def on_log(msg: Log) -> None:
        if msg.level >= Log.WARN:
            with lock:
                rec["errors" if msg.level >= Log.ERROR else "warnings"].append([rospy.get_time(), msg.name, msg.msg])

    rospy.Subscriber("/rosout_agg", Log, on_log)
    pub_img = rospy.Publisher("camera/color/image_raw", Image, queue_size=1)
    pub_info = rospy.Publisher("camera/color/camera_info", CameraInfo, queue_size=1)
    # Wait for the node to subscribe.
    deadline = rospy.get_time() + 30.0
    while (pub_img.get_num_connections() == 0 or pub_info.get_num_connections() == 0) and rospy.get_time() < deadline:
        rospy.sleep(0.1)
    good_info = camera_info(K, w, h)
    zero_info = camera_info(np.zeros((3, 3)), w, h)
    fisheye_info = camera_info(K, w, h)
    fisheye_info.distortion_model, fisheye_info.D = "equidistant", [0.1, 0.01, 0.0, 0.0]
    marks: dict[str, float] = {}

    def phase(name: str, duration_s: float, img: Image | None, info: CameraInfo | None, age_s: float = 0.0) -> None:
        marks[name] = rospy.get_time()
        end = marks[name] + duration_s
        rate = rospy.Rate(RATE_HZ)
        while not rospy.is_shutdown() and rospy.get_time() < end:
            if info is not None:
                pub_info.publish(info)
                rospy.sleep(0.02)
            if img is not None:
                if age_s > 0.0:
                    img.header.stamp = rospy.Time.now() - rospy.Duration.from_sec(age_s)
                pub_img.publish(img)
            rate.sleep()
        marks[name + "_end"] = rospy.get_time()

    garbage = image(full)
    garbage.data = b"\x01\x02\x03" * 100
    wrong_encoding = image(full)
    wrong_encoding.encoding = "32FC1"
    small = image(np.ascontiguousarray(full[: h // 2, : w // 2]))
    empty = Image(height=0, width=0, encoding="rgb8", step=0, data=b"")
    phase("no_info", 1.5, image(full), None)
    phase("masked", MASKED_S, image(masked), good_info)
    phase("valid", 4.0, image(full), good_info)
    phase("garbage", 1.5, garbage, good_info)
    phase("encoding", 1.5, wrong_encoding, good_info)
    phase("size", 1.5, small, good_info)
    phase("empty", 1.5, empty, good_info)
    phase("zero_focal", 0.75, image(full), zero_info)
    phase("fisheye", 0.75, image(full), fisheye_info)   # with zero_focal: the 1.5 s the phase had before
    phase("old", 1.5, image(full), good_info, age_s=5.0)
    phase("duplicate", 2.5, image(duplicate), good_info)
    # Fast mode tracks only the WPs whose tags it holds; the duplicated WP's tag comes back at the next full
    # search, up to full_search_every (10) frames = 2 s at 5 Hz into the phase.
    phase("recovered", 3.0, image(np.ascontiguousarray(full[..., ::-1]), "bgr8"), good_info)
    phase("mono", 1.5, image(np.ascontiguousarray(full.mean(axis=2).round().astype(np.uint8)), "mono8"), good_info)
    rospy.sleep(0.5)
    with lock:
        out_path.write_text(json.dumps({**rec, "marks": marks}))


if __name__ == "__main__":
    main()
