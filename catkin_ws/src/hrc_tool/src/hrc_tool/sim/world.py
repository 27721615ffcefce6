"""The station's pybullet world: table, tagged WPs, the JACO2, a posable human hand and forearm,
renders of the fixed world camera and of the EE camera, ground truth.

Frames: the pybullet world frame *is* ``robot_base`` (REP 103, z up, table top at the scene's
``table.top_z_m``, robot base on it at the origin). Camera frames are optical (x right, y down,
z forward). ``T_a_b`` maps coordinates in frame b into frame a.

The arm is kinematic: joints are set with ``resetJointState`` (no dynamics step), which is exactly
what a velocity-controlled arm with a good low-level controller looks like at 100 Hz. Every
pybullet call passes this world's own client id.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray

from hrc_common.geometry import FloatArray, matrix_to_quat, quat_to_matrix
from hrc_common.scene import Camera, Scene, Workpiece
from hrc_tool.sim.render import (
    DEFAULT_RENDER_OPTIONS,
    BoxSpec,
    CameraRenderer,
    CameraSpec,
    RenderOptions,
    T_world_camera_from_view,
    T_world_tag,
    add_box,
    add_tag_quad,
    intrinsics,
    view_matrix,
)
from hrc_tool.sim.urdf import urdf_text

EE_LINK = 6       # pybullet link index of ee_link (= its joint index)
CAMERA_LINK = 7   # camera_link (optical frame of the EE camera)
LINK_NAMES = tuple(f"jaco2_link_{i}" for i in range(1, 7)) + ("ee_link", "camera_link")
HIDDEN_XYZ = (0.0, 0.0, -10.0)  # parking place of the human bodies when no skeleton is known
WP_RGBA = (0.55, 0.45, 0.35, 1.0)
TABLE_RGBA = (0.85, 0.85, 0.82, 1.0)
SKIN_RGBA = (0.93, 0.76, 0.62, 1.0)
SLEEVE_RGBA = (0.2, 0.35, 0.6, 1.0)


def _xyz(v: FloatArray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True)
class Frame:
    """One rendered image: ``rgb`` (H, W, 3) uint8, ``K`` (3, 3) OpenCV intrinsics, camera pose."""

    rgb: NDArray[np.uint8]
    K: FloatArray
    T_world_camera: FloatArray


def camera_spec(camera: Camera, near_m: float = 0.05, far_m: float = 5.0) -> CameraSpec:
    """The renderer's camera for a scene camera (same intrinsics convention as hrc_perception)."""
    return CameraSpec(width=camera.width, height=camera.height, fov_y_deg=camera.vfov_deg,
                      eye_m=_xyz(camera.position_m), target_m=_xyz(camera.target_m),
                      near_m=near_m, far_m=far_m)


def optical_camera_spec(T_world_optical: FloatArray, width: int, height: int, fov_y_deg: float,
                        near_m: float = 0.01, far_m: float = 3.0) -> CameraSpec:
    """Camera looking along the optical z axis of ``T_world_optical`` with image y down (up = -y)."""
    eye = T_world_optical[:3, 3]
    return CameraSpec(width=width, height=height, fov_y_deg=fov_y_deg, eye_m=_xyz(eye),
                      target_m=_xyz(eye + T_world_optical[:3, 2]),
                      up=_xyz(-T_world_optical[:3, 1]), near_m=near_m, far_m=far_m)


def wp_box(wp: Workpiece) -> BoxSpec:
    return BoxSpec(center_xyz_m=_xyz(wp.position_m), size_xyz_m=_xyz(wp.size_m),
                   yaw_rad=wp.yaw_rad, tag_id=wp.tag_id, tag_size_m=wp.tag_size_m, rgba=WP_RGBA)


def _pose_matrix(xyz: ArrayLike, quat: ArrayLike) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(quat, dtype=float))
    T[:3, 3] = xyz
    return T


