"""Live calibration collection: drive the arm by joint goals (``JointGoalArm``, shared); hand-eye: pair the EE
pose with the board seen in the camera image taken once the arm is still (``HandEyeCollector``); tracker:
record the EE and the tracker's hand streams for ``hrc_calibration.tracker_holds`` (``TrackerHoldRecorder``),
and the sim's operator holding the hand at the EE (``main_tracker_operator``, node ``tracker_operator``).
ROS-free cores: ``hrc_calibration`` (board pose, solvers, holds) and ``hrc_tool.sim.calibration`` (the sim's
pose sets, the simulated operator).

Topics (all names are constructor arguments, so a real camera and arm work with their own):
- camera image (sensor_msgs/Image) and camera_info (sensor_msgs/CameraInfo): the fixed camera;
- EE pose (geometry_msgs/PoseStamped, T_base_ee in the base frame): the robot's kinematics;
- joint states (sensor_msgs/JointState) and joint goal (std_msgs/Float64MultiArray, rad): the arm;
- the tracker's hand in its own frame (hrc_tool/Skeleton, tf2_msgs/TFMessage, PointStamped or PoseStamped).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import roslib.message
import rospy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

from hrc_calibration.target import TagBoard, board_pose
from hrc_calibration.tracker import TrackerCalibrationError
from hrc_common.geometry import FloatArray, matrix_to_quat, pose_matrix
from hrc_perception.camera_info import camera_from_info
from hrc_perception.detector import TagDetector
from hrc_perception.errors import PerceptionInputError
from hrc_perception.image import image_to_array
from hrc_tool.experiment.tracker_bag import ee_position, hand_samples, stamp_s

STILL_RAD = 1e-4        # the arm counts as arrived when every joint is this close to its goal ...
SETTLE_S = 0.3          # ... and an image exposed this long (stamp time) after that is used


@dataclass
class _Latest:
    image: Image | None = None
    K: FloatArray | None = None
    dist: FloatArray | None = None
    ee: PoseStamped | None = None


class JointGoalArm:
    """The arm driven by joint goals (Float64MultiArray, rad), arrival read from its joint states."""

    def __init__(self, joint_states_topic: str = "joint_states", joint_goal_topic: str = "robot/joint_goal") -> None:
        self.cond = threading.Condition()
        self.q: FloatArray | None = None
        self.q_stamp = 0.0
        self.topics: tuple[str, ...] = (joint_states_topic,)
        self.goal_pub = rospy.Publisher(joint_goal_topic, Float64MultiArray, queue_size=1, latch=True)
        rospy.Subscriber(joint_states_topic, JointState, self._on_joints, queue_size=10)

    def _on_joints(self, msg: JointState) -> None:
        q = np.asarray(msg.position, dtype=float)
        with self.cond:
            self.q, self.q_stamp = q, msg.header.stamp.to_sec()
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

    def goto(self, q_goal: FloatArray, timeout_s: float = 60.0) -> float:
        """Send a joint goal and wait until the joints are there; returns the joint-state stamp (s) of arrival."""
        goal = np.asarray(q_goal, dtype=float)
        self.goal_pub.publish(Float64MultiArray(data=goal.tolist()))

        def arrived() -> bool:
            q = self.q
            return q is not None and q.shape == goal.shape and float(np.max(np.abs(q - goal))) < STILL_RAD
        self._wait(arrived, timeout_s, f"the arm did not reach the joint goal {np.round(goal, 3).tolist()}")
        return self.q_stamp


class HandEyeCollector(JointGoalArm):
    def __init__(self, board: TagBoard, detector: TagDetector, image_topic: str = "camera/color/image_raw",
                 camera_info_topic: str = "camera/color/camera_info", ee_topic: str = "robot/ee_pose_stamped",
                 joint_states_topic: str = "joint_states", joint_goal_topic: str = "robot/joint_goal",
                 target_topic: str = "calibration/target_pose", base_frame: str = "robot_base"):
        super().__init__(joint_states_topic, joint_goal_topic)
        self.board, self.detector, self.base_frame = board, detector, base_frame
        self.latest = _Latest()
        # each sample's T_camera_target, stamped with its image: with the EE pose stream, a bag of it can be
        # solved offline (scripts/calibrate_handeye --bag)
        self.target_pub = rospy.Publisher(target_topic, PoseStamped, queue_size=10)
        rospy.Subscriber(image_topic, Image, self._on_image, queue_size=1, buff_size=2 ** 24)
        rospy.Subscriber(camera_info_topic, CameraInfo, self._on_info, queue_size=1)
        rospy.Subscriber(ee_topic, PoseStamped, self._on_ee, queue_size=10)
        self.topics = (image_topic, camera_info_topic, ee_topic, joint_states_topic)

    def _on_image(self, msg: Image) -> None:
        with self.cond:
            self.latest.image = msg
            self.cond.notify_all()

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            K, dist = camera_from_info(list(msg.K), list(msg.D), msg.distortion_model)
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

    def wait_for_topics(self, timeout_s: float = 60.0) -> None:
        self._wait(lambda: self.latest.image is not None and self.latest.K is not None and self.latest.ee is not None
                   and self.q is not None, timeout_s, "no image, camera_info, EE pose and joint states")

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


class _AnyDecoder:
    """rospy.AnyMsg -> the message of the type its publisher announced (so one topic arg takes any type)."""

    def __init__(self) -> None:
        self.classes: dict[str, Any] = {}

    def __call__(self, raw: rospy.AnyMsg) -> Any:
        kind = raw._connection_header["type"]
        if kind not in self.classes:
            cls = roslib.message.get_message_class(kind)
            if cls is None:
                raise TrackerCalibrationError(f"message type {kind} is not known here (source its workspace)")
            self.classes[kind] = cls
        return self.classes[kind]().deserialize(raw._buff)


class TrackerHoldRecorder(JointGoalArm):
    """Records the EE position (PoseStamped or Pose, robot_base) and the tracker's raw hand (tracker frame;
    any type ``hrc_tool.experiment.tracker_bag.hand_samples`` reads) as two time series for
    ``hrc_calibration.tracker_holds.segment_holds``. Times: header stamps (receipt for a Pose or an unstamped
    hand sample). A hand message that cannot be used (no such joint) is kept as ``error``."""

    def __init__(self, ee_topic: str = "robot/ee_pose_stamped", hand_topic: str = "human/skeleton",
                 hand_joint: str = "right_hand", hand_frame: str = "", min_state: int = 2,
                 joint_states_topic: str = "joint_states", joint_goal_topic: str = "robot/joint_goal",
                 base_frame: str = "robot_base") -> None:
        super().__init__(joint_states_topic, joint_goal_topic)
        self.hand_joint, self.hand_frame, self.min_state, self.base_frame = hand_joint, hand_frame, min_state, base_frame
        self.ee_t: list[float] = []
        self.ee_p: list[tuple[float, float, float]] = []
        self.hand_t: list[float] = []
        self.hand_p: list[tuple[float, float, float]] = []
        self.tracker_frame = ""
        self.error = ""
        self.recording = True
        self._decode = _AnyDecoder()
        rospy.Subscriber(ee_topic, rospy.AnyMsg, self._on_ee, queue_size=200)
        rospy.Subscriber(hand_topic, rospy.AnyMsg, self._on_hand, queue_size=100)
        self.topics = (ee_topic, hand_topic, joint_states_topic)

    def _on_ee(self, raw: rospy.AnyMsg) -> None:
        msg = self._decode(raw)
        frame = getattr(getattr(msg, "header", None), "frame_id", "")
        if frame and frame != self.base_frame:
            rospy.logwarn_throttle(5.0, f"calibrate_tracker: EE pose in {frame!r}, expected {self.base_frame!r}")
            return
        t = stamp_s(msg) or rospy.get_time()
        with self.cond:
            if self.recording:
                self.ee_t.append(t)
                self.ee_p.append(ee_position(msg))
            self.cond.notify_all()

    def _on_hand(self, raw: rospy.AnyMsg) -> None:
        try:
            samples = hand_samples(self._decode(raw), self.hand_joint, self.hand_frame, self.min_state)
        except TrackerCalibrationError as exc:
            with self.cond:
                self.error = str(exc)
                self.cond.notify_all()
            return
        now = rospy.get_time()
        with self.cond:
            if self.recording:
                for st, xyz, frame in samples:
                    self.hand_t.append(st or now)
                    self.hand_p.append(xyz)
                    self.tracker_frame = self.tracker_frame or frame
            self.cond.notify_all()

    def _check(self) -> None:
        if self.error:
            raise TrackerCalibrationError(f"hand stream: {self.error}")

    def wait_for_topics(self, timeout_s: float = 60.0, joints: bool = False) -> None:
        self._wait(lambda: bool(self.error) or (bool(self.ee_t) and bool(self.hand_t) and (not joints or self.q is not None)),
                   timeout_s, "no EE pose and hand samples" + (" and joint states" if joints else ""))
        self._check()

    def wait_until(self, t_s: float, timeout_s: float = 60.0) -> None:
        """Until the EE stream's time reaches ``t_s`` (sim or wall time, whatever the stamps are)."""
        self._wait(lambda: bool(self.error) or (bool(self.ee_t) and self.ee_t[-1] >= t_s), timeout_s,
                   f"the EE pose stream did not reach t = {t_s:.2f} s")
        self._check()

    def series(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        self._check()
        with self.cond:
            return (np.asarray(self.ee_t, dtype=float), np.asarray(self.ee_p, dtype=float).reshape(-1, 3),
                    np.asarray(self.hand_t, dtype=float), np.asarray(self.hand_p, dtype=float).reshape(-1, 3))

    def reset(self) -> None:
        """Forget what was recorded (e.g. the arm standing at its start pose, which is no hold position)."""
        with self.cond:
            self.ee_t.clear()
            self.ee_p.clear()
            self.hand_t.clear()
            self.hand_p.clear()

    def stop(self) -> None:
        """Stop recording (e.g. before the arm goes home, which would be one more still interval)."""
        with self.cond:
            self.recording = False


def main_tracker_operator() -> None:
    """Node ``tracker_operator`` (sim): the operator of the tracker calibration as the simulated tracker sees
    them (``hrc_tool.sim.calibration.TrackerOperator``): publishes ``human/skeleton`` (hrc_tool/Skeleton, tracker
    frame, the right hand only) at ``~rate_hz`` of the EE stream's time, the hand at the EE tool point once the
    EE has been still for ``~approach_s``, else ``~rest_offset_m`` away. ``~tracker_extrinsics``: the
    simulated tracker's true pose (default config/extrinsics/sim_tracker.yaml)."""
    from hrc_tool.human.skeleton import JOINT_NAMES, RIGHT_HAND, TRACKED
    from hrc_tool.msg import Skeleton
    from hrc_tool.ros.human_nodes import load_tracker_extrinsics, skeleton_msg
    from hrc_tool.ros.node_utils import init_node, param
    from hrc_tool.sim.calibration import TrackerOperator

    init_node("tracker_operator")
    default = str(Path(__file__).resolve().parents[3] / "config/extrinsics/sim_tracker.yaml")
    T_base_tracker, frame = load_tracker_extrinsics(param("tracker_extrinsics", default) or default)
    rate = float(param("rate_hz", 30.0, positive=True))
    op = TrackerOperator(T_base_tracker, seed=int(param("seed", 0)), approach_s=float(param("approach_s", 0.3)),
                         rest_offset_m=[float(v) for v in param("rest_offset_m", [0.0, 0.3, 0.1])])
    pub = rospy.Publisher("human/skeleton", Skeleton, queue_size=50)
    nan = np.full((len(JOINT_NAMES), 3), np.nan)
    state = {"next": -1.0}

    def on_ee(msg: PoseStamped) -> None:
        t = msg.header.stamp.to_sec()
        if t < state["next"]:
            return
        state["next"] = (t if state["next"] < 0 else state["next"]) + 1.0 / rate
        xyz = op.step(t, np.array([msg.pose.position.x, msg.pose.position.y, msg.pose.position.z]))
        positions, tracking = nan.copy(), np.zeros(len(JOINT_NAMES), dtype=np.int8)
        if xyz is not None:
            positions[RIGHT_HAND], tracking[RIGHT_HAND] = xyz, TRACKED
        pub.publish(skeleton_msg(t, frame, "operator", positions, tracking))

    rospy.Subscriber("robot/ee_pose_stamped", PoseStamped, on_ee, queue_size=50)
    rospy.spin()
