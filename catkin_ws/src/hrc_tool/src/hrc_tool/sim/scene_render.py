"""Renders of a tool scene (``hrc_common.scene.Scene``) with the test renderer, for tests and benchmarks.

The render's world frame is ``robot_base`` (the scene's frame). Scenes are duck-typed: anything with
``workpieces`` (``position_m``, ``size_m``, ``yaw_rad``, ``tag_id``, ``tag_size_m``) and ``camera``
(``width``, ``height``, ``vfov_deg``, ``position_m``, ``target_m``) works.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from hrc_common.geometry import FloatArray, rot_z
from hrc_tool.sim.render import BoxSpec, CameraSpec


def _xyz(v: Sequence[float] | FloatArray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def boxes_from_scene(scene: Any, positions_m: Sequence[Sequence[float]] | None = None,
                     yaws_rad: Sequence[float] | None = None) -> list[BoxSpec]:
    """One tagged box per WP, in scene order; ``positions_m`` / ``yaws_rad`` override the scene's."""
    boxes = []
    for i, wp in enumerate(scene.workpieces):
        pos = wp.position_m if positions_m is None else positions_m[i]
        yaw = wp.yaw_rad if yaws_rad is None else yaws_rad[i]
        boxes.append(BoxSpec(center_xyz_m=_xyz(pos), size_xyz_m=_xyz(wp.size_m),
                             yaw_rad=float(yaw), tag_id=int(wp.tag_id), tag_size_m=float(wp.tag_size_m)))
    return boxes


def camera_from_scene(scene: Any, width: int | None = None, height: int | None = None,
                      eye_m: Sequence[float] | None = None) -> CameraSpec:
    """The scene's world camera (optionally at another resolution, same vertical FOV, or another eye)."""
    cam = scene.camera
    spec = CameraSpec(width=int(cam.width), height=int(cam.height), fov_y_deg=float(cam.vfov_deg),
                      eye_m=_xyz(cam.position_m), target_m=_xyz(cam.target_m))
    changes: dict[str, Any] = {}
    if width is not None:
        changes["width"] = int(width)
    if height is not None:
        changes["height"] = int(height)
    if eye_m is not None:
        changes["eye_m"] = tuple(float(v) for v in eye_m)
    return replace(spec, **changes)


def T_base_box(box: BoxSpec) -> FloatArray:
    """(4, 4) ground-truth pose of a box centre (its WP frame) in the render world = robot_base."""
    T = np.eye(4)
    T[:3, :3] = rot_z(box.yaw_rad)
    T[:3, 3] = box.center_xyz_m
    return T
