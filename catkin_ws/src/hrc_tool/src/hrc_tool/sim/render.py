"""Camera renders of a pybullet client (TinyRenderer or the raster of ``hrc_tool.sim.raster``), and
tagged-box scenes with exact ground truth for tests and benchmarks.

Frames: ``world`` is the pybullet world (z up); ``camera`` is the camera *optical* frame
(REP 103 optical: z forward, x right, y down), i.e. OpenCV's camera frame; ``tag`` is the frame
documented in ``hrc_perception.tags``. ``T_a_b`` maps coordinates in frame b into frame a.

Every pybullet call passes the client id of a private ``p.DIRECT`` connection; no global client state.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal, cast, get_args

import cv2
import numpy as np
import pybullet as p
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray, rot_z
from hrc_perception.tags import PRINTED_PER_TAG_SIZE, write_tag_quad
from hrc_tool.sim.raster import DEFAULT_LIGHTING, RasterCamera
from hrc_tool.sim.raster_scene import PybulletRaster

TAG_LIFT_M = 0.0005
"""The tag quad floats this far above the box top (avoids z-fighting); the ground truth includes it."""


@dataclass(frozen=True)
class BoxSpec:
    """A box standing on the table; ``size_xyz_m`` along its own axes, yawed about world z.

    ``center_xyz_m`` is the box centre. With ``tag_id`` set, a tag lies centred on the top face,
    its x axis along the box x axis turned by ``tag_yaw_rad``.
    """

    center_xyz_m: tuple[float, float, float]
    size_xyz_m: tuple[float, float, float] = (0.04, 0.3, 0.07)
    yaw_rad: float = 0.0
    tag_id: int | None = None
    tag_size_m: float = 0.03
    tag_yaw_rad: float = 0.0
    rgba: tuple[float, float, float, float] = (0.55, 0.45, 0.35, 1.0)


@dataclass(frozen=True)
class CameraSpec:
    """Pinhole camera looking from ``eye_m`` at ``target_m``; ``fov_y_deg`` is the vertical FOV."""

    width: int = 1280
    height: int = 720
    fov_y_deg: float = 54.0
    eye_m: tuple[float, float, float] = (0.0, -1.0, 1.0)
    target_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    near_m: float = 0.05
    far_m: float = 5.0


@dataclass(frozen=True)
class Render:
    """One rendered frame. ``rgb`` (H, W, 3) uint8; ``K`` (3, 3) OpenCV intrinsics; ``dist`` (5,) zeros;
    ``T_camera_tag`` tag id -> (4, 4) pose of the tag in the camera optical frame;
    ``T_world_camera`` (4, 4)."""

    rgb: NDArray[np.uint8]
    K: FloatArray
    dist: FloatArray
    T_camera_tag: dict[int, FloatArray]
    T_world_camera: FloatArray
    tag_sizes_m: dict[int, float] = field(default_factory=dict)


def intrinsics(camera: CameraSpec) -> FloatArray:
    """OpenCV camera matrix of pybullet's ``computeProjectionMatrixFOV`` (pixel centres at integers)."""
    fy = camera.height / (2.0 * math.tan(math.radians(camera.fov_y_deg) / 2.0))
    return np.array([[fy, 0.0, camera.width / 2.0 - 0.5], [0.0, fy, camera.height / 2.0 - 0.5], [0.0, 0.0, 1.0]])


RASTER_OFFSET_PX = (0.5, -0.5)
"""Where TinyRenderer puts image content relative to an ideal pinhole camera with the ``intrinsics``
below, in OpenCV pixels (x right, y down): it samples pixel (u, v) at (u - 0.5, v + 0.5), i.e. at a
pixel corner. Measured on renders of large tags (edges fall between the expected pixel columns/rows)."""


def projection_matrix(camera: CameraSpec, client: int, compensate_raster_offset: bool = True) -> tuple[float, ...]:
    """pybullet projection for ``camera``; by default shifted so that renders match ``intrinsics`` exactly
    (undoing ``RASTER_OFFSET_PX``), instead of being off by half a pixel in x and y."""
    proj = list(p.computeProjectionMatrixFOV(fov=camera.fov_y_deg, aspect=camera.width / camera.height,
                                             nearVal=camera.near_m, farVal=camera.far_m, physicsClientId=client))
    if compensate_raster_offset:
        # Column-major: entries 8 and 9 add a multiple of -z to clip x and y, i.e. shift NDC x and y.
        proj[8] += 2.0 * RASTER_OFFSET_PX[0] / camera.width
        proj[9] -= 2.0 * RASTER_OFFSET_PX[1] / camera.height
    return tuple(proj)


def view_matrix(camera: CameraSpec) -> tuple[float, ...]:
    return tuple(
        p.computeViewMatrix(cameraEyePosition=camera.eye_m, cameraTargetPosition=camera.target_m,
                            cameraUpVector=camera.up)
    )


