"""Candidate EE goal poses for the robot task "take WP photo", grasp-generator style (ROS-free).

The paper took its robot goal poses from MoveIt simple grasps; moveit_simple_grasps sweeps an angle
theta = i*pi/16 about the object's X and Y axes and scores each grasp (FACTS.md). The photo task has
no grasp, so the same idea is applied to a camera: the EE camera (looking along EE +z) sits
``standoff_m`` from the centre of the WP top face, on its optical axis, looking at it:

    R_base_ee(yaw, axis, tilt) = R_base_wp * R_axis(tilt) * Rx(pi) * Rz(yaw)
    p_base_ee = top_centre + standoff_m * R_base_wp * R_axis(tilt) * (0, 0, 1)

Rx(pi) turns EE +z straight down; Rz(yaw) spins the camera about its optical axis (``yaw`` sweep);
R_axis(tilt) (axis = WP x or y, tilt = i*pi/16 up to ``max_tilt_steps``, both signs) swings the
camera over the WP top on a sphere. Score (higher = better): cos(tilt) for a straight view, minus
``yaw_weight`` * |yaw - the home EE yaw| / pi so that candidates needing little wrist rotation come
first. Each candidate is kept only if the JACO2 IK (``hrc_tool.robot.jaco2.ik``, seeded from the home
joints, joints 2-3 within limits) reaches it; at most ``max_per_wp`` per WP, best first.

This is the project's one goal-pose generator, set up per scene by ``SceneGoalPoser``: perception and
the lockstep camera run it on the perceived WP poses, the oracle and scene publishers and the layout
reachability check on the scene's WP poses (``scene_goal_poses``), so every path gives the robot the
same kind of targets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from hrc_common.geometry import (
    FloatArray,
    matrix_to_quat,
    pose_matrix,
    quat_from_rotation_vector,
    quat_from_rpy,
    quat_to_matrix,
    rot_x,
    rot_y,
    rot_z,
)
from hrc_common.scene import Scene, Workpiece
from hrc_tool.robot import jaco2


@dataclass(frozen=True)
class GoalPoseParams:
    standoff_m: float = 0.15            # EE camera to WP top centre, m (scene's robot.photo_standoff_m if < 0)
    yaw_step_deg: float = 45.0          # sweep of the camera about its optical axis, degrees
    tilt_step_deg: float = 11.25        # pi/16, as moveit_simple_grasps
    # Tilts i * step for i = 0..max_tilt_steps about WP x and y, both signs. 0 = straight down only: tilted
    # goal poses lead the station's resolved-rate arm near the JACO2 wrist singularity on row6, where it can
    # stay trapped (scripts/compare_goal_poses compares the two).
    max_tilt_steps: int = 0
    yaw_weight: float = 0.1             # score penalty per pi of yaw away from the home EE yaw
    # The camera swung towards the robot base by this angle, degrees, about the horizontal axis across the
    # base-to-WP direction (it looks at the top centre from the robot's side): the wrist and forearm then stay on
    # the robot's side of the WP, away from a person working beyond it. 0 = straight down; None = the scene's
    # robot.photo_tilt_deg (SceneGoalPoser; 0 outside a scene).
    tilt_toward_robot_deg: float | None = None
    max_per_wp: int = 8                 # keep at most this many reachable candidates per WP
    ik_max_iter: int = 200              # DLS iterations per IK attempt

    def __post_init__(self) -> None:
        for name in ("yaw_step_deg", "tilt_step_deg"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0 < v <= 360):
                raise ValueError(f"{name} must be in (0, 360] degrees, got {v!r}")
        if int(self.max_tilt_steps) < 0 or int(self.max_per_wp) < 1 or int(self.ik_max_iter) < 1:
            raise ValueError("max_tilt_steps must be >= 0, max_per_wp and ik_max_iter >= 1")
        if not math.isfinite(self.standoff_m) or not math.isfinite(self.yaw_weight) or self.yaw_weight < 0:
            raise ValueError("standoff_m must be finite, yaw_weight finite and >= 0")
        tilt = self.tilt_toward_robot_deg
        if tilt is not None and not (isinstance(tilt, int | float) and not isinstance(tilt, bool) and 0.0 <= tilt < 90.0):
            raise ValueError(f"tilt_toward_robot_deg must be None or in [0, 90) degrees, got {tilt!r}")

    @property
    def tilt_deg(self) -> float:
        """The camera's swing towards the robot base, degrees (0 when left to a scene and there is none)."""
        return 0.0 if self.tilt_toward_robot_deg is None else float(self.tilt_toward_robot_deg)


