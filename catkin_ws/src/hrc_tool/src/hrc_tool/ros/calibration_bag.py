"""Calibration input from bags: hand-eye samples from the two transform streams (as ViSP's
``compute_effector_camera`` reads them), and camera images for the intrinsics.

The bag holds the robot's ``T_base_ee`` (geometry_msgs/PoseStamped, e.g. ``/robot/ee_pose_stamped`` at
100 Hz) and the camera's ``T_camera_target`` (PoseStamped, e.g. ``/calibration/target_pose``, published by
``scripts/calibrate_station`` once per pose, or by any target tracker). Each target pose is paired with the EE
pose nearest in stamp (within ``max_dt_s``); pairs for which the EE moved by more than ``still_m`` in the
``still_window_s`` before the target's stamp are dropped (the arm must be still when the image is taken).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import rosbag
from numpy.typing import NDArray

from hrc_calibration.handeye import CalibrationError, SampleSet
from hrc_calibration.intrinsics import IntrinsicsError
from hrc_common.geometry import FloatArray, pose_matrix
from hrc_perception.errors import PerceptionInputError
from hrc_perception.image import image_to_array


def _matrix(msg: object) -> FloatArray:
    p, o = msg.pose.position, msg.pose.orientation  # type: ignore[attr-defined]
    return pose_matrix([p.x, p.y, p.z], [o.x, o.y, o.z, o.w])


def samples_from_bag(path: str | Path, ee_topic: str = "/robot/ee_pose_stamped",
                     target_topic: str = "/calibration/target_pose", max_dt_s: float = 0.02,
                     still_window_s: float = 0.2, still_m: float = 1e-4) -> tuple[SampleSet, int]:
    """(samples, pairs dropped because the arm moved). Raises CalibrationError naming the missing stream."""
    ee_t, ee_T, tg_t, tg_T = [], [], [], []
    frames = {"base": "", "camera": ""}
    try:
        with rosbag.Bag(str(path)) as bag:
            for topic, msg, _ in bag.read_messages(topics=[ee_topic, target_topic]):
                stamp = msg.header.stamp.to_sec()
                if topic == ee_topic:
                    ee_t.append(stamp)
                    ee_T.append(_matrix(msg))
                    frames["base"] = frames["base"] or msg.header.frame_id
                else:
                    tg_t.append(stamp)
                    tg_T.append(_matrix(msg))
                    frames["camera"] = frames["camera"] or msg.header.frame_id
    except (OSError, rosbag.ROSBagException) as exc:
        raise CalibrationError(f"{path}: cannot read the bag ({exc})") from exc
    if not ee_t:
        raise CalibrationError(f"{path}: no messages on {ee_topic} (the EE pose stream); pass --ee-topic")
    if not tg_t:
        raise CalibrationError(f"{path}: no messages on {target_topic}: the target was never seen (or the "
                               "stream has another name: pass --target-topic)")
    order = np.argsort(ee_t)
    times = np.asarray(ee_t)[order]
    poses = [ee_T[i] for i in order]
    robot, camera, moving = [], [], 0
    for t, T in zip(tg_t, tg_T, strict=True):
        k = int(np.argmin(np.abs(times - t)))
        if abs(times[k] - t) > max_dt_s:
            continue
        window = [poses[j] for j in np.where((times >= t - still_window_s) & (times <= t))[0]]
        if any(np.linalg.norm(P[:3, 3] - poses[k][:3, 3]) > still_m for P in window):
            moving += 1
            continue
        robot.append(poses[k])
        camera.append(T)
    if not robot and moving == 0:
        raise CalibrationError(f"{path}: no target pose has an EE pose within {max_dt_s} s of its stamp; "
                               "record both streams in one bag, stamped with one clock")
    samples = SampleSet(robot, list(camera), base_frame=frames["base"] or "robot_base",
                        camera_frame=frames["camera"] or "camera_color_optical_frame", target=f"bag {Path(path).name}")
    return samples, moving


def images_from_bag(path: str | Path, topic: str = "/camera/color/image_raw", every: int = 1
                    ) -> tuple[int, Iterator[tuple[str, NDArray[np.uint8], str]]]:
    """(images that will be read, an iterator of (name, image array, encoding)) over every ``every``-th
    sensor_msgs/Image on ``topic`` of a bag, read one at a time (a bag of camera images does not fit in memory).
    Raises IntrinsicsError if the bag cannot be read or holds no image on ``topic``."""
    if every < 1:
        raise IntrinsicsError(f"--every must be 1 or more, got {every}")
    try:
        with rosbag.Bag(str(path)) as bag:
            count = bag.get_message_count(topic_filters=[topic])
            topics = sorted(bag.get_type_and_topic_info().topics)
    except (OSError, rosbag.ROSBagException) as exc:
        raise IntrinsicsError(f"{path}: cannot read the bag ({exc})") from exc
    if count == 0:
        raise IntrinsicsError(f"{path}: no images on {topic} (the bag has {', '.join(topics) or 'no topics'}); "
                              "pass --image-topic")

    def frames() -> Iterator[tuple[str, NDArray[np.uint8], str]]:
        with rosbag.Bag(str(path)) as bag:
            for k, (_, msg, _) in enumerate(bag.read_messages(topics=[topic])):
                if k % every:
                    continue
                try:
                    image, encoding = image_to_array(msg)
                except PerceptionInputError as exc:
                    raise IntrinsicsError(f"{path}: {topic} message {k}: {exc}") from exc
                yield f"{topic} message {k} (stamp {msg.header.stamp.to_sec():.3f})", image, encoding

    return (count + every - 1) // every, frames()
