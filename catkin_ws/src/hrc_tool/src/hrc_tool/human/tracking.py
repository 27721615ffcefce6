"""Human motion tracking core: one tracker frame -> robot_base hand, elbow and forearm (closest hand).

Human motion tracking stand-in (the skeleton playback node): the ROS-free core of skeleton_playback.

Two sources produce the same output, one `HumanFrame` per tracker frame:

* `PlaybackSource` plays a recorded `SkeletonSession` at its recorded timing, shifted to a start time;
* `ParticipantSource` steps a `SimulatedParticipant` at frame times start + k / rate_hz (computed,
  never accumulated, so a long session does not drift and the same seed gives the same frames).

Both are driven by `step(now, ...)` with the caller's clock (sim or wall time), return every frame that
became due since the previous call, and expose `next_due_s` so a node can sleep until the next frame.
Each frame is turned into robot_base with the calibrated tracker extrinsics `T_base_tracker` and the hand
closest to the robot is picked (the paper's choice). A frame in which no hand is usable (tracking lost,
NaN) has `hand = None`: the node publishes no hand pose for it, so downstream staleness checks act.

`LockstepRobot` is a simple robot stand-in for lockstep runs without ROS (recording sessions, realism
checks, tests): it photographs the WPs one after the other, honouring the constraints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.geometry import FloatArray, matrix_to_quat, transform_points
from hrc_tool.human.participant import ParticipantEvent
from hrc_tool.human.skeleton import (
    INFERRED,
    JOINT_INDEX,
    HandChoice,
    SkeletonFrame,
    frame_problems,
    select_closest_hand,
)

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])
BONES: tuple[tuple[str, str], ...] = (
    ("head", "neck"), ("neck", "torso"),
    ("neck", "left_shoulder"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_hand"),
    ("torso", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_foot"),
    ("torso", "right_hip"), ("right_hip", "right_knee"), ("right_knee", "right_foot"),
)


@dataclass(frozen=True, eq=False)
class HumanFrame:
    """One tracker frame and what the node publishes for it. Positions m, robot_base unless named otherwise.

    frame: as the tracker delivered it (tracker frame), stamped with its delivery time `frame.time_s`.
    joints_base (15, 3): the frame in robot_base, NaN where a joint is not usable.
    hand: the usable hand closest to the robot, None when neither hand is usable (publish no hand pose).
    hand_quat (4,): hand orientation, x axis along the forearm (elbow -> hand), z as close to up as
        possible; identity when the elbow is not usable.
    problems: why joints are missing (empty = complete frame), for a rate-limited warning.
    true_joints_base (15, 3): noise-free skeleton at frame time (participant only; None in playback).
    events: participant events of this frame (empty in playback).
    """

    frame: SkeletonFrame
    joints_base: FloatArray
    hand: HandChoice | None
    hand_quat: FloatArray
    problems: tuple[str, ...]
    true_joints_base: FloatArray | None = None
    events: tuple[ParticipantEvent, ...] = ()
    state: str = ""

    @property
    def time_s(self) -> float:
        return self.frame.time_s


def forearm_quaternion(elbow_xyz: FloatArray, hand_xyz: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a frame with x along elbow -> hand and z nearest to +z of robot_base."""
    x = np.asarray(hand_xyz, dtype=float) - np.asarray(elbow_xyz, dtype=float)
    if not np.all(np.isfinite(x)) or np.linalg.norm(x) < 1e-6:
        return IDENTITY_QUAT.copy()
    x /= np.linalg.norm(x)
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return matrix_to_quat(np.column_stack([x, y, z]))


def track_frame(frame: SkeletonFrame, T_base_tracker: FloatArray, robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
                min_state: int = INFERRED) -> tuple[FloatArray, HandChoice | None]:
    """(joints_base, closest hand or None) of one tracker frame: ``process_frame`` without the hand's
    orientation and the problems, for a caller that uses neither (the lockstep station, 30 times a second)."""
    usable = frame.usable(min_state)
    joints_base = transform_points(T_base_tracker, frame.positions_m)
    joints_base[~usable] = np.nan
    return joints_base, select_closest_hand(frame, T_base_tracker, robot_xyz, min_state)


def process_frame(
    frame: SkeletonFrame,
    T_base_tracker: FloatArray,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> tuple[FloatArray, HandChoice | None, FloatArray, tuple[str, ...]]:
    """(joints_base, closest hand or None, hand quaternion, problems) of one tracker frame."""
    joints_base, hand = track_frame(frame, T_base_tracker, robot_xyz, min_state)
    quat = IDENTITY_QUAT.copy()
    if hand is not None:
        elbow = joints_base[JOINT_INDEX[f"{hand.side}_elbow"]]
        quat = forearm_quaternion(elbow, hand.xyz_base)
    return joints_base, hand, quat, frame_problems(frame, min_state)
