"""WP layout checks and seeded per-trial randomisation of a scene.

``randomise_scene(scene, seed)`` is a pure function: every node that loads the same scene file with
the same seed gets the same layout (robot_sim, sim_camera, the human and the WP-pose stand-ins), so
no randomised scene has to be passed around.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_common.scene import Scene, SceneError, Workpiece, load_scene
from hrc_tool.robot.goal_poses import scene_goal_poses


@dataclass(frozen=True)
class Unreachable:
    wp: int
    name: str
    reason: str


def footprint_corners(wp: Workpiece) -> FloatArray:
    """(4, 2) corners of the WP's footprint on the table, robot_base x-y, m."""
    c, s = np.cos(wp.yaw_rad), np.sin(wp.yaw_rad)
    hx, hy = wp.size_m[0] / 2.0, wp.size_m[1] / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    corners: FloatArray = local @ np.array([[c, s], [-s, c]]) + wp.position_m[:2]
    return corners


def footprint_gap_m(a: Workpiece, b: Workpiece) -> float:
    """Separation of two footprints along the best separating axis (m); <= 0 when they overlap."""
    ca, cb = footprint_corners(a), footprint_corners(b)
    best = -np.inf
    for corners in (ca, cb):
        for k in range(2):
            edge = corners[k + 1] - corners[k]
            axis = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = ca @ axis, cb @ axis
            best = max(best, pb.min() - pa.max(), pa.min() - pb.max())
    return float(best)


def reachable_photo_pose(wp: Workpiece, scene: Scene) -> FloatArray | None:
    """Joint vector (rad) reaching the best photo goal pose of ``wp`` (the goal-pose generator's IK), or None."""
    cands = scene_goal_poses(replace(scene, workpieces=(wp,)))[0]
    return cands[0].joints_rad if cands else None


def unreachable_workpieces(scene: Scene) -> list[Unreachable]:
    """WPs none of whose photo goal poses the JACO2 can reach (numeric IK from the home pose)."""
    return [
        Unreachable(i, wp.name, "no photo goal pose reachable by IK")
        for i, (wp, cands) in enumerate(zip(scene.workpieces, scene_goal_poses(scene), strict=True))
        if not cands
    ]


def layout_problems(scene: Scene) -> list[str]:
    """Overlapping WPs (closer than the scene's ``randomise.min_gap_m``) and WPs off the table."""
    problems = []
    wps = scene.workpieces
    gap = scene.randomisation.min_gap_m
    for i in range(len(wps)):
        for j in range(i + 1, len(wps)):
            if footprint_gap_m(wps[i], wps[j]) < gap:
                problems.append(f"{wps[i].name} and {wps[j].name} overlap or are closer than {gap} m")
    half = scene.table_size_m[:2] / 2.0
    for wp in wps:
        rel = footprint_corners(wp) - scene.table_center_xy_m
        if np.any(np.abs(rel) > half):
            problems.append(f"{wp.name} is not fully on the table")
    return problems


def randomise_scene(scene: Scene, seed: int, max_tries: int = 200) -> Scene:
    """Jitter each WP's x, y, yaw by the scene's ``randomise`` block (uniform, seeded); resample until
    no two WPs overlap and every WP keeps a reachable photo pose. Raises SceneError if none is found."""
    spec = scene.randomisation
    rng = np.random.default_rng(seed)
    for _ in range(max_tries):
        wps = []
        for wp in scene.workpieces:
            dxy = rng.uniform(-spec.xy_jitter_m, spec.xy_jitter_m, size=2)
            dyaw = rng.uniform(-spec.yaw_jitter_rad, spec.yaw_jitter_rad)
            wps.append(replace(wp, position_m=wp.position_m + np.array([dxy[0], dxy[1], 0.0]), yaw_rad=wp.yaw_rad + dyaw))
        candidate = replace(scene, workpieces=tuple(wps))
        if not layout_problems(candidate) and not unreachable_workpieces(candidate):
            return candidate
    raise SceneError(f"{scene.name}.randomise: no valid layout in {max_tries} tries (seed {seed}); lower xy_jitter_m")


def load_station_scene(path: str | Path, randomise_seed: int = -1) -> Scene:
    """The scene file, randomised with ``randomise_seed`` when it is >= 0 (the station's launch arg)."""
    scene = load_scene(path)
    return scene if randomise_seed < 0 else randomise_scene(scene, randomise_seed)