def T_world_camera_from_view(view: Sequence[float]) -> FloatArray:
    """Camera optical frame pose in the world from a column-major pybullet view matrix."""
    T_glcam_world = np.asarray(view, dtype=float).reshape(4, 4).T
    T_camera_world = np.diag([1.0, -1.0, -1.0, 1.0]) @ T_glcam_world
    return np.linalg.inv(T_camera_world)


def T_world_tag(box: BoxSpec) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = rot_z(box.yaw_rad + box.tag_yaw_rad)
    T[:3, 3] = np.array(box.center_xyz_m) + np.array([0.0, 0.0, box.size_xyz_m[2] / 2.0 + TAG_LIFT_M])
    return T


def _quat_xyzw_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


def add_box(client: int, center: Iterable[float], size: Iterable[float], yaw_rad: float,
            rgba: Sequence[float]) -> int:
    """A static visual box (``size`` = full extents, m) yawed about z; returns its body id."""
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[float(v) / 2.0 for v in size], rgbaColor=rgba,
                              specularColor=[0, 0, 0], physicsClientId=client)
    body: int = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis, basePosition=[float(v) for v in center],
                                  baseOrientation=_quat_xyzw_yaw(yaw_rad), physicsClientId=client)
    return body


def add_tag_quad(client: int, box: BoxSpec, cache_dir: Path, px_per_cell: int = 16) -> int:
    """The tag of ``box`` as a textured OBJ quad at ``T_world_tag(box)``: a textured GEOM_BOX shows only a
    magnified part of the texture, and one OBJ file per tag id keeps EGL from reusing the first texture."""
    if box.tag_id is None:
        raise TypeError("add_tag_quad: the box has no tag (tag_id is None)")
    obj, png = write_tag_quad(box.tag_id, cache_dir, px_per_cell)
    printed = box.tag_size_m * PRINTED_PER_TAG_SIZE
    vis = p.createVisualShape(p.GEOM_MESH, fileName=str(obj), meshScale=[printed, printed, 1.0], physicsClientId=client)
    body: int = p.createMultiBody(baseMass=0.0, baseVisualShapeIndex=vis, basePosition=T_world_tag(box)[:3, 3].tolist(),
                                  baseOrientation=_quat_xyzw_yaw(box.yaw_rad + box.tag_yaw_rad), physicsClientId=client)
    tex = p.loadTexture(str(png), physicsClientId=client)
    p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], specularColor=[0, 0, 0],
                        physicsClientId=client)
    return body


def render_rgb(client: int, camera: CameraSpec) -> tuple[NDArray[np.uint8], tuple[float, ...]]:
    """TinyRenderer (H, W, 3) uint8 image of ``camera`` with intrinsics exactly ``intrinsics(camera)``,
    and the view matrix used."""
    view = view_matrix(camera)
    _, _, rgba, _, _ = p.getCameraImage(camera.width, camera.height, viewMatrix=view,
                                        projectionMatrix=projection_matrix(camera, client),
                                        renderer=p.ER_TINY_RENDERER, shadow=0,
                                        lightDirection=list(DEFAULT_LIGHTING.direction_world), physicsClientId=client)
    rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)[..., :3])
    return rgb, view


RendererName = Literal["tiny", "raster"]
RENDERER_NAMES: tuple[str, ...] = get_args(RendererName)


@dataclass(frozen=True)
class RenderOptions:
    """How a camera image is made.

    ``renderer``: ``raster`` (``hrc_tool.sim.raster``, ~10x faster) or ``tiny`` (pybullet's TinyRenderer);
    both sample one point per pixel centre with the same intrinsics. ``supersample`` s >= 1 renders s x s
    samples per pixel and area-averages them; ``blur_sigma_px`` > 0 blurs with a Gaussian of that sigma in
    output pixels: antialiasing, as a real sensor integrates over its pixels (cost: s^2, ~2 ms per blur
    at 1280x720). ``texture_samples`` n >= 1 (raster only; TinyRenderer always takes the nearest texel) averages
    n x n texel samples over each textured pixel: a tag's cells integrated over the pixels, as a sensor does, at
    the cost of the tag pixels alone. With 1 (point-sampled, as TinyRenderer) 2 of 15 randomised Table 1
    layouts left a far tag aliased past decoding at the arm's home pose (never detected in a whole session);
    with 4 all 15 decode (2026-12-16).
    """

    renderer: RendererName = "raster"
    supersample: int = 1
    blur_sigma_px: float = 0.0
    texture_samples: int = 4

    def __post_init__(self) -> None:
        if self.renderer not in RENDERER_NAMES:
            raise ValueError(f"renderer must be one of {', '.join(RENDERER_NAMES)}, got {self.renderer!r}")
        if isinstance(self.supersample, bool) or not isinstance(self.supersample, int) or self.supersample < 1:
            raise ValueError(f"supersample must be an integer >= 1, got {self.supersample!r}")
        if (isinstance(self.blur_sigma_px, bool) or not isinstance(self.blur_sigma_px, int | float)
                or not math.isfinite(self.blur_sigma_px) or self.blur_sigma_px < 0.0):
            raise ValueError(f"blur_sigma_px must be a number >= 0, got {self.blur_sigma_px!r}")
        if (isinstance(self.texture_samples, bool) or not isinstance(self.texture_samples, int)
                or self.texture_samples < 1):
            raise ValueError(f"texture_samples must be an integer >= 1, got {self.texture_samples!r}")


