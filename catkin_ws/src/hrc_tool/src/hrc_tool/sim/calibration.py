"""The station's hand-eye calibration set-up: a tag board mounted on the EE, a pose set for it, observations.

``board_mount(scene)`` is where the board sits on the EE (``T_ee_board``): 12 cm in front of and 10 cm below the EE
origin, facing the world camera when the arm is at home. ``calibration_poses`` draws EE poses around a spread of
board positions in front of the camera, the board turned by 12-30 deg about random axes (so the motion has
rotations about several axes), keeps those the JACO2's IK reaches within joint limits and whose board is
fully inside the image and facing the camera, and picks a well-spread subset (greedy, largest smallest
rotation between picked poses). Occlusion by the arm is not predicted: an occluded board is simply not
detected and that pose yields no sample.

The pose set uses the scene camera's nominal pose only to aim (a real user aims by eye); the calibration
itself never reads it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet as p

from hrc_calibration.extrinsics import look_at_optical
from hrc_calibration.handeye import HandEyeResult, Residual, SampleSet, rotation_angle_deg, solve, verify
from hrc_calibration.target import BoardPose, TagBoard, board_pose
from hrc_common.geometry import FloatArray, invert_transform, matrix_to_quat
from hrc_common.scene import Scene
from hrc_perception.detector import TagDetector
from hrc_perception.tags import PRINTED_PER_TAG_SIZE, write_tag_quad
from hrc_tool.human.motion import TrackerNoise
from hrc_tool.robot import jaco2
from hrc_tool.sim.world import Frame, StationWorld

BOARD_STANDOFF_M = 0.12
"""Board centre in front of the EE origin, along the board normal (towards the camera) ..."""
BOARD_DROP_M = 0.10
"""... and this far along the EE's z (down at home, away from the wrist), so that the arm stays behind it."""


def board_mount(scene: Scene) -> FloatArray:
    """``T_ee_board``: the board faces the world camera at the arm's home pose, x horizontal."""
    T_home = jaco2.fk(scene.robot_home_joints_rad)
    cam = scene.camera.position_m
    # board z (out of the face) towards the camera; a look-at frame from the camera to the EE has its z
    # pointing away from the camera, so flip z and x (y stays) to keep a right-handed frame.
    L = look_at_optical(cam, T_home[:3, 3])
    R_base_board = L[:3, :3] @ np.diag([-1.0, 1.0, -1.0])
    T_base_board = np.eye(4)
    T_base_board[:3, :3] = R_base_board
    T_base_board[:3, 3] = T_home[:3, 3] + R_base_board[:, 2] * BOARD_STANDOFF_M + T_home[:3, 2] * BOARD_DROP_M
    return np.linalg.inv(T_home) @ T_base_board


def add_board(world: StationWorld, board: TagBoard, px_per_cell: int = 16) -> list[int]:
    """The board's tag quads as bodies of the world (one per tag, base frame = tag frame), parked out of view."""
    bodies = []
    printed = board.tag_size_m * PRINTED_PER_TAG_SIZE
    for tag_id in board.ids:
        obj, png = write_tag_quad(tag_id, world.cache_dir, px_per_cell)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=str(obj), meshScale=[printed, printed, 1.0],
                                  physicsClientId=world.client)
        body = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis, basePosition=[0.0, 0.0, -10.0],
                                 physicsClientId=world.client)
        tex = p.loadTexture(str(png), physicsClientId=world.client)
        p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], specularColor=[0, 0, 0],
                            physicsClientId=world.client)
        bodies.append(body)
    return bodies


def attach_board(world: StationWorld, board: TagBoard, T_ee_board: FloatArray, px_per_cell: int = 16) -> list[int]:
    """Add the board to the world carried by the EE at ``T_ee_board`` (follows ``world.set_joints``)."""
    bodies = add_board(world, board, px_per_cell)
    world.attach_to_ee(bodies, [T_ee_board @ board.T_board_tag(tag_id) for tag_id in board.ids])
    return bodies


