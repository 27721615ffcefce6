"""The calibration tag board: geometry, and its pose from (projected) corners."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hrc_calibration.target import TagBoard, board_pose
from hrc_common.errors import InputError

K = np.array([[869.1, 0.0, 639.5], [0.0, 869.1, 359.5], [0.0, 0.0, 1.0]])


def test_layout_by_hand():
    b = TagBoard()          # 2 x 2, 80 mm tags, 20 mm gaps: centres at +-50 mm
    np.testing.assert_allclose(b.T_board_tag(100)[:3, 3], [-0.05, -0.05, 0.0])
    np.testing.assert_allclose(b.T_board_tag(103)[:3, 3], [0.05, 0.05, 0.0])
    np.testing.assert_allclose(b.corners_board(101)[0], [0.01, -0.09, 0.0])      # bottom-left of the bottom-right tag
    np.testing.assert_allclose(b.outline_board()[2], [0.1, 0.1, 0.0])            # 0.2 m printed, white borders included
    assert b.describe() == "tag36h11 board ids 100-103, 2x2 tags of 80 mm, gap 20 mm"


def project(board: TagBoard, T: np.ndarray, ids) -> dict[int, np.ndarray]:
    rvec = cv2.Rodrigues(T[:3, :3])[0]
    return {i: cv2.projectPoints(board.corners_board(i), rvec, T[:3, 3], K, np.zeros(5))[0].reshape(4, 2) for i in ids}


def test_pose_from_exact_corners_and_the_tag_minimum():
    board = TagBoard()
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.array([2.9, 0.3, -0.2]))[0]
    T[:3, 3] = [0.1, -0.05, 1.3]
    pose = board_pose(board, {**project(board, T, board.ids), 7: np.zeros((4, 2))}, K)   # other ids ignored
    assert pose is not None and pose.tags == 4 and pose.reprojection_rms_px < 1e-6
    np.testing.assert_allclose(pose.T_camera_board, T, atol=1e-7)
    two = board_pose(board, project(board, T, (100, 103)), K)
    assert two is not None and two.tags == 2
    np.testing.assert_allclose(two.T_camera_board, T, atol=1e-6)
    assert board_pose(board, project(board, T, (101,)), K) is None       # one tag: not enough


def test_bad_board_and_bad_corners():
    with pytest.raises(InputError, match=r"need rows \* cols distinct ids"):
        TagBoard(ids=(1, 2, 3))
    with pytest.raises(InputError, match=r"min_tags must be in 1..4"):
        TagBoard(min_tags=5)
    with pytest.raises(InputError, match=r"corners of tag 100 must be 4 finite"):
        board_pose(TagBoard(), {100: np.full((4, 2), np.nan), 101: np.zeros((4, 2))}, K)