@dataclass(frozen=True)
class GoalCandidate:
    position_m: FloatArray      # (3,) robot_base
    quat_xyzw: FloatArray       # (4,)
    score: float
    yaw_rad: float
    tilt_axis: str              # "x", "y" or "" (straight down)
    tilt_rad: float
    joints_rad: FloatArray | None = None   # IK solution, if checked


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def home_yaw_rad(R_base_ee_home: FloatArray, wp_yaw_rad: float = 0.0) -> float:
    """Yaw of the home EE orientation in this module's parameterisation, relative to a WP's yaw."""
    R = (rot_z(wp_yaw_rad) @ rot_x(math.pi)).T @ R_base_ee_home
    return math.atan2(R[1, 0], R[0, 0])


def toward_robot(top: FloatArray, tilt_deg: float) -> FloatArray:
    """The rotation (3, 3, robot_base) that swings a camera looking down at ``top`` by ``tilt_deg`` towards the
    robot base (the origin): about u = z x d, d the horizontal unit vector from the base to ``top``, by -tilt, so
    that the camera, kept on its axis through ``top``, moves towards the base and up. Identity at 0 or over the base."""
    d = np.array([top[0], top[1], 0.0])
    if tilt_deg <= 0.0 or np.linalg.norm(d) < 1e-6:
        return np.eye(3)
    u = np.cross([0.0, 0.0, 1.0], d / np.linalg.norm(d))
    return quat_to_matrix(quat_from_rotation_vector(-math.radians(tilt_deg) * u))


def photo_candidates(T_base_wp: FloatArray, wp_size_m: Sequence[float] | FloatArray, params: GoalPoseParams,
                     home_yaw: float = 0.0) -> list[GoalCandidate]:
    """All candidates for one WP (unfiltered), best score first. ``T_base_wp`` (4, 4): WP centre pose;
    ``home_yaw``: home EE yaw relative to the WP (``home_yaw_rad``)."""
    R_wp = T_base_wp[:3, :3]
    top = T_base_wp[:3, 3] + R_wp @ np.array([0.0, 0.0, float(wp_size_m[2]) / 2.0])
    R_wp = toward_robot(top, params.tilt_deg) @ R_wp
    n_yaw = max(1, int(round(360.0 / params.yaw_step_deg)))
    yaws = [_wrap(math.radians(params.yaw_step_deg) * k) for k in range(n_yaw)]
    tilts: list[tuple[str, float]] = [("", 0.0)]
    for i in range(1, int(params.max_tilt_steps) + 1):
        a = math.radians(params.tilt_step_deg) * i
        if a >= math.pi / 2:
            break
        tilts += [("x", a), ("x", -a), ("y", a), ("y", -a)]
    out = []
    for axis, tilt in tilts:
        R_tilt = {"": np.eye(3), "x": rot_x(tilt), "y": rot_y(tilt)}[axis]
        R_frame = R_wp @ R_tilt
        position = top + params.standoff_m * R_frame[:, 2]
        for yaw in yaws:
            R = R_frame @ rot_x(math.pi) @ rot_z(yaw)
            score = math.cos(tilt) - params.yaw_weight * abs(_wrap(yaw - home_yaw)) / math.pi
            out.append(GoalCandidate(position.copy(), matrix_to_quat(R), score, yaw, axis, tilt))
    return sorted(out, key=lambda c: -c.score)