def place_board(world: StationWorld, bodies: Sequence[int], board: TagBoard, T_base_board: FloatArray) -> None:
    """Put a free board (``add_board``) at ``T_base_board``."""
    for body, tag_id in zip(bodies, board.ids, strict=True):
        T = T_base_board @ board.T_board_tag(tag_id)
        p.resetBasePositionAndOrientation(body, [float(v) for v in T[:3, 3]],
                                          [float(v) for v in matrix_to_quat(T[:3, :3])], physicsClientId=world.client)


@dataclass(frozen=True)
class CalibrationPose:
    q: FloatArray                # joints, rad
    T_base_ee: FloatArray        # fk(q)


def _in_view(scene: Scene, K: FloatArray, T_camera_base: FloatArray, T_base_board: FloatArray, board: TagBoard,
             margin_px: float, max_view_angle_deg: float) -> bool:
    T_cb = T_camera_base @ T_base_board
    pts = board.outline_board() @ T_cb[:3, :3].T + T_cb[:3, 3]
    if np.any(pts[:, 2] <= 0.1):
        return False
    if np.any((board.outline_board() @ T_base_board[:3, :3].T + T_base_board[:3, 3])[:, 2] < 0.03):
        return False      # (partly) under the table top
    uv = pts[:, :2] / pts[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    w, h = scene.camera.width, scene.camera.height
    if np.any(uv < margin_px) or np.any(uv[:, 0] > w - margin_px) or np.any(uv[:, 1] > h - margin_px):
        return False
    to_camera = -T_cb[:3, 3] / np.linalg.norm(T_cb[:3, 3])
    cos = float(T_cb[:3, 2] @ to_camera)   # board z (in camera coordinates) against the direction to the camera
    return cos > float(np.cos(np.radians(max_view_angle_deg)))


def calibration_poses(scene: Scene, board: TagBoard, T_ee_board: FloatArray, n: int, seed: int = 0,
                      K: FloatArray | None = None, T_base_camera_nominal: FloatArray | None = None,
                      spread_m: tuple[float, float, float] = (0.14, 0.10, 0.10),
                      tilt_deg: tuple[float, float] = (12.0, 30.0), candidates: int = 200) -> list[CalibrationPose]:
    """``n`` well-spread, IK-reachable, in-view EE poses (see the module doc). ``K`` and the nominal camera
    pose default to the scene camera's."""
    from hrc_tool.sim.render import intrinsics
    from hrc_tool.sim.world import camera_spec

    rng = np.random.default_rng(seed)
    K_arr = intrinsics(camera_spec(scene.camera)) if K is None else K
    T_bc = look_at_optical(scene.camera.position_m, scene.camera.target_m) if T_base_camera_nominal is None \
        else T_base_camera_nominal
    T_cb = invert_transform(T_bc)
    q_home = scene.robot_home_joints_rad
    T_home_board = jaco2.fk(q_home) @ T_ee_board
    T_board_ee = np.linalg.inv(T_ee_board)
    found: list[CalibrationPose] = []
    for _ in range(candidates):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.radians(rng.uniform(*tilt_deg))
        T_board = np.eye(4)
        T_board[:3, :3] = cv2.Rodrigues(axis * angle)[0] @ T_home_board[:3, :3]
        T_board[:3, 3] = T_home_board[:3, 3] + rng.uniform(-1.0, 1.0, 3) * np.asarray(spread_m)
        if not _in_view(scene, K_arr, T_cb, T_board, board, margin_px=20.0, max_view_angle_deg=60.0):
            continue
        T_ee = T_board @ T_board_ee
        q, ok = jaco2.ik(T_ee, q_home, pos_tol_m=1e-5, rot_tol_rad=1e-5, max_iter=300)
        if ok and jaco2.within_limits(q):
            found.append(CalibrationPose(q, jaco2.fk(q)))
    if len(found) < n:
        return found
    picked = [found[0]]
    rest = found[1:]
    while len(picked) < n:
        def gap(c: CalibrationPose) -> float:
            return min(rotation_angle_deg(c.T_base_ee[:3, :3].T @ s.T_base_ee[:3, :3])
                       + 100.0 * float(np.linalg.norm(c.T_base_ee[:3, 3] - s.T_base_ee[:3, 3])) for s in picked)
        best = max(range(len(rest)), key=lambda i: gap(rest[i]))
        picked.append(rest.pop(best))
    return picked


def observe(detector: TagDetector, board: TagBoard, frame: Frame) -> BoardPose | None:
    """The board's pose in one world-camera image (None if fewer than ``board.min_tags`` of its tags are seen)."""
    detector.reset_tracking()
    dets = detector.detect(frame.rgb, frame.K)
    return board_pose(board, {d.id: d.corners_px for d in dets}, frame.K)


def board_detector(board: TagBoard, mode: str = "accurate") -> TagDetector:
    return TagDetector(mode, tag_size_m=board.tag_size_m, ids=frozenset(board.ids), track=False)  # type: ignore[arg-type]


ProgressFn = Callable[[int, int, bool], None]
"""Called after each pose: (poses done, poses in all, target seen)."""


def collect(world: StationWorld, detector: TagDetector, board: TagBoard, poses: Sequence[CalibrationPose],
            progress: ProgressFn | None = None) -> tuple[list[FloatArray], list[FloatArray | None]]:
    """Put the arm at each pose, render the world camera, detect the board: (T_base_ee, T_camera_board or None)."""
    robot: list[FloatArray] = []
    camera: list[FloatArray | None] = []
    for k, pose in enumerate(poses):
        world.set_joints(pose.q)
        seen = observe(detector, board, world.render_world_camera())
        robot.append(world.ee_pose())
        camera.append(None if seen is None else seen.T_camera_board)
        if progress is not None:
            progress(k + 1, len(poses), seen is not None)
    return robot, camera


@dataclass(frozen=True)
class StationCalibration:
    """An in-process calibration of the sim station (the real renderer and detector, no ROS)."""

    samples: SampleSet
    result: HandEyeResult
    verification: Residual                # the picked calibration on a fresh pose set
    verification_samples: int
    T_base_camera_true: FloatArray        # the simulator's camera pose, to report the error


def calibrate_in_process(scene: Scene, cache_dir: Path, n: int = 30, n_verify: int = 10, seed: int = 0,
                         board: TagBoard | None = None, progress: ProgressFn | None = None) -> StationCalibration:
    """Drive the sim arm through ``n`` poses, solve, verify on ``n_verify`` fresh poses (seed + 1)."""
    board = board or TagBoard()
    mount = board_mount(scene)
    poses = calibration_poses(scene, board, mount, n, seed=seed)
    fresh = calibration_poses(scene, board, mount, n_verify, seed=seed + 1)
    with StationWorld(scene, cache_dir) as world:
        attach_board(world, board, mount)
        detector = board_detector(board)
        robot, camera = collect(world, detector, board, poses, progress)
        result = solve(robot, camera)
        best = result.best
        assert best.T_base_camera is not None and best.T_ee_target is not None
        v_robot, v_camera = collect(world, detector, board, fresh)
        check = verify(best.T_base_camera, best.T_ee_target, v_robot, v_camera)
        truth = world.world_camera_pose()
    samples = SampleSet(robot, camera, target=board.describe())
    return StationCalibration(samples, result, check, sum(c is not None for c in v_camera), truth)


@dataclass(frozen=True)
class StationCheck:
    """A loaded calibration checked on a fresh pose set of the sim station (nothing solved)."""

    estimated_mount: Residual             # the board's mount estimated from the fresh samples (any set-up)
    known_mount: Residual                 # the sim's exact mount (``board_mount``): where the kinematics put it
    samples: int                          # fresh poses with the board seen
    T_base_camera_true: FloatArray


def check_in_process(scene: Scene, cache_dir: Path, T_base_camera: FloatArray, n_verify: int = 10, seed: int = 1,
                     board: TagBoard | None = None, progress: ProgressFn | None = None) -> StationCheck:
    """Drive the sim arm through ``n_verify`` fresh poses (``seed``) and check ``T_base_camera`` on them."""
    board = board or TagBoard()
    mount = board_mount(scene)
    fresh = calibration_poses(scene, board, mount, n_verify, seed=seed)
    with StationWorld(scene, cache_dir) as world:
        attach_board(world, board, mount)
        robot, camera = collect(world, board_detector(board), board, fresh, progress)
        truth = world.world_camera_pose()
    return StationCheck(verify(T_base_camera, None, robot, camera), verify(T_base_camera, mount, robot, camera),
                        sum(c is not None for c in camera), truth)


# --- intrinsics ------------------------------------------------------------------------------------------

INTRINSICS_BOARD = TagBoard(ids=tuple(range(100, 124)), rows=4, cols=6, tag_size_m=0.06, gap_m=0.015, min_tags=4)
"""A 4 x 6 grid of 60 mm tags (0.45 x 0.30 m printed), ids 100-123, held in front of the camera."""


def intrinsics_board_poses(scene: Scene, board: TagBoard, n: int, seed: int = 0,
                           distance_m: tuple[float, float] = (0.6, 1.3), tilt_deg: float = 40.0) -> list[FloatArray]:
    """``n`` board poses in the world camera's frame (``T_camera_board``): centres spread over the image at
    0.6-1.3 m, the board facing the camera, tilted up to 40 deg about a random in-plane axis and turned about
    its normal at random; every one fully inside the image (20 px margin)."""
    from hrc_tool.sim.render import intrinsics
    from hrc_tool.sim.world import camera_spec

    rng = np.random.default_rng(seed)
    K = intrinsics(camera_spec(scene.camera))
    w, h = scene.camera.width, scene.camera.height
    out: list[FloatArray] = []
    for _ in range(200 * n):
        if len(out) == n:
            break
        depth = rng.uniform(*distance_m)
        u, v = rng.uniform(0.15, 0.85) * w, rng.uniform(0.15, 0.85) * h
        centre = depth * np.linalg.solve(K, [u, v, 1.0])
        spin = cv2.Rodrigues(np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)]))[0]
        a = rng.uniform(0.0, 2.0 * np.pi)
        tilt = cv2.Rodrigues(np.array([np.cos(a), np.sin(a), 0.0]) * np.radians(rng.uniform(5.0, tilt_deg)))[0]
        T = np.eye(4)
        T[:3, :3] = tilt @ np.diag([1.0, -1.0, -1.0]) @ spin     # board z towards the camera, then tilted
        T[:3, 3] = centre
        pts = board.outline_board() @ T[:3, :3].T + T[:3, 3]
        uv = pts[:, :2] / pts[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        if np.all(pts[:, 2] > 0.2) and np.all(uv >= 20.0) and np.all(uv[:, 0] <= w - 20.0) and np.all(uv[:, 1] <= h - 20.0):
            out.append(T)
    return out


def render_intrinsics_views(scene: Scene, cache_dir: Path, n: int = 25, seed: int = 0,
                            board: TagBoard = INTRINSICS_BOARD, progress: ProgressFn | None = None
                            ) -> tuple[list[tuple[FloatArray, FloatArray]], FloatArray]:
    """Board views (object points, image points) of the world camera, and its true K (sim)."""
    views = []
    detector = board_detector(board)
    with StationWorld(scene, cache_dir) as world:
        bodies = add_board(world, board)
        T_base_camera = world.world_camera_pose()
        poses = intrinsics_board_poses(scene, board, n, seed)
        K_true = np.eye(3)
        for k, T_camera_board in enumerate(poses):
            place_board(world, bodies, board, T_base_camera @ T_camera_board)
            frame = world.render_world_camera()
            K_true = frame.K
            detector.reset_tracking()
            dets = detector.detect(frame.rgb, frame.K)
            obj, img, used = board.points({d.id: d.corners_px for d in dets})
            if used >= board.min_tags:
                views.append((obj, img))
            if progress is not None:
                progress(k + 1, len(poses), used >= board.min_tags)
    return views, K_true


# --- skeleton tracker extrinsics -------------------------------------------------------------------------

def tracker_hold_joints(scene: Scene, n: int, seed: int = 0) -> list[tuple[FloatArray, FloatArray]]:
    """``n`` (EE position robot_base, joint goal rad) over the shared workspace, each reachable by the JACO2
    with the home orientation: x 0.35-0.65 m, y -0.35-0.35 m, z 0.10-0.40 m above the table (a volume, not a line)."""
    rng = np.random.default_rng(seed)
    q_home = scene.robot_home_joints_rad
    T = jaco2.fk(q_home)
    out: list[tuple[FloatArray, FloatArray]] = []
    for _ in range(50 * n):
        if len(out) == n:
            break
        T_goal = T.copy()
        T_goal[:3, 3] = rng.uniform([0.35, -0.35, 0.10], [0.65, 0.35, 0.40])
        q, ok = jaco2.ik(T_goal, q_home)
        if ok:
            out.append((jaco2.fk(q)[:3, 3], np.asarray(q, dtype=float)))
    return out


def tracker_hold_positions(scene: Scene, n: int, seed: int = 0) -> list[FloatArray]:
    """The EE positions of ``tracker_hold_joints``."""
    return [p_base for p_base, _ in tracker_hold_joints(scene, n, seed)]


def simulate_tracker_holds(T_base_tracker: FloatArray, ee_positions: Sequence[FloatArray], seed: int = 0,
                           frames: int = 30, noise: TrackerNoise | None = None) -> list[FloatArray]:
    """The tracker's hand positions (tracker frame, (frames, 3) per hold, NaN = dropout) of a hand held at
    each EE position, with the simulated tracker's noise (``hrc_tool.human.motion.TrackerNoise``)."""
    rng = np.random.default_rng(seed)
    noise = noise or TrackerNoise()
    T_tracker_base = invert_transform(T_base_tracker)
    holds = []
    for p_base in ee_positions:
        p_tracker = T_tracker_base[:3, :3] @ p_base + T_tracker_base[:3, 3]
        xyz, delivered = noise.apply(rng, np.repeat(p_tracker[None, :], frames, axis=0))
        xyz[~delivered] = np.nan
        holds.append(xyz)
    return holds


class TrackerOperator:
    """The simulated operator of the tracker calibration, seen through the simulated tracker: once the EE has
    been still (< ``still_m`` per ``tracker frame``) for ``approach_s``, the hand is at the EE tool point; otherwise
    it rests ``rest_offset_m`` (robot_base) away from the EE. ``step`` gives the tracker's hand position
    (tracker frame, with the tracker's noise) or None for a dropped frame."""

    def __init__(self, T_base_tracker: FloatArray, seed: int = 0, approach_s: float = 0.3, still_m: float = 1e-4,
                 rest_offset_m: Sequence[float] = (0.0, 0.3, 0.1), noise: TrackerNoise | None = None) -> None:
        self.T_tracker_base = invert_transform(T_base_tracker)
        self.rng = np.random.default_rng(seed)
        self.noise = noise or TrackerNoise()
        self.approach_s, self.still_m = approach_s, still_m
        self.rest = np.asarray(rest_offset_m, dtype=float)
        self._last: FloatArray | None = None
        self._still_since: float | None = None

    def hand_base(self, t_s: float, ee_base: FloatArray) -> FloatArray:
        """Where the hand is (robot_base, noise-free) at ``t_s`` with the EE at ``ee_base``."""
        ee = np.asarray(ee_base, dtype=float)
        if self._last is None or float(np.linalg.norm(ee - self._last)) > self.still_m:
            self._still_since = t_s
        self._last = ee
        assert self._still_since is not None
        return ee.copy() if t_s - self._still_since >= self.approach_s else ee + self.rest

    def step(self, t_s: float, ee_base: FloatArray) -> FloatArray | None:
        p = self.hand_base(t_s, ee_base)
        p_tracker = self.T_tracker_base[:3, :3] @ p + self.T_tracker_base[:3, 3]
        xyz, delivered = self.noise.apply(self.rng, p_tracker[None, :])
        return xyz[0] if bool(delivered[0]) else None