class StationWorld:
    """A pybullet client (DIRECT, or GUI with ``gui=True``) holding one scene. Use as a context manager.

    ``render_options`` say how camera images are made (renderer, antialiasing; ``render.RenderOptions``);
    the default is the raster (``hrc_tool.sim.raster``), ~10x faster than TinyRenderer with the same tag
    corners (``tests/unit/sim/test_raster.py``).
    """

    def __init__(self, scene: Scene, cache_dir: Path, gui: bool = False, tag_px_per_cell: int = 16,
                 render_options: RenderOptions = DEFAULT_RENDER_OPTIONS):
        self.scene = scene
        self.cache_dir = Path(cache_dir)
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        self._ee_bodies: list[tuple[int, FloatArray]] = []   # bodies carried by the EE, with T_ee_body
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise RuntimeError("pybullet could not connect (GUI needs a display)")
        try:
            if gui:
                p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=self.client)
            self._build(tag_px_per_cell)
            self.renderer = CameraRenderer(self.client, render_options)
        except Exception:
            self.close()
            raise

    # --- construction ----------------------------------------------------------------------------

    def _build(self, tag_px_per_cell: int) -> None:
        s = self.scene
        table_h = s.table_size_m[2]
        add_box(self.client, [s.table_center_xy_m[0], s.table_center_xy_m[1], s.table_top_z_m - table_h / 2.0],
                s.table_size_m, 0.0, TABLE_RGBA)
        self.wp_bodies = []
        self.tag_bodies = []
        self._T_wp = []           # current T_base_wp of each WP (moved by set_wp_pose)
        self._wp_tops: FloatArray | None = None   # wp_top_positions of _T_wp, None after a move
        self._T_wp_quad = []      # the tag quad body's frame in its WP's frame (fixed)
        for wp in s.workpieces:
            self.wp_bodies.append(add_box(self.client, wp.position_m, wp.size_m, wp.yaw_rad, WP_RGBA))
            self.tag_bodies.append(add_tag_quad(self.client, wp_box(wp), self.cache_dir, tag_px_per_cell))
            T_wp = _pose_matrix(wp.position_m, wp.quaternion)
            quad = p.getBasePositionAndOrientation(self.tag_bodies[-1], physicsClientId=self.client)
            self._T_wp.append(T_wp)
            self._T_wp_quad.append(np.linalg.inv(T_wp) @ _pose_matrix(quad[0], quad[1]))
        urdf = self.cache_dir / "jaco2.urdf"
        text = urdf_text()
        if not urdf.exists() or urdf.read_text() != text:
            urdf.write_text(text)
        self.robot = p.loadURDF(str(urdf), [0.0, 0.0, 0.0], useFixedBase=True, physicsClientId=self.client)
        self.n_joints = 6
        self.hand_radius_m = 0.045
        self.forearm_radius_m = 0.035
        hand = p.createVisualShape(p.GEOM_SPHERE, radius=self.hand_radius_m, rgbaColor=SKIN_RGBA,
                                   specularColor=[0, 0, 0], physicsClientId=self.client)
        self.hand_body = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=hand, basePosition=HIDDEN_XYZ,
                                           physicsClientId=self.client)
        self._forearm_shapes: dict[int, int] = {}
        self.forearm_body = -1
        self._forearm_length_cm = -1
        self.set_joints(s.robot_home_joints_rad)

    # --- ground truth ----------------------------------------------------------------------------

    def T_world_tag(self, wp: Workpiece) -> FloatArray:
        """Tag frame (hrc_perception.tags convention) of a WP: on its top face, lifted by TAG_LIFT_M."""
        return T_world_tag(wp_box(wp))

    def wp_poses(self) -> tuple[FloatArray, FloatArray]:
        """Ground-truth WP centres (n, 3) and orientations (n, 4) in robot_base, scene order (where
        ``set_wp_pose`` put them; the scene's layout until then)."""
        return (np.array([T[:3, 3] for T in self._T_wp]),
                np.array([matrix_to_quat(T[:3, :3]) for T in self._T_wp]))

    def wp_top_positions(self) -> FloatArray:
        """Ground-truth centres (n, 3) of the WPs' top faces in robot_base (where the photo looks).
        Kept until ``set_wp_pose`` moves a WP (the robot action asks every step)."""
        if self._wp_tops is None:
            self._wp_tops = np.array([T[:3, 3] + T[:3, 2] * float(w.size_m[2]) / 2.0
                                      for T, w in zip(self._T_wp, self.scene.workpieces, strict=True)])
        return self._wp_tops.copy()

    def wp_pose(self, i: int) -> FloatArray:
        """Ground-truth ``T_base_wp`` (4, 4) of WP ``i``."""
        return self._T_wp[i].copy()

    def set_wp_pose(self, i: int, T_base_wp: FloatArray) -> None:
        """Put WP ``i`` (box and tag) at ``T_base_wp`` (a WP moved by a person: ``hrc_tool.sim.wp_motion``)."""
        T = np.asarray(T_base_wp, dtype=float)
        if np.array_equal(T, self._T_wp[i]):
            return
        self._T_wp[i] = T.copy()
        self._wp_tops = None
        for body, T_body in ((self.wp_bodies[i], T), (self.tag_bodies[i], T @ self._T_wp_quad[i])):
            p.resetBasePositionAndOrientation(body, _xyz(T_body[:3, 3]), [float(v) for v in matrix_to_quat(T_body[:3, :3])],
                                              physicsClientId=self.client)

    def T_world_tag_of(self, i: int) -> FloatArray:
        """Tag frame of WP ``i`` at its current (possibly moved) pose."""
        wp = self.scene.workpieces[i]
        return self._T_wp[i] @ np.linalg.inv(_pose_matrix(wp.position_m, wp.quaternion)) @ self.T_world_tag(wp)

    # --- arm -------------------------------------------------------------------------------------

    def set_joints(self, q: FloatArray) -> None:
        for j in range(self.n_joints):
            p.resetJointState(self.robot, j, float(q[j]), 0.0, physicsClientId=self.client)
        self._q = np.array(q, dtype=float)
        if self._ee_bodies:
            T_ee = self.ee_pose()
            for body, T_ee_body in self._ee_bodies:
                T = T_ee @ T_ee_body
                p.resetBasePositionAndOrientation(body, _xyz(T[:3, 3]), [float(v) for v in matrix_to_quat(T[:3, :3])],
                                                  physicsClientId=self.client)

    def attach_to_ee(self, bodies: list[int], T_ee_bodies: list[FloatArray]) -> None:
        """Carry visual bodies (base frame at ``T_ee_body``) with the EE, e.g. a calibration target."""
        self._ee_bodies.extend((b, np.asarray(T, dtype=float)) for b, T in zip(bodies, T_ee_bodies, strict=True))
        self.set_joints(self._q)

    @property
    def joints(self) -> FloatArray:
        return self._q.copy()

    def link_pose(self, link: int) -> FloatArray:
        """``T_base_link`` of a URDF link frame (not its COM frame), 4x4."""
        state = p.getLinkState(self.robot, link, computeForwardKinematics=True, physicsClientId=self.client)
        return _pose_matrix(state[4], state[5])

    def ee_pose(self) -> FloatArray:
        """``T_base_ee`` (ee_link = EE camera optical frame), 4x4."""
        return self.link_pose(EE_LINK)

    def link_poses(self) -> dict[str, FloatArray]:
        """``T_base_link`` of every arm link frame, by URDF link name."""
        return {name: self.link_pose(i) for i, name in enumerate(LINK_NAMES)}

    def jacobian(self, q: FloatArray) -> FloatArray:
        """Geometric Jacobian of the ee_link origin (v then w, robot_base), shape (6, 6), from pybullet."""
        zeros = [0.0] * self.n_joints
        lin, ang = p.calculateJacobian(self.robot, EE_LINK, [0.0, 0.0, 0.0], [float(v) for v in q], zeros, zeros,
                                       physicsClientId=self.client)
        return np.vstack([np.asarray(lin), np.asarray(ang)])

    # --- human -----------------------------------------------------------------------------------

    def set_human(self, hand_xyz: FloatArray | None, elbow_xyz: FloatArray | None = None) -> None:
        """Pose the hand sphere at ``hand_xyz`` and the forearm capsule from ``elbow_xyz`` to the hand
        (robot_base, m); None hides them."""
        if hand_xyz is None or not np.all(np.isfinite(hand_xyz)):
            p.resetBasePositionAndOrientation(self.hand_body, HIDDEN_XYZ, (0, 0, 0, 1), physicsClientId=self.client)
            self._place_forearm(None, None)
            return
        p.resetBasePositionAndOrientation(self.hand_body, [float(v) for v in hand_xyz], (0, 0, 0, 1),
                                          physicsClientId=self.client)
        ok = elbow_xyz is not None and np.all(np.isfinite(elbow_xyz))
        self._place_forearm(np.asarray(elbow_xyz, dtype=float) if ok else None, np.asarray(hand_xyz, dtype=float))

    def _place_forearm(self, elbow: FloatArray | None, hand: FloatArray | None) -> None:
        if elbow is None or hand is None or np.linalg.norm(hand - elbow) < 0.02:
            if self.forearm_body >= 0:
                p.resetBasePositionAndOrientation(self.forearm_body, HIDDEN_XYZ, (0, 0, 0, 1), physicsClientId=self.client)
            return
        axis = hand - elbow
        length_cm = max(2, int(round(float(np.linalg.norm(axis)) * 100)))
        if length_cm != self._forearm_length_cm:
            # Visual shapes cannot be resized: keep one body per length (cm) and swap it in.
            if self.forearm_body >= 0:
                p.resetBasePositionAndOrientation(self.forearm_body, HIDDEN_XYZ, (0, 0, 0, 1), physicsClientId=self.client)
            if length_cm not in self._forearm_shapes:
                vis = p.createVisualShape(p.GEOM_CAPSULE, radius=self.forearm_radius_m, length=length_cm / 100.0,
                                          rgbaColor=SLEEVE_RGBA, specularColor=[0, 0, 0], physicsClientId=self.client)
                self._forearm_shapes[length_cm] = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis,
                                                                    basePosition=HIDDEN_XYZ, physicsClientId=self.client)
            self.forearm_body = self._forearm_shapes[length_cm]
            self._forearm_length_cm = length_cm
        z = axis / np.linalg.norm(axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        x = np.cross(helper, z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        p.resetBasePositionAndOrientation(self.forearm_body, [float(v) for v in (elbow + hand) / 2.0],
                                          [float(v) for v in matrix_to_quat(R)], physicsClientId=self.client)

    # --- rendering -------------------------------------------------------------------------------

    def render(self, camera: CameraSpec, options: RenderOptions | None = None) -> Frame:
        """Image of ``camera`` (with this world's ``render_options`` unless ``options`` are given); its
        intrinsics are exactly ``K`` with either renderer."""
        rgb, view = self.renderer.render(camera, options)
        return Frame(rgb=rgb, K=intrinsics(camera), T_world_camera=T_world_camera_from_view(view))

    def world_camera_pose(self) -> FloatArray:
        """``T_base_camera`` of the fixed world camera's optical frame (ground truth), 4x4."""
        return T_world_camera_from_view(view_matrix(camera_spec(self.scene.camera)))

    def render_world_camera(self) -> Frame:
        return self.render(camera_spec(self.scene.camera))

    def render_ee_camera(self, width: int, height: int, fov_y_deg: float) -> Frame:
        return self.render(optical_camera_spec(self.link_pose(CAMERA_LINK), width, height, fov_y_deg))

    # --- lifetime --------------------------------------------------------------------------------

    def close(self) -> None:
        if self.client >= 0 and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = -1

    def __enter__(self) -> StationWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