IkFn = Callable[[FloatArray, FloatArray], tuple[FloatArray, bool]]


def jaco2_ik(max_iter: int = 200) -> IkFn:
    """IK of the project's JACO2 model (``hrc_tool.robot.jaco2``): (T_base_ee, q_seed) -> (q, success)."""

    def solve(T: FloatArray, q_seed: FloatArray) -> tuple[FloatArray, bool]:
        q, ok = jaco2.ik(T, q_seed, max_iter=max_iter)
        return q, bool(ok and jaco2.within_limits(q))

    return solve


def reachable_goal_poses(T_base_wp: FloatArray, wp_size_m: Sequence[float] | FloatArray, params: GoalPoseParams,
                         q_home: FloatArray, ik: IkFn, R_base_ee_home: FloatArray | None = None) -> list[GoalCandidate]:
    """Candidates the arm reaches (IK from ``q_home``), best first, at most ``params.max_per_wp``."""
    wp_yaw = math.atan2(T_base_wp[1, 0], T_base_wp[0, 0])
    home = 0.0 if R_base_ee_home is None else home_yaw_rad(R_base_ee_home, wp_yaw)
    seeds = [np.asarray(q_home, dtype=float)]
    if params.tilt_deg > 0.0:
        # A swung camera is far from a straight-down home in joint space: the straight-down solution is a second seed.
        straight = reachable_goal_poses(T_base_wp, wp_size_m, replace(params, tilt_toward_robot_deg=0.0, max_per_wp=1),
                                        q_home, ik, R_base_ee_home)
        seeds += [straight[0].joints_rad] if straight and straight[0].joints_rad is not None else []
    kept = []
    for cand in photo_candidates(T_base_wp, wp_size_m, params, home):
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(cand.quat_xyzw)
        T[:3, 3] = cand.position_m
        for seed in seeds:
            q, ok = ik(T, seed)
            if ok:
                break
        if ok:
            kept.append(GoalCandidate(cand.position_m, cand.quat_xyzw, cand.score, cand.yaw_rad, cand.tilt_axis,
                                      cand.tilt_rad, q))
            if len(kept) >= params.max_per_wp:
                break
    return kept


def workpiece_pose_matrix(wp: Workpiece) -> FloatArray:
    """(4, 4) pose of a scene WP's centre in robot_base (position and yaw from the scene)."""
    return pose_matrix(wp.position_m, quat_from_rpy(0.0, 0.0, wp.yaw_rad))


class SceneGoalPoser:
    """The photo goal poses of a scene's WPs, wherever the WPs are: one set-up per scene for every path
    (perception on its perceived poses, the lockstep camera, the oracle and the scene's own poses).

    ``params.standoff_m < 0`` means the scene's ``robot.photo_standoff_m`` and ``params.tilt_toward_robot_deg``
    None its ``robot.photo_tilt_deg``; the IK starts from the scene's
    home joints, and the home EE orientation is the yaw preference of the candidates' score."""

    def __init__(self, scene: Scene, params: GoalPoseParams) -> None:
        if params.standoff_m < 0:
            params = replace(params, standoff_m=scene.photo_standoff_m)
        if params.tilt_toward_robot_deg is None:
            params = replace(params, tilt_toward_robot_deg=scene.photo_tilt_deg)
        self.scene = scene
        self.params = params
        self.q_home = np.asarray(scene.robot_home_joints_rad, dtype=float)
        self.R_home = jaco2.fk(self.q_home)[:3, :3]
        self.ik = jaco2_ik(params.ik_max_iter)

    def wp(self, index: int, T_base_wp: FloatArray) -> list[GoalCandidate]:
        """Reachable goal poses (best first) of the scene's WP ``index`` at ``T_base_wp`` (4, 4)."""
        return reachable_goal_poses(T_base_wp, self.scene.workpieces[index].size_m, self.params, self.q_home, self.ik,
                                    self.R_home)

    def all(self, T_base_wps: Sequence[FloatArray] | None = None) -> list[list[GoalCandidate]]:
        """Every WP's, in scene order, at ``T_base_wps`` (default: the scene's own WP poses)."""
        poses = T_base_wps if T_base_wps is not None else [workpiece_pose_matrix(w) for w in self.scene.workpieces]
        if len(poses) != self.scene.n_wp:
            raise ValueError(f"{len(poses)} WP poses for the {self.scene.n_wp} WPs of scene {self.scene.name!r}")
        return [self.wp(i, T) for i, T in enumerate(poses)]


