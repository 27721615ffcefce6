"""Body-tracker skeletons: 15 landmarks per frame, recorded sessions, closest hand, playback timing.

Frames
------
A frame holds the 15 landmarks of `JOINT_NAMES` (the OpenNI/NiTE set the paper used, REP 155-like
snake_case names) in the tracker (camera) frame, metres, and one tracking state per joint:
`NOT_TRACKED` 0, `INFERRED` 1 (the tracker guessed it), `TRACKED` 2 (Kinect v2 SDK semantics).
A joint is *usable* when its state is at least the caller's `min_state` and its position is finite.
Frames with unusable joints are kept (they carry the timing) but flagged: `frame_problems` says
what is wrong, `closest_hand` returns None when neither hand is usable.

Session files, format version 1
-------------------------------
NPZ (`numpy.savez_compressed`, loaded with `allow_pickle=False`):

====================  ===============  =====================================================
key                   dtype, shape     content
====================  ===============  =====================================================
``format``            str, ()          ``"hrc_tool.skeleton_session"``
``format_version``    int64, ()        1
``frame_id``          str, ()          tracker frame the positions are expressed in
``joint_names``       str, (15,)       must equal `JOINT_NAMES`, in this order
``times_s``           float64, (n,)    delivery time of each frame, s, strictly increasing
``positions_m``       float64, (n,15,3)  joint positions in ``frame_id``, m; NaN = no position
``tracking``          int8, (n,15)     tracking state per joint: 0, 1 or 2
``metadata_json``     str, ()          JSON object (seed, source, ...); "{}" when empty
====================  ===============  =====================================================

CSV (UTF-8): comment lines, one header row, then one row per frame::

    # hrc_tool.skeleton_session
    # format_version: 1
    # frame_id: tracker
    # frames: 1234
    # metadata: {"seed": 3}
    time_s,head_x,head_y,head_z,head_state,neck_x,...,right_foot_state
    12.0,0.013,-0.41,1.52,2,...

Floats are written with Python's shortest round-trip repr ("nan" for a missing position), so a
CSV round trip is bit-exact. The ``frames`` line lets a reader detect a file cut at a row boundary.

Times are the times at which the tracker *delivered* each frame (what playback stamps and
publishes at); tracker latency is already inside them, the body pose shown is that much older.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, check_transform, transform_points

JOINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
N_JOINTS = len(JOINT_NAMES)
JOINT_INDEX: Mapping[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}
LEFT_HAND = JOINT_INDEX["left_hand"]
RIGHT_HAND = JOINT_INDEX["right_hand"]
HAND_JOINTS: Mapping[str, int] = {"left": LEFT_HAND, "right": RIGHT_HAND}
NOT_TRACKED = 0
INFERRED = 1
TRACKED = 2
TRACKING_STATES = (NOT_TRACKED, INFERRED, TRACKED)
DEFAULT_FRAME_ID = "tracker"
TRACKER_RATE_HZ = 30.0


_ArrayT = TypeVar("_ArrayT", bound=NDArray[np.generic])


def _readonly(arr: _ArrayT) -> _ArrayT:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class SkeletonFrame:
    """One tracker frame: positions (15, 3) in the tracker frame, m; tracking (15,) states; time, s."""

    time_s: float
    positions_m: FloatArray
    tracking: NDArray[np.int8]

    def __post_init__(self) -> None:
        pos = _readonly(np.array(self.positions_m, dtype=np.float64))
        state = _readonly(np.array(self.tracking, dtype=np.int8))
        if pos.shape != (N_JOINTS, 3) or state.shape != (N_JOINTS,):
            raise InputError(f"skeleton frame: expected positions {(N_JOINTS, 3)} and tracking {(N_JOINTS,)}, "
                             f"got {pos.shape} and {state.shape}")
        if not np.isfinite(self.time_s):
            raise InputError("skeleton frame: time is not finite")
        if not np.all(np.isin(state, TRACKING_STATES)):
            raise InputError(f"skeleton frame: unknown tracking state in {state.tolist()}")
        object.__setattr__(self, "time_s", float(self.time_s))
        object.__setattr__(self, "positions_m", pos)
        object.__setattr__(self, "tracking", state)

    def usable(self, min_state: int = INFERRED) -> NDArray[np.bool_]:
        """(15,) joints whose state is >= min_state and whose position is finite."""
        usable: NDArray[np.bool_] = (self.tracking >= min_state) & np.all(np.isfinite(self.positions_m), axis=1)
        return usable

    def is_complete(self, min_state: int = INFERRED) -> bool:
        return bool(np.all(self.usable(min_state)))

    def joint(self, name: str) -> FloatArray:
        xyz: FloatArray = self.positions_m[JOINT_INDEX[name]]
        return xyz

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SkeletonFrame):
            return NotImplemented
        return (
            self.time_s == other.time_s
            and np.array_equal(self.positions_m, other.positions_m, equal_nan=True)
            and np.array_equal(self.tracking, other.tracking)
        )

    __hash__ = None  # type: ignore[assignment]


def frame_problems(frame: SkeletonFrame, min_state: int = INFERRED) -> tuple[str, ...]:
    """Human-readable reasons why a frame is not complete (empty tuple = every joint usable)."""
    problems = []
    finite = np.all(np.isfinite(frame.positions_m), axis=1)
    low = frame.tracking < min_state
    if np.all(low):
        return ("no joint tracked (body lost)",)
    if np.any(low):
        problems.append("not tracked: " + ", ".join(JOINT_NAMES[i] for i in np.flatnonzero(low)))
    bad_pos = ~finite & ~low
    if np.any(bad_pos):
        problems.append("NaN/inf position: " + ", ".join(JOINT_NAMES[i] for i in np.flatnonzero(bad_pos)))
    return tuple(problems)


@dataclass(frozen=True)
class HandChoice:
    side: str            # "left" or "right"
    xyz_base: FloatArray  # (3,) hand position in robot_base, m
    distance_m: float     # distance to the robot reference point, m


def select_closest_hand(
    frame: SkeletonFrame,
    T_base_tracker: ArrayLike,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> HandChoice | None:
    """The usable hand closest to robot_xyz (robot_base frame, m), as in the paper; None if no hand is usable.

    min_state=INFERRED accepts the tracker's guessed joints; pass TRACKED to accept measured ones only.
    Ties go to the right hand.
    """
    T = check_transform("T_base_tracker", T_base_tracker)
    robot = np.asarray(robot_xyz, dtype=float)
    usable = frame.usable(min_state)
    best: HandChoice | None = None
    for side in ("right", "left"):
        j = HAND_JOINTS[side]
        if not usable[j]:
            continue
        xyz = transform_points(T, frame.positions_m[j])
        d = float(np.linalg.norm(xyz - robot))
        if best is None or d < best.distance_m:
            best = HandChoice(side, xyz, d)
    return best


def closest_hand(
    frame: SkeletonFrame,
    T_base_tracker: ArrayLike,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> FloatArray | None:
    """Position (3,) in robot_base of the usable hand closest to the robot, or None (publish nothing)."""
    choice = select_closest_hand(frame, T_base_tracker, robot_xyz, min_state)
    return None if choice is None else choice.xyz_base
