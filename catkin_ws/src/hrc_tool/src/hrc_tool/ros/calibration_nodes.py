"""Live hand-eye sample collection: drive the arm by joint goals, pair the EE pose with the board seen in the
camera image taken once the arm is still. ROS-free cores: ``hrc_calibration`` (board pose, solver) and
``hrc_tool.sim.calibration`` (the sim's pose set).

Topics (all names are constructor arguments, so a real camera and arm work with their own):
- camera image (sensor_msgs/Image) and camera_info (sensor_msgs/CameraInfo): the fixed camera;
- EE pose (geometry_msgs/PoseStamped, T_base_ee in the base frame): the robot's kinematics;
- joint states (sensor_msgs/JointState) and joint goal (std_msgs/Float64MultiArray, rad): the arm.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hrc_calibration.target import TagBoard, board_pose
from hrc_common.geometry import FloatArray, matrix_to_quat, pose_matrix
from hrc_perception.detector import TagDetector, check_camera
from hrc_perception.errors import PerceptionInputError
from hrc_perception.image import image_to_array

STILL_RAD = 1e-4        # the arm counts as arrived when every joint is this close to its goal ...
SETTLE_S = 0.3          # ... and an image exposed this long (stamp time) after that is used


@dataclass
class _Latest:
    image: Image | None = None
    K: FloatArray | None = None
    dist: FloatArray | None = None
    ee: PoseStamped | None = None
    q: FloatArray | None = None
    q_stamp: float = 0.0


class HandEyeCollector:
    def __init__(self, board: TagBoard, detector: TagDetector, image_topic: str = "camera/color/image_raw",
                 camera_info_topic: str = "camera/color/camera_info", ee_topic: str = "robot/ee_pose_stamped",
                 joint_states_topic: str = "joint_states", joint_goal_topic: str = "robot/joint_goal",
                 target_topic: str = "calibration/target_pose", base_frame: str = "robot_base"):
        self.board, self.detector, self.base_frame = board, detector, base_frame
        self.cond = threading.Condition()
        self.latest = _Latest()
        self.goal_pub = rospy.Publisher(joint_goal_topic, Float64MultiArray, queue_size=1, latch=True)
        # each sample's T_camera_target, stamped with its image: with the EE pose stream, a bag of it can be
        # solved offline (scripts/calibrate_handeye --bag)
        self.target_pub = rospy.Publisher(target_topic, PoseStamped, queue_size=10)
        rospy.Subscriber(image_topic, Image, self._on_image, queue_size=1, buff_size=2 ** 24)
        rospy.Subscriber(camera_info_topic, CameraInfo, self._on_info, queue_size=1)
        rospy.Subscriber(ee_topic, PoseStamped, self._on_ee, queue_size=10)
        rospy.Subscriber(joint_states_topic, JointState, self._on_joints, queue_size=10)
        self.topics = (image_topic, camera_info_topic, ee_topic, joint_states_topic)

    def _on_image(self, msg: Image) -> None:
        with self.cond:
            self.latest.image = msg
            self.cond.notify_all()

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            K, dist = check_camera(list(msg.K), list(msg.D))
        except PerceptionInputError as exc:
            rospy.logwarn_throttle(5.0, f"calibration: ignoring camera_info: {exc}")
            return
        with self.cond:
            self.latest.K, self.latest.dist = K, dist

    def _on_ee(self, msg: PoseStamped) -> None:
        if msg.header.frame_id and msg.header.frame_id != self.base_frame:
            rospy.logwarn_throttle(5.0, f"calibration: EE pose in {msg.header.frame_id!r}, expected {self.base_frame!r}")
            return
        with self.cond:
            self.latest.ee = msg

    def _on_joints(self, msg: JointState) -> None:
        q = np.asarray(msg.position, dtype=float)
        with self.cond:
            self.latest.q, self.latest.q_stamp = q, msg.header.stamp.to_sec()
            self.cond.notify_all()

    def _wait(self, ready: Callable[[], bool], timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while not ready():
                if rospy.is_shutdown():
                    raise RuntimeError("calibration: ROS shut down")
                left = deadline - time.monotonic()
                if left <= 0.0:
                    raise TimeoutError(f"calibration: {what} within {timeout_s:.0f} s wall (topics {self.topics})")
                self.cond.wait(min(left, 0.2))

    def wait_for_topics(self, timeout_s: float = 60.0) -> None:
        self._wait(lambda: self.latest.image is not None and self.latest.K is not None and self.latest.ee is not None
                   and self.latest.q is not None, timeout_s, "no image, camera_info, EE pose and joint states")

    def goto(self, q_goal: FloatArray, timeout_s: float = 60.0) -> float:
        """Send a joint goal and wait until the joints are there; returns the joint-state stamp (s) of arrival."""
        goal = np.asarray(q_goal, dtype=float)
        self.goal_pub.publish(Float64MultiArray(data=goal.tolist()))

        def arrived() -> bool:
            q = self.latest.q
            return q is not None and q.shape == goal.shape and float(np.max(np.abs(q - goal))) < STILL_RAD
        self._wait(arrived, timeout_s, f"the arm did not reach the joint goal {np.round(goal, 3).tolist()}")
        return self.latest.q_stamp

    def sample(self, after_s: float, timeout_s: float = 30.0) -> tuple[FloatArray, FloatArray | None]:
        """(T_base_ee, T_camera_board or None) from the first image stamped ``SETTLE_S`` after ``after_s``."""
        def fresh() -> bool:
            img = self.latest.image
            return img is not None and img.header.stamp.to_sec() >= after_s + SETTLE_S
        self._wait(fresh, timeout_s, "no camera image after the arm stopped")
        with self.cond:
            img, K, dist, ee = self.latest.image, self.latest.K, self.latest.dist, self.latest.ee
        assert img is not None and K is not None and ee is not None
        p, o = ee.pose.position, ee.pose.orientation
        T_base_ee = pose_matrix([p.x, p.y, p.z], [o.x, o.y, o.z, o.w])
        image, encoding = image_to_array(img)
        self.detector.reset_tracking()
        dets = self.detector.detect(image, K, dist, encoding=encoding)
        seen = board_pose(self.board, {d.id: d.corners_px for d in dets}, K, dist)
        if seen is None:
            return T_base_ee, None
        out = PoseStamped()
        out.header.stamp, out.header.frame_id = img.header.stamp, img.header.frame_id
        out.pose.position.x, out.pose.position.y, out.pose.position.z = (float(v) for v in seen.T_camera_board[:3, 3])
        q = matrix_to_quat(seen.T_camera_board[:3, :3])
        out.pose.orientation.x, out.pose.orientation.y, out.pose.orientation.z, out.pose.orientation.w = (float(v) for v in q)
        self.target_pub.publish(out)
        return T_base_ee, seen.T_camera_board
