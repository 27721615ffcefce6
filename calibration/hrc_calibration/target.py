"""The calibration target: a planar grid of AprilTag 36h11 tags (an "AprilGrid"), and its pose from detected corners.

Board frame: origin at the board centre, on its face; x along the columns, y along the rows (row 0 at the
bottom, y up), z out of the printed face. Tag ``ids[r * cols + c]`` sits in row r, column c, with its own
tag frame (``hrc_perception.tags``: x right, y up, z out) parallel to the board frame. Its black-square
corners, in that package's order (bottom-left, bottom-right, top-right, top-left), are what a detector
reports as ``corners_px``.

The default board (ids 100-103, 2 x 2 tags of 80 mm with 20 mm gaps) uses ids that no scene gives a WP,
so perception's WP pipeline (which keeps only its WPs' ids) ignores it. All the tags' corners go into one
``cv2.solvePnP``: 16 points spread over 0.18 m pin the board's rotation far better than one tag.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray


@dataclass(frozen=True)
class TagBoard:
    ids: tuple[int, ...] = (100, 101, 102, 103)
    rows: int = 2
    cols: int = 2
    tag_size_m: float = 0.08        # black square edge
    gap_m: float = 0.02             # between neighbouring black squares
    min_tags: int = 2               # fewer tags seen: no board pose (one tag's rotation is too loose)

    def __post_init__(self) -> None:
        if self.rows < 1 or self.cols < 1 or len(self.ids) != self.rows * self.cols or len(set(self.ids)) != len(self.ids):
            raise InputError(f"tag board: need rows * cols distinct ids, got {self.rows} x {self.cols} and {self.ids}")
        if not (self.tag_size_m > 0.0 and self.gap_m >= 0.0):
            raise InputError(f"tag board: tag_size_m must be > 0 and gap_m >= 0, got {self.tag_size_m}, {self.gap_m}")
        if not 1 <= self.min_tags <= len(self.ids):
            raise InputError(f"tag board: min_tags must be in 1..{len(self.ids)}, got {self.min_tags}")

    @property
    def pitch_m(self) -> float:
        return self.tag_size_m + self.gap_m

    def T_board_tag(self, tag_id: int) -> FloatArray:
        """Pose of one tag's frame in the board frame (translation only)."""
        k = self.ids.index(tag_id)
        r, c = divmod(k, self.cols)
        T = np.eye(4)
        T[0, 3] = (c - (self.cols - 1) / 2.0) * self.pitch_m
        T[1, 3] = (r - (self.rows - 1) / 2.0) * self.pitch_m
        return T

    def corners_board(self, tag_id: int) -> FloatArray:
        """(4, 3) black-square corners of a tag in the board frame, detector order."""
        h = 0.5 * self.tag_size_m
        local = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
        return local + self.T_board_tag(tag_id)[:3, 3]

    def outline_board(self) -> FloatArray:
        """(4, 3) corners of the board's printed area (tags with their white borders)."""
        hx = 0.5 * ((self.cols - 1) * self.pitch_m + self.tag_size_m * 1.25)
        hy = 0.5 * ((self.rows - 1) * self.pitch_m + self.tag_size_m * 1.25)
        return np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])

    def describe(self) -> str:
        ids = f"{self.ids[0]}-{self.ids[-1]}" if list(self.ids) == list(range(self.ids[0], self.ids[-1] + 1)) \
            else ", ".join(str(i) for i in self.ids)
        return (f"tag36h11 board ids {ids}, {self.rows}x{self.cols} tags of {self.tag_size_m * 1000:.0f} mm, "
                f"gap {self.gap_m * 1000:.0f} mm")

    def points(self, corners_px: Mapping[int, ArrayLike]) -> tuple[FloatArray, FloatArray, int]:
        """(object points (n, 3), image points (n, 2), tags used) of the board's tags among the detections."""
        obj, img, used = [], [], 0
        for tag_id in self.ids:
            if tag_id in corners_px:
                c = np.asarray(corners_px[tag_id], dtype=float)
                if c.shape != (4, 2) or not np.all(np.isfinite(c)):
                    raise InputError(f"tag board: corners of tag {tag_id} must be 4 finite (u, v), got shape {c.shape}")
                obj.append(self.corners_board(tag_id))
                img.append(c)
                used += 1
        if not used:
            return np.zeros((0, 3)), np.zeros((0, 2)), 0
        return np.vstack(obj), np.vstack(img), used


@dataclass(frozen=True)
class BoardPose:
    T_camera_board: FloatArray
    tags: int
    reprojection_rms_px: float


def board_pose(board: TagBoard, corners_px: Mapping[int, ArrayLike], K: ArrayLike,
               dist: ArrayLike | None = None) -> BoardPose | None:
    """``T_camera_board`` from the detected corners of the board's tags (other ids are ignored); None if
    fewer than ``board.min_tags`` of its tags were seen."""
    obj, img, used = board.points(corners_px)
    if used < board.min_tags:
        return None
    K_arr = np.asarray(K, dtype=float)
    d_arr = np.zeros(5) if dist is None else np.asarray(dist, dtype=float)
    ok, rvec, tvec = cv2.solvePnP(obj, img, K_arr, d_arr, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K_arr, d_arr, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K_arr, d_arr)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.reshape(3)
    return BoardPose(T, used, rms)
