"""The robot task "take WP photo" as a state machine with an explicit ``now``.

idle --(EE camera within tolerance of a goal pose of a possible, not yet done WP)--> holding
holding --(hold_s elapsed)--> idle, with a done event for that WP (the caller captures the EE
image, publishes /robot/goal_done and plays the sound).

While holding, the caller holds the arm still (zero target twist) whatever the tool commands. Once
started, a photo is completed even if the WP stops being a possible goal meanwhile (the robot has
committed; the arm is still, so this is safe). Each WP is reported at most once.

The goal poses are the tool's (from perception); the robot action module also checks the photo against
the true WP (the simulator's pose, ``true_top_xyz``): a WP moved after perception last published it is
not photographed at its old place.

The safety layer's photo guard (``blocked``: WPs the human's hand is on or near) overrides that: a
photo never starts on a blocked WP, and one in progress is abandoned (back to idle, not done; it starts
again from the beginning once the WP is clear), so the robot never works on the human's WP.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field

import numpy as np

from hrc_common.geometry import FloatArray, quat_angle, quat_to_matrix


@dataclass(frozen=True)
class PhotoParams:
    position_tolerance_m: float = 0.01     # m, EE camera to goal pose position
    angle_tolerance_rad: float = 0.0873    # rad (5 deg), EE camera to goal pose orientation
    hold_s: float = 1.0                    # s, hold still at the goal before the photo counts

    def __post_init__(self) -> None:
        for name in ("position_tolerance_m", "angle_tolerance_rad", "hold_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")


@dataclass
class PhotoTask:
    params: PhotoParams
    state: str = "idle"
    wp: int = -1
    since_s: float = 0.0
    done: set[int] = field(default_factory=set)
    aborted: int = 0          # photos abandoned because their WP became blocked

    @property
    def holding(self) -> bool:
        return self.state == "holding"

    def matching_wp(self, xyz: FloatArray, quat: FloatArray, possible: Sequence[int],
                    goal_poses: Sequence[tuple[FloatArray, FloatArray]], blocked: Collection[int] = (),
                    true_top_xyz: FloatArray | None = None) -> int:
        """The possible, not done, not blocked WP with a goal pose within tolerance of (xyz, quat); nearest wins; -1 if none.

        ``true_top_xyz`` (N, 3): the WPs' true top-face centres (the simulator's); given, a WP also needs
        its true top centre in front of the camera within ``position_tolerance_m`` of its optical axis
        (z of the EE camera frame), so that a goal pose left over from where a moved WP was is no photo of it."""
        best, best_d = -1, np.inf
        axis = quat_to_matrix(np.asarray(quat, dtype=float))[:, 2]
        for j in possible:
            if j in self.done or j in blocked or not 0 <= j < len(goal_poses):
                continue
            if true_top_xyz is not None and j < len(true_top_xyz):
                v = np.asarray(true_top_xyz[j], dtype=float) - xyz
                along = float(v @ axis)
                if along <= 0.0 or float(np.linalg.norm(v - along * axis)) >= self.params.position_tolerance_m:
                    continue
            g_xyz, g_quat = goal_poses[j]
            if len(g_xyz) == 0:
                continue
            d = np.linalg.norm(np.asarray(g_xyz) - xyz, axis=1)
            ok = (d < self.params.position_tolerance_m) & (quat_angle(np.asarray(g_quat), quat[None, :]) < self.params.angle_tolerance_rad)
            if np.any(ok) and float(d[ok].min()) < best_d:
                best, best_d = int(j), float(d[ok].min())
        return best

    def update(self, now: float, xyz: FloatArray, quat: FloatArray, possible: Sequence[int],
               goal_poses: Sequence[tuple[FloatArray, FloatArray]] | None, blocked: Collection[int] = (),
               true_top_xyz: FloatArray | None = None) -> int:
        """Advance to ``now`` with the EE camera pose (robot_base); returns the WP whose photo completes
        now, else -1. ``blocked``: WPs the photo guard forbids now; ``true_top_xyz``: see ``matching_wp``."""
        if self.state == "holding" and self.wp in blocked:
            self.state, self.wp = "idle", -1
            self.aborted += 1
            return -1
        if self.state == "idle":
            if goal_poses is None:
                return -1
            j = self.matching_wp(np.asarray(xyz, dtype=float), np.asarray(quat, dtype=float), possible, goal_poses,
                                 blocked, true_top_xyz)
            if j >= 0:
                self.state, self.wp, self.since_s = "holding", j, now
            return -1
        if now - self.since_s >= self.params.hold_s:
            finished = self.wp
            self.done.add(finished)
            self.state, self.wp = "idle", -1
            return finished
        return -1
