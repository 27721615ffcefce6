"""Nodes for recording sessions: camera_throttle (a small, slow copy of the world camera for bags) and
param_snapshot (the tool's parameters, latched into the bag, so that an offline replay uses the same)."""

from __future__ import annotations

import numpy as np
import rospy
import yaml
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import String

from hrc_perception.image import array_to_image_fields, image_to_array, shrink
from hrc_tool.ros.node_utils import init_node, param, report


class CameraThrottleNode:
    """camera/color/image_raw + camera_info -> camera/small/image_raw + camera_info: one image every
    ``~period_s`` of (sim) time, scaled by ``~scale`` (area interpolation; K scaled to match), so that a
    recorded bag shows what the camera saw at a few hundred kB per minute instead of ~1 GB."""

    def __init__(self) -> None:
        self.period_s = float(param("period_s", 2.0, positive=True))
        self.scale = float(param("scale", 0.25, positive=True))
        if self.scale > 1.0:
            rospy.logwarn(f"{rospy.get_name()}: ~scale {self.scale} > 1: using 1 (this node only shrinks)")
            self.scale = 1.0
        self.last_s = -np.inf
        self.info: CameraInfo | None = None
        self.pub_img = rospy.Publisher("camera/small/image_raw", Image, queue_size=2)
        self.pub_info = rospy.Publisher("camera/small/camera_info", CameraInfo, queue_size=2)
        rospy.Subscriber("camera/color/camera_info", CameraInfo, self.on_info, queue_size=1)
        rospy.Subscriber("camera/color/image_raw", Image, self.on_image, queue_size=1, buff_size=1 << 25)
        rospy.loginfo(f"{rospy.get_name()}: one image per {self.period_s:g} s, scaled by {self.scale:g}")

    def on_info(self, msg: CameraInfo) -> None:
        self.info = msg

    def on_image(self, msg: Image) -> None:
        now = msg.header.stamp.to_sec() or rospy.get_time()
        if now - self.last_s < self.period_s - 1e-6:
            return
        try:
            image, encoding = image_to_array(msg)
        except ValueError as exc:
            report(f"ignoring camera/color/image_raw: {exc}")
            return
        self.last_s = now
        K = np.array(self.info.K, dtype=float).reshape(3, 3) if self.info is not None else np.eye(3)
        P = np.array(self.info.P, dtype=float).reshape(3, 4) if self.info is not None else None
        small, K_small, P_small = shrink(image, K, P, self.scale)
        out = Image(**array_to_image_fields(small, encoding))
        out.header = msg.header
        self.pub_img.publish(out)
        if self.info is not None and P_small is not None:
            info = CameraInfo()
            info.header = msg.header
            info.height, info.width = small.shape[:2]
            info.K = K_small.ravel().tolist()
            info.P = P_small.ravel().tolist()
            info.D, info.distortion_model, info.R = self.info.D, self.info.distortion_model, self.info.R
            self.pub_info.publish(info)


def main_camera_throttle() -> None:
    init_node("camera_throttle")
    CameraThrottleNode()
    rospy.spin()


TOOL_BLOCKS = ("probability_threshold", "human_goal_prediction", "robot_goal", "robot_stop", "robot_twist", "baseline")
SESSION_PARAMS = ("robot_sim/scene", "robot_sim/randomise_seed", "skeleton_playback/seed", "skeleton_playback/difficulty",
                  "robot_sim/real_time_factor", "run_id")


def main_param_snapshot() -> None:
    """Publish the tool's parameter blocks (``~namespace``, default the root) and a few session
    parameters as YAML on the latched ``session/params`` (std_msgs/String), once."""
    init_node("param_snapshot")
    ns = str(param("namespace", "/")).rstrip("/") + "/"
    doc: dict[str, object] = {"tool": {}, "session": {}}
    for key in TOOL_BLOCKS:
        if rospy.has_param(ns + key):
            value = rospy.get_param(ns + key)
            if isinstance(value, dict):   # runtime state the nodes keep there (restart markers, saved timers)
                value = {k: v for k, v in value.items() if k not in ("instance", "state", "restart_state")}
            doc["tool"][key] = value   # type: ignore[index]
    for key in SESSION_PARAMS:
        if rospy.has_param("/" + key):
            doc["session"][key] = rospy.get_param("/" + key)   # type: ignore[index]
    pub = rospy.Publisher("session/params", String, queue_size=1, latch=True)
    pub.publish(String(data=yaml.safe_dump(doc, sort_keys=False)))
    rospy.loginfo(f"{rospy.get_name()}: published the tool's parameters ({', '.join(doc['tool'])}) on session/params")   # type: ignore[arg-type]
    rospy.spin()