def scene_goal_poses(scene: Scene, params: GoalPoseParams | None = None,
                     T_base_wps: list[FloatArray] | None = None) -> list[list[GoalCandidate]]:
    """Reachable photo goal poses of every WP of a scene, in scene order (each list best first).

    ``params`` default: the defaults with the scene's ``robot.photo_standoff_m``; ``T_base_wps`` replaces
    the scene's WP poses (perceived or randomised ones)."""
    return SceneGoalPoser(scene, params or GoalPoseParams(standoff_m=-1.0)).all(T_base_wps)


def candidate_arrays(cands: Sequence[GoalCandidate]) -> tuple[FloatArray, FloatArray]:
    """(k, 3) positions and (k, 4) quaternions (x, y, z, w) of candidates, for a PoseArray."""
    return (np.array([c.position_m for c in cands], dtype=float).reshape(-1, 3),
            np.array([c.quat_xyzw for c in cands], dtype=float).reshape(-1, 4))


def swung_home_joints(q_home: FloatArray, tilt_deg: float, min_wrist_deg: float = 30.0, attempts: int = 300,
                      seed: int = 0) -> tuple[FloatArray, float]:
    """Home joints for a station whose photo camera is swung ``tilt_deg`` towards the base (``photo_tilt_deg``):
    the home EE position of ``q_home`` with its camera swung the same way, on the other wrist branch (joint 5 of the
    other sign than at ``q_home``: a swing towards the base moves joint 5 towards 0 and past the wrist singularity
    from a straight-down pose, so the swung photo poses lie on that side), at least ``min_wrist_deg`` from the
    singularity, the solution nearest ``q_home`` in joint space. Tries ``tilt_deg`` and then 5 degrees less at a
    time (a swung home near the base is out of reach or near the singularity); returns the joints (rad, continuous
    joints wrapped to [-pi, pi)) and the home's swing (deg). Deterministic (``seed``); ValueError if none qualifies."""
    q_home = np.asarray(q_home, dtype=float)
    T_home = jaco2.fk(q_home)
    side = math.copysign(1.0, _wrap(float(q_home[4])))
    rng = np.random.default_rng(seed)
    seeds = [q_home + rng.normal(0.0, 1.5, 6) for _ in range(attempts)]
    cont = jaco2.JACO2.continuous
    tilt = float(tilt_deg)
    while tilt > 0.0:
        T = T_home.copy()
        T[:3, :3] = toward_robot(T_home[:3, 3], tilt) @ T_home[:3, :3]
        found = []
        for s0 in seeds:
            q, ok = jaco2.ik(T, s0)
            q = np.where(cont, [_wrap(float(a)) for a in q], q)
            if ok and q[4] * side <= -math.radians(min_wrist_deg):
                found.append(q)
        if found:
            dist = [float(np.linalg.norm([_wrap(float(a)) for a in q - q_home])) for q in found]
            return found[int(np.argmin(dist))], tilt
        tilt -= 5.0
    raise ValueError(f"no home with the camera swung towards the base (<= {tilt_deg} deg) on the other wrist branch "
                     f"at least {min_wrist_deg} deg from the singularity")
