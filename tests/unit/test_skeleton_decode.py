"""The one skeleton-message decoder (hrc_tool.human.skeleton.joints_in_base, its message wrapper
hrc_tool.ros.convert.skeleton_joints) and the one nearest-hand rule, on hand-made inputs."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import Point

from hrc_common.errors import InputError
from hrc_tool.human.skeleton import JOINT_INDEX, JOINT_NAMES, N_JOINTS, joints_in_base, nearest_hand, nearest_hand_and_elbow
from hrc_tool.msg import Skeleton
from hrc_tool.ros.convert import skeleton_joints

BASE = "robot_base"
TRACKER = "tracker"
# T_base_tracker: a quarter turn about z, then 1 m along x: tracker (x, y, z) -> base (1 - y, x, z).
T_QUARTER = np.array([[0.0, -1.0, 0.0, 1.0],
                      [1.0, 0.0, 0.0, 0.0],
                      [0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0]])


def rows(n: int = N_JOINTS) -> np.ndarray:
    """Joint i at (i, 10 i, 100 i) so a row is recognisable wherever it lands."""
    i = np.arange(n, dtype=float)
    return np.column_stack([i, 10 * i, 100 * i])


def test_names_in_order_give_the_positions_unchanged() -> None:
    out = joints_in_base(BASE, JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE)
    assert out.shape == (N_JOINTS, 3)
    np.testing.assert_array_equal(out, rows())


def test_reordered_names_are_put_back_in_joint_names_order() -> None:
    names = list(reversed(JOINT_NAMES))   # row k holds joint 14 - k
    out = joints_in_base(BASE, names, rows(), [2] * N_JOINTS, base_frame=BASE)
    np.testing.assert_array_equal(out[JOINT_INDEX["head"]], [14.0, 140.0, 1400.0])     # head is the last row
    np.testing.assert_array_equal(out[JOINT_INDEX["right_foot"]], [0.0, 0.0, 0.0])     # right_foot the first
    np.testing.assert_array_equal(out, rows()[::-1])


def test_a_joint_the_message_does_not_name_is_nan() -> None:
    names = [n for n in JOINT_NAMES if n != "left_hand"]
    out = joints_in_base(BASE, names, rows(14), [2] * 14, base_frame=BASE)
    assert np.all(np.isnan(out[JOINT_INDEX["left_hand"]]))
    # the joints after left_hand (index 5) moved up one row in the message
    np.testing.assert_array_equal(out[JOINT_INDEX["right_shoulder"]], [5.0, 50.0, 500.0])
    assert np.isfinite(out).all(axis=1).sum() == 14


def test_not_tracked_is_nan_inferred_is_kept() -> None:
    states = [2] * N_JOINTS
    states[JOINT_INDEX["right_hand"]] = 0
    states[JOINT_INDEX["left_hand"]] = 1
    out = joints_in_base(BASE, JOINT_NAMES, rows(), states, base_frame=BASE)
    assert np.all(np.isnan(out[JOINT_INDEX["right_hand"]]))
    np.testing.assert_array_equal(out[JOINT_INDEX["left_hand"]], [5.0, 50.0, 500.0])


def test_a_non_finite_coordinate_blanks_the_whole_joint() -> None:
    xyz = rows()
    xyz[JOINT_INDEX["torso"], 1] = np.inf
    out = joints_in_base(BASE, JOINT_NAMES, xyz, [2] * N_JOINTS, base_frame=BASE)
    assert np.all(np.isnan(out[JOINT_INDEX["torso"]]))


def test_tracker_frame_is_transformed_into_robot_base() -> None:
    xyz = np.zeros((N_JOINTS, 3))
    xyz[JOINT_INDEX["right_hand"]] = (0.5, 0.2, 0.3)   # -> (1 - 0.2, 0.5, 0.3)
    states = [2] * N_JOINTS
    states[JOINT_INDEX["head"]] = 0
    out = joints_in_base(TRACKER, JOINT_NAMES, xyz, states, base_frame=BASE, tracker_frame=TRACKER, T_base_tracker=T_QUARTER)
    np.testing.assert_allclose(out[JOINT_INDEX["right_hand"]], [0.8, 0.5, 0.3], atol=1e-12)
    np.testing.assert_allclose(out[JOINT_INDEX["torso"]], [1.0, 0.0, 0.0], atol=1e-12)  # tracker origin
    assert np.all(np.isnan(out[JOINT_INDEX["head"]]))                                     # NaN stays NaN


def test_base_frame_is_taken_as_is_even_with_a_tracker_transform() -> None:
    out = joints_in_base(BASE, JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE, tracker_frame=TRACKER,
                         T_base_tracker=T_QUARTER)
    np.testing.assert_array_equal(out, rows())


@pytest.mark.parametrize("names, n_pos, n_state", [
    (JOINT_NAMES, 14, 15),          # a position short
    (JOINT_NAMES, 15, 14),          # a state short (no longer "tracked")
    (JOINT_NAMES[:14], 15, 15),     # a name short
    ((), 15, 15),                   # no names at all
])
def test_lengths_that_differ_are_rejected(names: tuple[str, ...], n_pos: int, n_state: int) -> None:
    with pytest.raises(InputError, match="joint names"):
        joints_in_base(BASE, names, rows(n_pos), [2] * n_state, base_frame=BASE)


def test_unknown_and_repeated_names_unknown_states_are_rejected() -> None:
    names = list(JOINT_NAMES)
    names[0] = "nose"
    with pytest.raises(InputError, match="unknown joint name"):
        joints_in_base(BASE, names, rows(), [2] * N_JOINTS, base_frame=BASE)
    names[0] = "neck"
    with pytest.raises(InputError, match="repeated"):
        joints_in_base(BASE, names, rows(), [2] * N_JOINTS, base_frame=BASE)
    with pytest.raises(InputError, match="tracking state"):
        joints_in_base(BASE, JOINT_NAMES, rows(), [3] + [2] * 14, base_frame=BASE)


def test_unknown_frame_and_bad_transforms_are_rejected() -> None:
    with pytest.raises(InputError, match="frame_id 'camera'"):
        joints_in_base("camera", JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE, tracker_frame=TRACKER,
                       T_base_tracker=T_QUARTER)
    with pytest.raises(InputError, match="frame_id 'tracker'"):   # no tracker configured
        joints_in_base(TRACKER, JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE)
    bad = T_QUARTER.copy()
    bad[0, 3] = np.nan
    with pytest.raises(InputError, match="NaN or infinite"):
        joints_in_base(TRACKER, JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE, tracker_frame=TRACKER,
                       T_base_tracker=bad)
    with pytest.raises(InputError, match="needs its T_base_tracker"):
        joints_in_base(BASE, JOINT_NAMES, rows(), [2] * N_JOINTS, base_frame=BASE, tracker_frame=TRACKER)


def message(xyz: np.ndarray, states: list[int] | bytes, frame: str = BASE) -> Skeleton:
    msg = Skeleton(body_id="b", joint_names=list(JOINT_NAMES))
    msg.header.frame_id = frame
    msg.positions = [Point(*map(float, p)) for p in xyz]
    msg.tracking_state = states
    return msg


@pytest.mark.parametrize("as_bytes", [False, True])
def test_message_wrapper_reads_states_as_list_or_bytes(as_bytes: bool) -> None:
    states = [2] * N_JOINTS
    states[JOINT_INDEX["left_elbow"]] = 0
    msg = message(rows(), bytes(states) if as_bytes else states)
    out = skeleton_joints(msg, base_frame=BASE)
    assert np.all(np.isnan(out[JOINT_INDEX["left_elbow"]]))
    np.testing.assert_array_equal(out[JOINT_INDEX["right_elbow"]], [7.0, 70.0, 700.0])


def test_message_wrapper_transforms_and_rejects() -> None:
    xyz = np.zeros((N_JOINTS, 3))
    out = skeleton_joints(message(xyz, [2] * N_JOINTS, TRACKER), base_frame=BASE, tracker_frame=TRACKER,
                          T_base_tracker=T_QUARTER)
    np.testing.assert_allclose(out, np.tile([1.0, 0.0, 0.0], (N_JOINTS, 1)), atol=1e-12)
    with pytest.raises(InputError):
        skeleton_joints(message(xyz[:3], [2] * 3), base_frame=BASE)
    empty = Skeleton()
    empty.header.frame_id = BASE
    assert np.all(np.isnan(skeleton_joints(empty, base_frame=BASE)))   # no joint at all: nothing usable


def skeleton_with(right_hand: tuple[float, ...] | None, left_hand: tuple[float, ...] | None) -> np.ndarray:
    joints = np.full((N_JOINTS, 3), np.nan)
    joints[JOINT_INDEX["right_elbow"]] = (0.0, -1.0, 0.0)
    joints[JOINT_INDEX["left_elbow"]] = (0.0, 1.0, 0.0)
    if right_hand is not None:
        joints[JOINT_INDEX["right_hand"]] = right_hand
    if left_hand is not None:
        joints[JOINT_INDEX["left_hand"]] = left_hand
    return joints


def test_nearest_hand_is_the_one_closest_to_the_base_origin() -> None:
    # right at distance 5 (3-4-0), left at distance 2: the left hand and the left elbow
    hand, elbow = nearest_hand_and_elbow(skeleton_with((3.0, 4.0, 0.0), (0.0, 0.0, 2.0)))
    np.testing.assert_array_equal(hand, [0.0, 0.0, 2.0])
    np.testing.assert_array_equal(elbow, [0.0, 1.0, 0.0])
    hand, elbow = nearest_hand_and_elbow(skeleton_with((1.0, 0.0, 0.0), (0.0, 0.0, 2.0)))
    np.testing.assert_array_equal(hand, [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(elbow, [0.0, -1.0, 0.0])


def test_nearest_hand_ties_go_right_and_unusable_hands_are_skipped() -> None:
    hand, elbow = nearest_hand_and_elbow(skeleton_with((2.0, 0.0, 0.0), (0.0, 2.0, 0.0)))   # both 2 m
    np.testing.assert_array_equal(hand, [2.0, 0.0, 0.0])
    np.testing.assert_array_equal(elbow, [0.0, -1.0, 0.0])
    hand, _ = nearest_hand_and_elbow(skeleton_with((0.1, np.nan, 0.0), (0.0, 2.0, 0.0)))   # right not finite
    np.testing.assert_array_equal(hand, [0.0, 2.0, 0.0])
    assert nearest_hand_and_elbow(skeleton_with(None, None)) == (None, None)


def test_nearest_hand_without_a_finite_elbow_has_no_elbow_and_returns_copies() -> None:
    joints = skeleton_with((1.0, 0.0, 0.0), None)
    joints[JOINT_INDEX["right_elbow"]] = np.nan
    hand, elbow = nearest_hand_and_elbow(joints)
    assert elbow is None
    assert hand is not None
    hand[0] = 99.0
    assert joints[JOINT_INDEX["right_hand"], 0] == 1.0
    with pytest.raises(InputError):
        nearest_hand_and_elbow(joints[:14])


def test_nearest_hand_rule_with_a_reference_point() -> None:
    right, left = np.array([1.0, 0.0, 0.0]), np.array([0.0, 3.0, 0.0])
    assert nearest_hand({"right": right, "left": left}) == ("right", 1.0)
    side, d = nearest_hand({"right": right, "left": left}, robot_xyz=(0.0, 3.0, 4.0))   # left 4 m, right sqrt(26)
    assert (side, d) == ("left", 4.0)
    assert nearest_hand({"left": left}) == ("left", 3.0)
    assert nearest_hand({"right": np.array([0.0, 2.0, 0.0]), "left": np.array([2.0, 0.0, 0.0])}) == ("right", 2.0)  # tie
    assert nearest_hand({}) is None
