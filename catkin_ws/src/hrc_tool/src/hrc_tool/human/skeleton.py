"""Body-tracker skeletons: 15 landmarks per frame, recorded sessions, closest hand, playback timing.

One decoding rule for every consumer of a skeleton message: `joints_in_base` turns a message's
(frame_id, joint_names, positions, tracking states) into (15, 3) robot_base joints, NaN where the
message has no usable position; `nearest_hand_and_elbow` picks the hand the camera draws and the
safety and occlusion checks reason about (the finite hand closest to the robot base origin).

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

from collections.abc import Mapping, Sequence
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
    usable = frame.usable(min_state)
    hands = {side: transform_points(T, frame.positions_m[j]) for side, j in HAND_JOINTS.items() if usable[j]}
    nearest = nearest_hand(hands, robot_xyz)
    return None if nearest is None else HandChoice(nearest[0], hands[nearest[0]], nearest[1])


def nearest_hand(hands_base: Mapping[str, FloatArray], robot_xyz: ArrayLike = (0.0, 0.0, 0.0)) -> tuple[str, float] | None:
    """The one nearest-hand rule: of the usable hands given ("right" / "left" -> (3,) robot_base, m), the side
    closest to ``robot_xyz`` and its distance, m; ties go to the right hand; None when no hand is given."""
    robot = np.asarray(robot_xyz, dtype=float)
    best: tuple[str, float] | None = None
    for side in ("right", "left"):
        if side not in hands_base:
            continue
        d = float(np.linalg.norm(hands_base[side] - robot))
        if best is None or d < best[1]:
            best = (side, d)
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


def joints_in_base(
    frame_id: str,
    joint_names: Sequence[str],
    xyz: ArrayLike,
    states: ArrayLike,
    *,
    base_frame: str,
    tracker_frame: str | None = None,
    T_base_tracker: ArrayLike | None = None,
) -> FloatArray:
    """(15, 3) robot_base joints in `JOINT_NAMES` order of one skeleton message; NaN where missing or not tracked.

    ``joint_names`` say which row of ``xyz`` (N, 3) and ``states`` (N,) is which joint, in any order; a
    joint the message does not name is NaN. A joint whose state is NOT_TRACKED, or whose position has a
    non-finite coordinate, is NaN; INFERRED and TRACKED joints are kept (the tracker's guess is the best
    position there is). ``frame_id`` must be ``base_frame`` (taken as is) or ``tracker_frame`` (moved into
    robot_base with ``T_base_tracker``).

    Raises InputError (the message is dropped, nothing half-decoded is used) for: lengths of names,
    positions and states that differ, an unknown or repeated joint name, a tracking state other than
    0, 1, 2, a frame that is neither, a tracker frame without its transform (or the other way round) and a
    transform that is not a finite rigid one. Where a lax rule would guess, this one rejects: a state list
    shorter than the names is an error, not "tracked", and a joint is found by its name, never by its row.
    """
    names = list(joint_names)
    pos = np.asarray(xyz, dtype=float)
    state = np.asarray(states)
    if pos.size == 0:
        pos = pos.reshape(0, 3)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError(f"skeleton: positions must be (N, 3), got shape {pos.shape}")
    if not (len(names) == len(pos) == state.size) or state.ndim > 1:
        raise InputError(f"skeleton: {len(names)} joint names, {len(pos)} positions and {state.size} tracking states "
                         "(expected one of each per joint)")
    unknown = [n for n in names if n not in JOINT_INDEX]
    if unknown:
        raise InputError(f"skeleton: unknown joint name(s) {unknown}, expected names of {list(JOINT_NAMES)}")
    if len(set(names)) != len(names):
        raise InputError(f"skeleton: repeated joint name in {names}")
    state = state.reshape(-1)
    if not np.all(np.isin(state, TRACKING_STATES)):
        raise InputError(f"skeleton: unknown tracking state in {state.tolist()}, expected 0, 1 or 2")
    if (tracker_frame is None) != (T_base_tracker is None):
        raise InputError("skeleton: a tracker frame needs its T_base_tracker and the other way round")
    if frame_id == base_frame:
        T: FloatArray | None = None
    elif tracker_frame is not None and T_base_tracker is not None and frame_id == tracker_frame:
        T = check_transform("T_base_tracker", T_base_tracker)
    else:
        known = [base_frame] + ([tracker_frame] if tracker_frame is not None else [])
        raise InputError(f"skeleton: frame_id {frame_id!r}, expected one of {known}")
    joints: FloatArray = np.full((N_JOINTS, 3), np.nan)
    rows = [JOINT_INDEX[n] for n in names]
    usable = (state != NOT_TRACKED) & np.all(np.isfinite(pos), axis=1)
    joints[np.asarray(rows, dtype=int)[usable]] = pos[usable]
    if T is not None:
        joints = transform_points(T, joints)   # NaN stays NaN
    return joints


def nearest_hand_and_elbow(joints_base: ArrayLike) -> tuple[FloatArray | None, FloatArray | None]:
    """The hand of a (15, 3) robot_base skeleton closest to the robot base origin, and that arm's elbow.

    A hand is usable when its position is finite; ties go to the right hand; the elbow is None when not
    finite (the arm is drawn without its forearm), both are None when neither hand is usable. Copies.
    """
    joints = np.asarray(joints_base, dtype=float)
    if joints.shape != (N_JOINTS, 3):
        raise InputError(f"nearest hand: expected ({N_JOINTS}, 3) joints, got shape {joints.shape}")
    hands = {side: joints[j] for side, j in HAND_JOINTS.items() if np.all(np.isfinite(joints[j]))}
    nearest = nearest_hand(hands)
    if nearest is None:
        return None, None
    side = nearest[0]
    elbow = joints[JOINT_INDEX[f"{side}_elbow"]]
    return hands[side].copy(), elbow.copy() if np.all(np.isfinite(elbow)) else None
