"""The two time series of the tracker calibration (EE in robot_base, raw tracked hand in the tracker frame)
from a ROS 1 bag, read without ROS (``bag_io``, rosbags), and from single messages (shared with a live reader).

EE stream: geometry_msgs/PoseStamped (``/robot/ee_pose_stamped``, robot_base) or geometry_msgs/Pose
(``/robot/ee_pose``, timed on receipt). Hand stream, in the tracker's own frame (before ``T_base_tracker``):
- hrc_tool/Skeleton (``/human/skeleton``, what skeleton_playback publishes in the tracker frame): the joint
  ``hand_joint``; a joint whose tracking_state is below ``min_state`` (default 2 = tracked; 1 = inferred) or
  whose position is NaN counts as not tracked;
- tf2_msgs/TFMessage (``/tf``, what openni_tracker / a Kinect skeleton tracker broadcasts: one transform per
  joint, ``<joint>_<user>`` child of the depth frame): the transform whose child frame is ``hand_frame``
  (no message while not tracked);
- geometry_msgs/PointStamped or PoseStamped (any tracker wrapper giving the hand point).
Times: the header stamps when every message of both streams has one (non-zero), else the bag's receive times.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hrc_calibration.tracker import TrackerCalibrationError
from hrc_common.geometry import FloatArray
from hrc_tool.experiment.bag_io import BagError, read_topics, stamp_sec

NAN3 = (float("nan"),) * 3


@dataclass
class TrackerSeries:
    ee_times_s: FloatArray
    ee_base_m: FloatArray            # (n, 3)
    hand_times_s: FloatArray
    hand_tracker_m: FloatArray       # (m, 3), NaN = not tracked
    time_source: str                 # "stamp" | "receipt"
    tracker_frame: str = ""          # the hand stream's frame_id, if it carries one
    base_frame: str = ""
    notes: list[str] = field(default_factory=list)


def stamp_s(msg: Any) -> float:
    """The header stamp (s) of a rosbags or a rospy message; 0.0 if it has none."""
    header = getattr(msg, "header", None)
    if header is None:
        return 0.0
    st = header.stamp
    return float(st.to_sec()) if hasattr(st, "to_sec") else stamp_sec(st)


def ee_position(msg: Any) -> tuple[float, float, float]:
    """EE position from a PoseStamped or a Pose."""
    p = msg.pose.position if hasattr(msg, "pose") else msg.position
    return float(p.x), float(p.y), float(p.z)


def hand_samples(msg: Any, hand_joint: str = "right_hand", hand_frame: str = "",
                 min_state: int = 2) -> list[tuple[float, tuple[float, float, float], str]]:
    """(stamp s, hand position in the tracker frame or NaN, frame) samples in one hand-stream message.

    A Skeleton gives one sample (NaN when ``hand_joint`` is not tracked); a TFMessage gives one per transform
    to ``hand_frame`` (none if absent); a PointStamped / PoseStamped gives its point."""
    if hasattr(msg, "joint_names"):
        names = list(msg.joint_names)
        if hand_joint not in names:
            raise TrackerCalibrationError(f"skeleton message without a joint {hand_joint!r} (joints: {names}); "
                                          "pass --hand-joint")
        k = names.index(hand_joint)
        p, state = msg.positions[k], int(msg.tracking_state[k])
        xyz = (float(p.x), float(p.y), float(p.z)) if state >= min_state else NAN3
        return [(stamp_s(msg), xyz, str(msg.header.frame_id))]
    if hasattr(msg, "transforms"):
        if not hand_frame:
            raise TrackerCalibrationError("a tf hand stream needs the hand's frame name: pass --hand-frame "
                                          "(e.g. right_hand_1 for openni_tracker)")
        out = []
        for tr in msg.transforms:
            if str(tr.child_frame_id).lstrip("/") == hand_frame.lstrip("/"):
                v = tr.transform.translation
                out.append((stamp_s(tr), (float(v.x), float(v.y), float(v.z)), str(tr.header.frame_id)))
        return out
    if hasattr(msg, "point"):
        return [(stamp_s(msg), (float(msg.point.x), float(msg.point.y), float(msg.point.z)), str(msg.header.frame_id))]
    if hasattr(msg, "pose"):
        p = msg.pose.position
        return [(stamp_s(msg), (float(p.x), float(p.y), float(p.z)), str(msg.header.frame_id))]
    raise TrackerCalibrationError(f"hand stream: unsupported message {type(msg).__name__} (expected hrc_tool/Skeleton, "
                                  "tf2_msgs/TFMessage, PointStamped or PoseStamped)")


def series_from_bag(path: str | Path, ee_topic: str = "/robot/ee_pose_stamped", hand_topic: str = "/human/skeleton",
                    hand_joint: str = "right_hand", hand_frame: str = "", min_state: int = 2) -> TrackerSeries:
    """Both streams from a bag. Raises TrackerCalibrationError naming a missing stream or an unreadable bag."""
    try:
        data = read_topics(path, [ee_topic, hand_topic])
    except (BagError, OSError) as exc:
        raise TrackerCalibrationError(f"cannot read the bag: {exc}") from exc
    topics = ", ".join(sorted(data.types)) or "none"
    if not data.messages.get(ee_topic):
        raise TrackerCalibrationError(f"{path}: no messages on {ee_topic} (the EE pose stream); pass --ee-topic "
                                      f"(topics in the bag: {topics})")
    if not data.messages.get(hand_topic):
        raise TrackerCalibrationError(f"{path}: no messages on {hand_topic} (the tracker's hand stream); pass "
                                      f"--hand-topic (topics in the bag: {topics})")
    ee = data.messages[ee_topic]
    ee_stamp = [stamp_s(m) for _, m in ee]
    hand: list[tuple[float, float, tuple[float, float, float], str]] = []
    for t_rx, m in data.messages[hand_topic]:
        hand.extend((t_rx, st, xyz, fr) for st, xyz, fr in hand_samples(m, hand_joint, hand_frame, min_state))
    if not hand:
        raise TrackerCalibrationError(f"{path}: {hand_topic} has no transform to the hand frame {hand_frame!r}; "
                                      "pass --hand-frame (the tracker's frame name of the hand)")
    use_stamp = all(s > 0.0 for s in ee_stamp) and all(h[1] > 0.0 for h in hand)
    frames = {h[3] for h in hand if h[3]}
    base = next((str(m.header.frame_id) for _, m in ee if hasattr(m, "header")), "")
    notes = list(data.problems)
    if len(frames) > 1:
        notes.append(f"the hand stream names several frames {sorted(frames)}: they must all be the tracker frame")
    return TrackerSeries(
        np.asarray(ee_stamp if use_stamp else [t for t, _ in ee], dtype=float),
        np.asarray([ee_position(m) for _, m in ee], dtype=float),
        np.asarray([h[1] if use_stamp else h[0] for h in hand], dtype=float),
        np.asarray([h[2] for h in hand], dtype=float),
        "stamp" if use_stamp else "receipt", next(iter(sorted(frames)), ""), base, notes)
