"""Robot EE goal poses for "take WP photo": the EE camera (looking along EE +z) above the WP
top, looking straight down, at a stand-off distance, at several yaw angles.

A minimal generator for the tool and the scripted stand-ins; the grasp-style generator with
tilts and reachability filtering belongs to perception (issue 4).
"""

from __future__ import annotations

import numpy as np
from hrc_common.geometry import FloatArray, quat_from_rpy
from hrc_common.scene import Workpiece


def photo_goal_poses(wp: Workpiece, standoff_m: float, yaws_rad: tuple[float, ...] = (0.0, np.pi)) -> tuple[FloatArray, FloatArray]:
    """(k, 3) positions and (k, 4) quaternions (x, y, z, w) in robot_base."""
    top = wp.top_m
    xyz = np.repeat((top + [0.0, 0.0, standoff_m])[None, :], len(yaws_rad), axis=0)
    quat = np.array([quat_from_rpy(np.pi, 0.0, wp.yaw_rad + yaw) for yaw in yaws_rad])
    return xyz, quat
