"""Debug image: detections (outline, first corner, id) and each WP's axes drawn on the camera image."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_perception.detector import Detection, project_points


def draw_detections(rgb: NDArray[np.uint8], detections: Sequence[Detection], K: ArrayLike, dist: ArrayLike | None = None,
                    axis_m: float | None = None, labels: dict[int, str] | None = None) -> NDArray[np.uint8]:
    """Copy of ``rgb`` (H, W, 3) with each tag outlined (green), its first corner (bottom-left of the
    official image) marked red, its axes (x red, y green, z blue, ``axis_m`` long; default the tag
    size) and its id / label."""
    out = np.ascontiguousarray(rgb.copy())
    d = np.zeros(0) if dist is None else np.asarray(dist, dtype=float)
    for det in detections:
        pts = det.corners_px.reshape(-1, 1, 2)
        cv2.polylines(out, [np.round(pts).astype(np.int32)], True, (0, 255, 0), 1, cv2.LINE_AA)
        cv2.circle(out, tuple(int(round(v)) for v in det.corners_px[0]), 3, (255, 0, 0), -1)
        L = det.tag_size_m if axis_m is None else axis_m
        axes = project_points(det.T_camera_tag, np.array([[0, 0, 0], [L, 0, 0], [0, L, 0], [0, 0, L]], float), K, d)
        if np.all(np.isfinite(axes)) and np.all(np.abs(axes) < 1e5):
            o = tuple(int(round(v)) for v in axes[0])
            for k, colour in ((1, (255, 0, 0)), (2, (0, 255, 0)), (3, (0, 0, 255))):
                cv2.line(out, o, tuple(int(round(v)) for v in axes[k]), colour, 1, cv2.LINE_AA)
        text = labels.get(det.id, str(det.id)) if labels else str(det.id)
        top = det.corners_px.min(axis=0)
        cv2.putText(out, text, (int(top[0]), max(10, int(top[1]) - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 0), 1,
                    cv2.LINE_AA)
    return out