DEFAULT_RENDER_OPTIONS = RenderOptions()


def raster_camera(camera: CameraSpec) -> tuple[RasterCamera, tuple[float, ...]]:
    """The raster's camera for ``camera`` (exactly ``intrinsics(camera)`` and the view matrix's pose),
    and that view matrix."""
    view = view_matrix(camera)
    T_camera_world = np.asarray(np.linalg.inv(T_world_camera_from_view(view)), dtype=float)
    return RasterCamera(intrinsics(camera), T_camera_world, camera.width, camera.height, camera.near_m, camera.far_m), view


class CameraRenderer:
    """Images of one pybullet client's cameras with either renderer (the raster keeps state between
    frames: its buffers and the layer of bodies that stand still)."""

    def __init__(self, client: int, options: RenderOptions = DEFAULT_RENDER_OPTIONS):
        self.client = client
        self.options = options
        self._raster: PybulletRaster | None = None

    def render(self, camera: CameraSpec, options: RenderOptions | None = None) -> tuple[NDArray[np.uint8], tuple[float, ...]]:
        """(H, W, 3) uint8 image of ``camera``, intrinsics exactly ``intrinsics(camera)``, and the view matrix."""
        opt = self.options if options is None else options
        if opt.renderer == "raster":
            if self._raster is None:
                self._raster = PybulletRaster(self.client)
            cam, view = raster_camera(camera)
            return self._raster.render(cam, opt.supersample, opt.blur_sigma_px, opt.texture_samples), view
        s = opt.supersample
        rgb, view = render_rgb(self.client, replace(camera, width=camera.width * s, height=camera.height * s))
        if s > 1:
            # cv2's stubs type the result as MatLike; resizing a uint8 image gives uint8.
            rgb = cast(NDArray[np.uint8], cv2.resize(rgb, (camera.width, camera.height), interpolation=cv2.INTER_AREA))
        if opt.blur_sigma_px > 0.0:
            rgb = cast(NDArray[np.uint8], cv2.GaussianBlur(rgb, (0, 0), opt.blur_sigma_px))
        return np.ascontiguousarray(rgb), view


class TagScene:
    """A private DIRECT pybullet client holding a table, boxes and tag quads. Use as a context manager."""

    def __init__(self, boxes: Sequence[BoxSpec], cache_dir: Path, table: bool = True, px_per_cell: int = 16):
        self.boxes = tuple(boxes)
        ids = [b.tag_id for b in self.boxes if b.tag_id is not None]
        if len(ids) != len(set(ids)):
            raise ValueError(f"duplicate tag ids in scene: {ids}")
        self.cache_dir = Path(cache_dir)
        self.px_per_cell = px_per_cell
        self.client = p.connect(p.DIRECT)
        self.renderer = CameraRenderer(self.client)
        try:
            if table:
                add_box(self.client, (0.0, 0.0, -0.01), (3.0, 3.0, 0.02), 0.0, (0.85, 0.85, 0.82, 1.0))
            for box in self.boxes:
                add_box(self.client, box.center_xyz_m, box.size_xyz_m, box.yaw_rad, box.rgba)
                if box.tag_id is not None:
                    add_tag_quad(self.client, box, self.cache_dir, self.px_per_cell)
        except Exception:
            self.close()
            raise

    def render(self, camera: CameraSpec, supersample: int = 1, renderer: RendererName = "tiny",
               blur_sigma_px: float = 0.0, texture_samples: int = 1) -> Render:
        """Render one frame (``RenderOptions`` explains the arguments). ``supersample`` > 1 anti-aliases
        edges like a real sensor integrating over its pixels; the intrinsics of the result are still exactly
        ``intrinsics(camera)``. TinyRenderer and point-sampled textures by default: the perception figures
        were measured so."""
        rgb, view = self.renderer.render(camera, RenderOptions(renderer, supersample, blur_sigma_px, texture_samples))
        T_world_camera = T_world_camera_from_view(view)
        T_camera_world = np.linalg.inv(T_world_camera)
        T_camera_tag = {b.tag_id: T_camera_world @ T_world_tag(b) for b in self.boxes if b.tag_id is not None}
        sizes = {b.tag_id: b.tag_size_m for b in self.boxes if b.tag_id is not None}
        return Render(rgb=rgb, K=intrinsics(camera), dist=np.zeros(5), T_camera_tag=T_camera_tag,
                      T_world_camera=T_world_camera, tag_sizes_m=sizes)

    def close(self) -> None:
        if self.client >= 0 and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = -1

    def __enter__(self) -> TagScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
