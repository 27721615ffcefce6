"""A small z-buffered rasteriser of boxes, spheres, cylinders, capsules and textured triangles: the fast
world camera (``hrc_tool.sim.raster_scene`` feeds it pybullet's geometry). numpy and OpenCV only.

Every surface is sampled exactly at the pixel centres, as TinyRenderer does with the compensated projection
of ``hrc_tool.sim.render``: pixel (u, v) sees the ray through ``K^-1 (u, v, 1)`` (OpenCV convention, pixel
centres at integers), a pixel is covered when its centre lies inside (edges inclusive), and texels are looked
up nearest, perspective-correct. So tag corners land where the pinhole model puts them, to float precision.
With ``texture_samples`` n > 1 a textured pixel averages the nearest texels at n x n points spread over its
area (perspective-correct each): a sensor integrates a tag's cells over its pixels, while point sampling
aliases a small, foreshortened tag into a pattern no detector decodes. Only textured pixels pay (the tags:
a few thousand of the frame's ~900k), and geometry edges stay point-sampled (``supersample`` smooths those).

How it is fast in numpy: planar faces are parameterised by a homography, ``(s', t', w') = M^-1 (u, v, 1)``
with ``w' = 1/z``, so a face is a set of affine half-planes (its edges, and the near and far planes) turned
into one pixel span per row, and its inverse depth is affine in (u, v); curved surfaces are intersected with
the pixel rays in closed form over their screen bounding box. Shading is deferred: the depth pass writes an
inverse-depth buffer, an 8-bit item id and an 8-bit shade; one lookup table turns ids into colours at the end
and only the bounding boxes of shaded items are multiplied by their shade.

Lighting is TinyRenderer's (pybullet 3.2.7, ``TinyRenderer.cpp``): per channel
``int((ka + kd max(0, n.l) + ks max(0, r_z)^2) * c)`` with ka 0.6, kd 0.35, ks 0.05, ``r`` the reflected light
direction, ``r_z`` its *world* z component (sic), ``c = int(255 * rgba)``; no shadows. Flat faces match it
exactly; curved surfaces differ along their silhouettes and by a level or so in colour, because TinyRenderer
draws them as coarse meshes with interpolated normals.

Frames: ``world`` is the scene's world frame; ``camera`` the optical frame (x right, y down, z forward).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray

BACKGROUND_RGB = (255, 255, 255)
"""TinyRenderer's clear colour."""
MAX_ITEMS = 255
"""Drawn items per frame (faces, triangles, curved surfaces): the id buffer is 8-bit, id 0 is the background."""


@dataclass(frozen=True)
class Lighting:
    """TinyRenderer's directional light; ``direction_world`` points towards the light (normalised here)."""

    direction_world: tuple[float, float, float] = (0.3, -0.5, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.35
    specular: float = 0.05
    shininess: float = 2.0

    def unit_direction(self) -> FloatArray:
        d = np.asarray(self.direction_world, dtype=float)
        out: FloatArray = d / np.linalg.norm(d)
        return out


DEFAULT_LIGHTING = Lighting()


@dataclass(frozen=True)
class RasterCamera:
    """Pinhole camera: ``K`` (3, 3) OpenCV intrinsics, ``T_camera_world`` (4, 4), image size in px and clip
    distances along the optical axis, m."""

    K: FloatArray
    T_camera_world: FloatArray
    width: int
    height: int
    near_m: float = 0.05
    far_m: float = 5.0

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not 0.0 < self.near_m < self.far_m:
            raise ValueError(f"need 0 < near_m < far_m, got {self.near_m}, {self.far_m}")

    def scaled(self, factor: int) -> RasterCamera:
        """The same camera with ``factor`` x more pixels per axis, each small pixel exactly covering a
        ``factor`` x ``factor`` block (pixel centres at integers in both)."""
        K = self.K.copy()
        K[0, 0] *= factor
        K[1, 1] *= factor
        K[0, 2] = factor * K[0, 2] + (factor - 1) / 2.0
        K[1, 2] = factor * K[1, 2] + (factor - 1) / 2.0
        return RasterCamera(K, self.T_camera_world, self.width * factor, self.height * factor, self.near_m, self.far_m)


# --- primitives (world frame) -----------------------------------------------------------------------


@dataclass(frozen=True)
class Box:
    """A box centred at ``T_world_box``'s origin, ``half_extents_m`` along its axes."""

    T_world_box: FloatArray
    half_extents_m: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Sphere:
    centre_world_m: FloatArray
    radius_m: float
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Cylinder:
    """A cylinder (flat caps) or, with ``capsule``, a capsule (hemispherical ends centred on the cap
    centres) along the z axis of ``T_world_cylinder``, centred at its origin; ``length_m`` between the caps."""

    T_world_cylinder: FloatArray
    radius_m: float
    length_m: float
    rgba: tuple[float, float, float, float]
    capsule: bool = False


@dataclass(frozen=True)
class Mesh:
    """Triangles: ``vertices_m`` (n, 3) in the mesh frame (scaled), ``faces`` (m, 3) vertex indices,
    counter-clockwise seen from the front (back faces are culled), ``uvs`` (m, 3, 2) texture coordinates per
    face corner (v = 0 at the bottom row, as in OBJ), ``texture`` (h, w) uint8 grey or None."""

    T_world_mesh: FloatArray
    vertices_m: FloatArray
    faces: NDArray[np.int64]
    uvs: FloatArray
    rgba: tuple[float, float, float, float]
    texture: NDArray[np.uint8] | None = None


Primitive = Box | Sphere | Cylinder | Mesh


def bounding_sphere(prim: Primitive) -> tuple[FloatArray, float]:
    """Centre (3,) and radius (m) of a sphere around the primitive, world frame."""
    if isinstance(prim, Box):
        return prim.T_world_box[:3, 3], float(np.linalg.norm(prim.half_extents_m))
    if isinstance(prim, Sphere):
        return np.asarray(prim.centre_world_m, dtype=float), prim.radius_m
    if isinstance(prim, Cylinder):
        half = 0.5 * prim.length_m + (prim.radius_m if prim.capsule else 0.0)
        return prim.T_world_cylinder[:3, 3], math.hypot(half, prim.radius_m)
    lo, hi = prim.vertices_m.min(axis=0), prim.vertices_m.max(axis=0)
    centre = prim.T_world_mesh[:3, :3] @ ((lo + hi) / 2.0) + prim.T_world_mesh[:3, 3]
    return centre, float(np.linalg.norm(hi - lo) / 2.0)


def may_be_visible(cam: RasterCamera, prim: Primitive) -> bool:
    """False when the primitive lies wholly before the near or beyond the far plane, or outside the view."""
    centre, radius = bounding_sphere(prim)
    c = cam.T_camera_world[:3, :3] @ centre + cam.T_camera_world[:3, 3]
    if c[2] + radius < cam.near_m or c[2] - radius > cam.far_m:
        return False
    # The side planes of the view frustum through the image borders (inward normals): x >= x_left z, ...
    K = cam.K
    x_left, x_right = float((-0.5 - K[0, 2]) / K[0, 0]), float((cam.width - 0.5 - K[0, 2]) / K[0, 0])
    y_top, y_bottom = float((-0.5 - K[1, 2]) / K[1, 1]), float((cam.height - 0.5 - K[1, 2]) / K[1, 1])
    x, y, z = float(c[0]), float(c[1]), float(c[2])
    return (x - x_left * z >= -radius * math.hypot(1.0, x_left) and x_right * z - x >= -radius * math.hypot(1.0, x_right)
            and y - y_top * z >= -radius * math.hypot(1.0, y_top) and y_bottom * z - y >= -radius * math.hypot(1.0, y_bottom))


def base_colour(rgba: Sequence[float]) -> NDArray[np.float32]:
    """TinyRenderer's colour before lighting: a white texel times rgba, truncated to 8 bits (rgba as float32)."""
    out: NDArray[np.float32] = np.floor(np.float32(255.0) * np.asarray(rgba[:3], dtype=np.float32)).astype(np.float32)
    return out


# --- the frame buffers --------------------------------------------------------------------------------


@dataclass
class _Frame:
    """Buffers of one render and what has been drawn into them."""

    cam: RasterCamera
    iz: NDArray[np.float32]          # (H, W) 1/z of the nearest surface; 1/far = nothing (far clip)
    ids: NDArray[np.uint8]           # (H, W) item id, 0 = background
    shade: NDArray[np.uint8]         # (H, W) shade of curved and textured items (255 = none)
    u_px: NDArray[np.float32]        # (W,) pixel-centre column coordinates
    v_px: NDArray[np.float32]        # (H,) pixel-centre row coordinates
    x_n: NDArray[np.float32]         # (W,) normalised ray x = (u - cx) / fx
    y_n: NDArray[np.float32]         # (H,) normalised ray y = (v - cy) / fy
    light_camera: FloatArray         # (3,) towards the light
    up_camera: FloatArray            # (3,) world +z
    lighting: Lighting
    scratch_f: NDArray[np.float32]   # (H * W,) scratch for the large planar faces
    scratch_a: NDArray[np.bool_]     # (H * W,)
    scratch_b: NDArray[np.bool_]     # (H * W,)
    palette: list[tuple[int, int, int]] = field(default_factory=lambda: [BACKGROUND_RGB])
    shaded_rects: list[tuple[int, int, int, int]] = field(default_factory=list)
    drawn_rects: list[tuple[int, int, int, int]] = field(default_factory=list)   # of every item
    texture_samples: int = 1         # texel samples per pixel and axis (1 = the nearest texel at the centre)

    def shaded_under(self, rect: tuple[int, int, int, int]) -> bool:
        """Whether a shaded item has been drawn in the half-open ``rect`` (r0, r1, c0, c1)."""
        return any(a[0] < rect[1] and rect[0] < a[1] and a[2] < rect[3] and rect[2] < a[3] for a in self.shaded_rects)

    def new_item(self, rgb: Sequence[float] | NDArray[np.float32], shaded: bool, rect: tuple[int, int, int, int] | None = None) -> int:
        if len(self.palette) > MAX_ITEMS:
            raise ValueError(f"more than {MAX_ITEMS} visible items in one frame: the raster's id buffer is 8-bit")
        self.palette.append((int(rgb[0]), int(rgb[1]), int(rgb[2])))
        if rect is not None:
            self.drawn_rects.append(rect)
            if shaded:
                self.shaded_rects.append(rect)
        return len(self.palette) - 1

    def shade_factor(self, normals_camera: NDArray[np.float32]) -> NDArray[np.float32]:
        """TinyRenderer's lighting factor per unit normal (..., 3), camera frame."""
        lt = self.lighting
        l_c = self.light_camera.astype(np.float32)
        up = self.up_camera.astype(np.float32)
        n_l = normals_camera @ l_c
        r_z = 2.0 * n_l * (normals_camera @ up) - np.float32(l_c @ up)
        spec = np.maximum(r_z, 0.0) ** np.float32(lt.shininess)
        out: NDArray[np.float32] = (np.float32(lt.ambient) + np.float32(lt.diffuse) * np.maximum(n_l, 0.0)
                                    + np.float32(lt.specular) * spec).astype(np.float32)
        return out

    def flat_colour(self, normal_camera: FloatArray, colour: NDArray[np.float32]) -> NDArray[np.float32]:
        """Exactly TinyRenderer's colour of a flat face (same float32 operations in the same order)."""
        lt = self.lighting
        n = normal_camera.astype(np.float32)
        l_c = self.light_camera.astype(np.float32)
        up = self.up_camera.astype(np.float32)
        n_l = np.float32(n @ l_c)
        r_z = np.float32(2.0) * n_l * np.float32(n @ up) - np.float32(l_c @ up)
        spec = np.float32(max(float(r_z), 0.0) ** lt.shininess)
        light = np.float32(lt.diffuse) * np.float32(max(float(n_l), 0.0)) + np.float32(lt.specular) * spec
        value = np.float32(lt.ambient) * colour + light * colour
        out: NDArray[np.float32] = np.minimum(np.floor(value), 255.0).astype(np.float32)
        return out


# --- half-plane spans ------------------------------------------------------------------------------------


def _spans(planes: FloatArray, v_px: NDArray[np.float32], width: int, rows: tuple[float, float] | None = None
           ) -> tuple[int, int, FloatArray, FloatArray] | None:
    """Rows r0..r1 and per-row column bounds [L, R] (inclusive, float) of the pixel centres (u, v) with
    ``a u + b v + c >= 0`` for every row (a, b, c) of ``planes`` (k, 3); None when no pixel qualifies.
    ``rows`` (v_min, v_max), when known, only saves work."""
    first, last = 0, len(v_px) - 1
    if rows is not None:
        first, last = max(first, math.ceil(rows[0])), min(last, math.floor(rows[1]))
        if last < first:
            return None
    v = v_px[first:last + 1].astype(float)
    a = planes[:, :1]
    g = planes[:, 1:2] * v[None, :] + planes[:, 2:3]            # (k, rows): a u + g >= 0
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = -g / a
    lo = np.maximum(np.max(np.where(a > 1e-12, bound, 0.0), axis=0), 0.0)
    hi = np.minimum(np.min(np.where(a < -1e-12, bound, width - 1.0), axis=0), width - 1.0)
    hi[np.any((np.abs(a) <= 1e-12) & (g < 0.0), axis=0)] = -1.0
    valid = np.flatnonzero(np.ceil(lo) <= np.floor(hi))
    if valid.size == 0:
        return None
    k0, k1 = int(valid[0]), int(valid[-1])
    return first + k0, first + k1, lo[k0:k1 + 1], hi[k0:k1 + 1]


# --- planar parts -----------------------------------------------------------------------------------------


def _draw_parallelogram(fr: _Frame, p0: FloatArray, e1: FloatArray, e2: FloatArray, rgb: NDArray[np.float32],
                        triangle: bool = False, texture: NDArray[np.uint8] | None = None,
                        uv: FloatArray | None = None) -> None:
    """The face ``p0 + s e1 + t e2`` (camera frame, m) for s, t in [0, 1] (``triangle``: s + t <= 1).
    The caller culls back faces. With ``texture``, ``uv`` (3, 2) are the texture coordinates at p0, p0 + e1,
    p0 + e2 and the shade buffer takes the nearest texel (grey 0-255) over ``rgb``."""
    M = fr.cam.K @ np.column_stack([e1, e2, p0])
    if abs(np.linalg.det(M)) < 1e-12 * max(1.0, float(np.abs(M).max()) ** 3):
        return  # seen edge-on
    # M (s, t, 1) = K X for X = p0 + s e1 + t e2, and K X = z (u, v, 1): so M^-1 (u, v, 1) = (s, t, 1) / z.
    S, T, Wv = np.linalg.inv(M)
    planes = [S, T, Wv - S - T] if triangle else [S, Wv - S, T, Wv - T]
    planes += [Wv - np.array([0.0, 0.0, 1.0 / fr.cam.far_m]), np.array([0.0, 0.0, 1.0 / fr.cam.near_m]) - Wv]
    corners = np.array([p0, p0 + e1, p0 + e2] if triangle else [p0, p0 + e1, p0 + e2, p0 + e1 + e2])
    rows = None
    if np.all(corners[:, 2] >= fr.cam.near_m):
        v_corners = (corners @ fr.cam.K[1]) / corners[:, 2]
        rows = (float(v_corners.min()), float(v_corners.max()))
    span = _spans(np.array(planes), fr.v_px, fr.cam.width, rows)
    if span is None:
        return
    r0, r1, lo, hi = span
    c0 = max(0, int(math.ceil(float(lo.min()))))
    c1 = min(fr.cam.width - 1, int(math.floor(float(hi.max()))))
    if c1 < c0:
        return
    h, w = r1 - r0 + 1, c1 - c0 + 1
    u = fr.u_px[c0:c1 + 1][None, :]
    v = fr.v_px[r0:r1 + 1][:, None]
    # In place in preallocated buffers: a table top covers most of the image, and fresh temporaries of
    # that size cost more in page faults than the arithmetic.
    iz = fr.scratch_f[:h * w].reshape(h, w)
    np.add(np.float32(Wv[0]) * u, np.float32(Wv[1]) * v + np.float32(Wv[2]), out=iz)
    inside = fr.scratch_a[:h * w].reshape(h, w)
    test = fr.scratch_b[:h * w].reshape(h, w)
    np.greater_equal(u, lo.astype(np.float32)[:, None], out=inside)
    np.less_equal(u, hi.astype(np.float32)[:, None], out=test)
    inside &= test
    iz_buf = fr.iz[r0:r1 + 1, c0:c1 + 1]
    np.greater(iz, iz_buf, out=test)
    inside &= test
    rect = (r0, r1 + 1, c0, c1 + 1)
    reset_shade = texture is None and fr.shaded_under(rect)
    item = fr.new_item(rgb, texture is not None, rect)
    np.copyto(iz_buf, iz, where=inside)
    np.copyto(fr.ids[r0:r1 + 1, c0:c1 + 1], np.uint8(item), where=inside)
    shade = fr.shade[r0:r1 + 1, c0:c1 + 1]
    if texture is None or uv is None:
        if reset_shade:
            np.copyto(shade, np.uint8(255), where=inside)
        return
    rr, cc = np.nonzero(inside)
    n = fr.texture_samples
    # Sample offsets inside the pixel (centre only for n = 1). A sample past the face's edge keeps the face's
    # own texture mapping, clamped to the texture's border: a planar quad's two triangles share one mapping.
    offsets = (np.arange(n) + 0.5) / n - 0.5
    acc = np.zeros(rr.size, np.float64)   # n = 1: the one texel itself (rint of an integer is exact)
    th, tw = texture.shape
    for dv in offsets:
        vv = v[rr, 0] + dv
        for du in offsets:
            uu = u[0, cc] + du
            w = Wv[0] * uu + Wv[1] * vv + Wv[2]
            s = (S[0] * uu + S[1] * vv + S[2]) / w
            t = (T[0] * uu + T[1] * vv + T[2]) / w
            tex_u = uv[0, 0] + s * (uv[1, 0] - uv[0, 0]) + t * (uv[2, 0] - uv[0, 0])
            tex_v = uv[0, 1] + s * (uv[1, 1] - uv[0, 1]) + t * (uv[2, 1] - uv[0, 1])
            col = np.clip(np.floor(tex_u * tw), 0, tw - 1).astype(np.intp)
            row = np.clip(np.floor((1.0 - tex_v) * th), 0, th - 1).astype(np.intp)
            acc += texture[row, col]
    shade[rr, cc] = np.rint(acc / (n * n)).astype(np.uint8)


_BOX_FACES = (  # (axis, sign): outward normal sign * e_axis
    (0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0), (2, -1.0),
)


def _draw_box(fr: _Frame, T_camera_box: FloatArray, half: Sequence[float], colour: NDArray[np.float32]) -> None:
    R, t = T_camera_box[:3, :3], T_camera_box[:3, 3]
    h = np.asarray(half, dtype=float)
    for axis, sign in _BOX_FACES:
        n = sign * R[:, axis]
        centre = t + n * h[axis]
        if n @ centre >= 0.0:
            continue  # back face
        a1, a2 = (axis + 1) % 3, (axis + 2) % 3
        e1, e2 = 2.0 * h[a1] * R[:, a1], 2.0 * h[a2] * R[:, a2]
        p0 = centre - 0.5 * (e1 + e2)
        _draw_parallelogram(fr, p0, e1, e2, fr.flat_colour(n, colour))


def _draw_mesh(fr: _Frame, mesh: Mesh, T_camera_mesh: FloatArray) -> None:
    R, t = T_camera_mesh[:3, :3], T_camera_mesh[:3, 3]
    verts = mesh.vertices_m @ R.T + t
    colour = base_colour(mesh.rgba)
    for k, (i0, i1, i2) in enumerate(mesh.faces):
        p0, p1, p2 = verts[i0], verts[i1], verts[i2]
        n = np.cross(p1 - p0, p2 - p0)
        norm = float(np.linalg.norm(n))
        if norm == 0.0 or n @ p0 >= 0.0:
            continue  # degenerate or back face
        n /= norm
        if mesh.texture is None:
            _draw_parallelogram(fr, p0, p1 - p0, p2 - p0, fr.flat_colour(n, colour), triangle=True)
        else:
            # The texel goes to the shade buffer, the lit white (times rgba) to the palette.
            _draw_parallelogram(fr, p0, p1 - p0, p2 - p0, fr.flat_colour(n, colour), triangle=True,
                                texture=mesh.texture, uv=mesh.uvs[k])


# --- curved parts -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Pixels:
    """The pixels a curved part may cover: ``flat`` (N,) indices into the raveled image, their normalised
    ray coordinates ``x``, ``y`` (N,) and the half-open rect (r0, r1, c0, c1) around them."""

    flat: NDArray[np.intp]
    x: NDArray[np.float32]
    y: NDArray[np.float32]
    rect: tuple[int, int, int, int]


def _hull_pixels(fr: _Frame, points_camera: FloatArray) -> _Pixels | None:
    """Pixel centres inside the projection of the convex hull of ``points_camera`` (k, 3), grown by half a
    pixel; every pixel when the hull reaches behind the near plane; None when none is in the image."""
    cam = fr.cam
    z = points_camera[:, 2]
    if np.all(z < cam.near_m) or np.all(z > cam.far_m):
        return None
    if np.any(z < cam.near_m):
        span: tuple[int, int, FloatArray, FloatArray] | None = (
            0, cam.height - 1, np.zeros(cam.height), np.full(cam.height, cam.width - 1.0))
    else:
        uvw = points_camera @ cam.K.T
        uv = uvw[:, :2] / uvw[:, 2:]
        hull = cv2.convexHull(uv.astype(np.float32)).reshape(-1, 2).astype(float)
        if len(hull) < 3:
            return None
        edge = np.empty_like(hull)
        edge[:-1] = hull[1:] - hull[:-1]
        edge[-1] = hull[0] - hull[-1]
        planes = np.empty((len(hull), 3))
        planes[:, 0], planes[:, 1] = -edge[:, 1], edge[:, 0]
        size = np.sqrt(planes[:, 0] ** 2 + planes[:, 1] ** 2)
        size[size == 0.0] = np.inf                               # a repeated vertex: a void plane 0 u + 0 v + 0.5
        planes[:, :2] /= size[:, None]
        planes[:, 2] = -(planes[:, 0] * hull[:, 0] + planes[:, 1] * hull[:, 1])
        centre = hull.sum(axis=0) / len(hull)
        inward = np.where(planes[:, :2] @ centre + planes[:, 2] < 0.0, -1.0, 1.0)
        planes *= inward[:, None]
        planes[:, 2] += 0.5
        span = _spans(planes, fr.v_px, cam.width, (float(hull[:, 1].min()) - 0.5, float(hull[:, 1].max()) + 0.5))
    if span is None:
        return None
    r0, r1, lo, hi = span
    cl = np.ceil(lo).astype(np.intp)
    cr = np.floor(hi).astype(np.intp)
    counts = np.maximum(cr - cl + 1, 0)
    total = int(counts.sum())
    if total == 0:
        return None
    rows = np.repeat(np.arange(r0, r1 + 1, dtype=np.intp), counts)
    starts = np.cumsum(counts) - counts
    cols = np.arange(total, dtype=np.intp) - np.repeat(starts - cl, counts)
    used = counts > 0
    rect = (r0, r1 + 1, int(cl[used].min()), int(cr[used].max()) + 1)
    return _Pixels(rows * cam.width + cols, fr.x_n[cols], fr.y_n[rows], rect)


def _near_root(a: NDArray[np.float32], b: NDArray[np.float32], c: float) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Smaller root t of a t^2 - 2 b t + c = 0 (a > 0) and where it exists."""
    disc = b * b - a * np.float32(c)
    ok = disc >= 0.0
    t = (b - np.sqrt(np.maximum(disc, 0.0))) / a
    return t, ok


def _write_curved(fr: _Frame, px: _Pixels, t: NDArray[np.float32], hit: NDArray[np.bool_],
                  normals: Callable[[NDArray[np.intp]], NDArray[np.float32]], colour: NDArray[np.float32]) -> None:
    """Depth test and write of a curved surface hit at depth ``t`` (N,) where ``hit``; ``normals(sel)`` gives
    the unit normals (k, 3) at the pixels ``sel`` (indices into ``px``)."""
    cam = fr.cam
    sel = np.flatnonzero(hit & (t >= cam.near_m) & (t <= cam.far_m))
    idx = px.flat[sel]
    iz = np.float32(1.0) / t[sel]
    iz_flat = fr.iz.reshape(-1)
    front = iz > iz_flat[idx]
    if not front.any():
        return
    sel, idx = sel[front], idx[front]
    item = fr.new_item(colour, True, px.rect)
    iz_flat[idx] = iz[front]
    fr.ids.reshape(-1)[idx] = item
    f = fr.shade_factor(normals(sel))
    fr.shade.reshape(-1)[idx] = np.clip(np.rint(f * np.float32(255.0)), 0, 255).astype(np.uint8)


def _sphere_hit(x: NDArray[np.float32], y: NDArray[np.float32], c: FloatArray, r: float
                ) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    a = x * x + y * y + np.float32(1.0)
    b = np.float32(c[0]) * x + np.float32(c[1]) * y + np.float32(c[2])
    return _near_root(a, b, float(c @ c - r * r))


def _radial(px: _Pixels, t: NDArray[np.float32], sel: NDArray[np.intp], centre: FloatArray, r: float) -> NDArray[np.float32]:
    """(t d - centre) / r at the pixels ``sel``: the unit normal of a sphere of radius r."""
    tt = t[sel]
    n = np.stack([tt * px.x[sel] - np.float32(centre[0]), tt * px.y[sel] - np.float32(centre[1]),
                  tt - np.float32(centre[2])], axis=-1)
    out: NDArray[np.float32] = (n / np.float32(r)).astype(np.float32)
    return out


_OCTAGON = np.array([[math.cos(k * math.pi / 4.0), math.sin(k * math.pi / 4.0)] for k in range(8)]) / math.cos(math.pi / 8.0)
"""Vertices of an octagon circumscribing the unit circle."""


def _disc_outline(centre: FloatArray, e1: FloatArray, e2: FloatArray, radius: float) -> FloatArray:
    """(8, 3) vertices of an octagon around the disc (centre, orthonormal in-plane axes e1, e2, radius): its
    hull contains the disc."""
    out: FloatArray = centre + radius * (_OCTAGON[:, :1] * e1 + _OCTAGON[:, 1:] * e2)
    return out


def _normal_basis(n: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors normal to the unit vector n and to each other."""
    e1 = np.array([-n[1], n[0], 0.0]) if abs(n[2]) < 0.9 else np.array([0.0, -n[2], n[1]])
    e1 /= math.sqrt(float(e1 @ e1))
    e2 = np.array([n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2], n[0] * e1[1] - n[1] * e1[0]])
    return e1, e2


def _sphere_outline(c: FloatArray, r: float) -> FloatArray:
    """Points whose projected hull contains the sphere's: an octagon around the tangent cone's circle in the
    plane through the centre normal to the line of sight (a cube around the sphere if the camera is inside)."""
    d = float(np.linalg.norm(c))
    if d <= r * 1.001:
        return c + r * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    e1, e2 = _normal_basis(c / d)
    return _disc_outline(c, e1, e2, r * d / math.sqrt(d * d - r * r))


def _draw_sphere(fr: _Frame, c: FloatArray, r: float, colour: NDArray[np.float32]) -> None:
    px = _hull_pixels(fr, _sphere_outline(c, r))
    if px is None:
        return
    t, hit = _sphere_hit(px.x, px.y, c, r)
    _write_curved(fr, px, t, hit, lambda sel: _radial(px, t, sel, c, r), colour)


def _draw_cylinder(fr: _Frame, T_camera_cyl: FloatArray, r: float, length: float, capsule: bool,
                   colour: NDArray[np.float32]) -> None:
    a = T_camera_cyl[:3, 2]
    mid = T_camera_cyl[:3, 3]
    p0, p1 = mid - 0.5 * length * a, mid + 0.5 * length * a
    # The cylinder is the hull of its cap discs, the capsule of its end spheres.
    e1, e2 = T_camera_cyl[:3, 0], T_camera_cyl[:3, 1]
    outline = np.vstack([_sphere_outline(q, r) if capsule else _disc_outline(q, e1, e2, r) for q in (p0, p1)])
    px = _hull_pixels(fr, outline)
    if px is None:
        return
    x, y = px.x, px.y
    f32 = np.float32
    p0a = float(p0 @ a)
    m = p0 - p0a * a                     # the axis' point closest to the camera centre
    da = f32(a[0]) * x + f32(a[1]) * y + f32(a[2])
    # Side: |t D - m| = r with D = d - (d.a) a, d = (x, y, 1); D.m = d.m because m is normal to a.
    A = np.maximum(x * x + y * y + f32(1.0) - da * da, f32(1e-12))
    B = f32(m[0]) * x + f32(m[1]) * y + f32(m[2])
    t, hit = _near_root(A, B, float(m @ m - r * r))
    hit &= (t * da >= f32(p0a)) & (t * da <= f32(p0a + length))
    t = np.where(hit, t, f32(np.inf))
    part = np.zeros(t.shape, np.int8)    # 0 side, 1 the p0 end, 2 the p1 end
    ends_normal = (-a, a)
    rest = np.flatnonzero(~hit)          # the ends can only show where the side is missed
    xr, yr = x[rest], y[rest]
    t_rest = t[rest]
    for k, q in enumerate((p0, p1)):
        if capsule:
            tq, hq = _sphere_hit(xr, yr, q, r)
            better = hq & (tq < t_rest) & (tq >= fr.cam.near_m)
        else:
            normal = ends_normal[k]
            if normal @ q >= 0.0:
                continue  # this cap faces away
            with np.errstate(divide="ignore", invalid="ignore"):
                tq = f32(normal @ q) / (f32(normal[0]) * xr + f32(normal[1]) * yr + f32(normal[2]))
            dx, dy, dz = tq * xr - f32(q[0]), tq * yr - f32(q[1]), tq - f32(q[2])
            better = (dx * dx + dy * dy + dz * dz <= f32(r * r)) & (tq > 0.0)
        t_rest = np.where(better, tq, t_rest)
        part[rest[better]] = k + 1
    t[rest] = t_rest
    hit[rest] = part[rest] > 0

    def normals(sel: NDArray[np.intp]) -> NDArray[np.float32]:
        which = part[sel]
        tt = t[sel]
        s = tt * da[sel] - f32(p0a)
        axis_point = [f32(p0[i]) + s * f32(a[i]) for i in range(3)]
        n = np.stack([tt * x[sel] - axis_point[0], tt * y[sel] - axis_point[1], tt - axis_point[2]], axis=-1) / f32(r)
        for k, q in enumerate((p0, p1)):
            at_end = which == k + 1
            if at_end.any():
                n[at_end] = _radial(px, t, sel[at_end], q, r) if capsule else ends_normal[k].astype(np.float32)
        out: NDArray[np.float32] = n.astype(np.float32)
        return out

    _write_curved(fr, px, t, hit, normals, colour)


# --- the renderer -------------------------------------------------------------------------------------------


@dataclass
class _Layer:
    """Depth, id and shade buffers of the static primitives of one camera, their palette and their image."""

    key: Hashable
    iz: NDArray[np.float32]
    ids: NDArray[np.uint8]
    shade: NDArray[np.uint8]
    palette: list[tuple[int, int, int]]
    shaded_rects: list[tuple[int, int, int, int]]
    rgb: NDArray[np.uint8]


class Rasteriser:
    """Renders primitives into (H, W, 3) uint8 RGB images. Keeps its buffers between frames of one size.

    ``supersample`` s >= 1 renders s x s samples per pixel and averages them (area filter), and
    ``blur_sigma_px`` > 0 blurs the result with a Gaussian of that sigma (output px): both antialias the
    edges the way a real sensor integrates over its pixels; s = 1 and sigma = 0 sample one point per pixel
    like TinyRenderer.

    ``static`` primitives are drawn like the others, but with a ``static_key`` their depth, id and shade
    buffers are kept and reused while the key, the camera and ``supersample`` stay the same: the caller
    promises that an equal key means equal static primitives. The result is the same image either way.
    """

    def __init__(self, lighting: Lighting = DEFAULT_LIGHTING):
        self.lighting = lighting
        self._buffers: dict[tuple[int, int], tuple[NDArray[np.float32], NDArray[np.uint8], NDArray[np.uint8],
                                                   NDArray[np.uint8], NDArray[np.uint8]]] = {}
        self._scratch: dict[tuple[int, int], tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_]]] = {}
        self._layer: _Layer | None = None

    def render(self, camera: RasterCamera, primitives: Sequence[Primitive], supersample: int = 1,
               blur_sigma_px: float = 0.0, static: Sequence[Primitive] = (), static_key: Hashable | None = None,
               texture_samples: int = 1) -> NDArray[np.uint8]:
        if isinstance(supersample, bool) or not isinstance(supersample, int) or supersample < 1:
            raise ValueError(f"supersample must be an integer >= 1, got {supersample!r}")
        if isinstance(texture_samples, bool) or not isinstance(texture_samples, int) or texture_samples < 1:
            raise ValueError(f"texture_samples must be an integer >= 1, got {texture_samples!r}")
        if not (math.isfinite(blur_sigma_px) and blur_sigma_px >= 0.0):
            raise ValueError(f"blur_sigma_px must be >= 0, got {blur_sigma_px!r}")
        big = camera.scaled(supersample) if supersample > 1 else camera
        key = None if static_key is None else (static_key, supersample, texture_samples, big.width, big.height,
                                                big.near_m, big.far_m, big.K.tobytes(), big.T_camera_world.tobytes())
        layer = self._layer if key is not None and self._layer is not None and self._layer.key == key else None
        fr = self._frame(big, clear=layer is None)
        fr.texture_samples = texture_samples
        if layer is None:
            self._draw(fr, static)
            if key is not None:
                self._layer = layer = _Layer(key, fr.iz.copy(), fr.ids.copy(), fr.shade.copy(), list(fr.palette),
                                             list(fr.shaded_rects), self._resolve(fr))
        else:
            np.copyto(fr.iz, layer.iz)
            np.copyto(fr.ids, layer.ids)
            np.copyto(fr.shade, layer.shade)
            fr.palette, fr.shaded_rects = list(layer.palette), list(layer.shaded_rects)
        fr.drawn_rects = []
        self._draw(fr, primitives)
        rgb = self._resolve(fr, layer.rgb if layer is not None else None)
        if supersample > 1:
            rgb = np.asarray(cv2.resize(rgb, (camera.width, camera.height), interpolation=cv2.INTER_AREA), dtype=np.uint8)
        if blur_sigma_px > 0.0:
            rgb = np.asarray(cv2.GaussianBlur(rgb, (0, 0), blur_sigma_px), dtype=np.uint8)
        return rgb

    def _frame(self, cam: RasterCamera, clear: bool = True) -> _Frame:
        key = (cam.height, cam.width)
        n = cam.height * cam.width
        if key not in self._buffers:
            self._buffers[key] = (np.empty(key, np.float32), np.empty(key, np.uint8), np.empty(key, np.uint8),
                                  np.empty((*key, 3), np.uint8), np.empty((*key, 3), np.uint8))
            self._scratch[key] = (np.empty(n, np.float32), np.empty(n, np.bool_), np.empty(n, np.bool_))
        iz, ids, shade, _, _ = self._buffers[key]
        scratch_f, scratch_a, scratch_b = self._scratch[key]
        if clear:
            iz.fill(np.float32(1.0 / cam.far_m))
            ids.fill(0)
            shade.fill(255)
        u = np.arange(cam.width, dtype=np.float32)
        v = np.arange(cam.height, dtype=np.float32)
        K = cam.K
        R_camera_world = cam.T_camera_world[:3, :3]
        return _Frame(cam=cam, iz=iz, ids=ids, shade=shade, u_px=u, v_px=v,
                      x_n=((u - np.float32(K[0, 2])) / np.float32(K[0, 0])).astype(np.float32),
                      y_n=((v - np.float32(K[1, 2])) / np.float32(K[1, 1])).astype(np.float32),
                      light_camera=R_camera_world @ self.lighting.unit_direction(),
                      up_camera=R_camera_world[:, 2].copy(), lighting=self.lighting,
                      scratch_f=scratch_f, scratch_a=scratch_a, scratch_b=scratch_b)

    @staticmethod
    def _draw(fr: _Frame, primitives: Sequence[Primitive]) -> None:
        T_cw = fr.cam.T_camera_world
        for prim in primitives:
            if isinstance(prim, Box):
                _draw_box(fr, T_cw @ prim.T_world_box, prim.half_extents_m, base_colour(prim.rgba))
            elif isinstance(prim, Sphere):
                c = T_cw[:3, :3] @ np.asarray(prim.centre_world_m, dtype=float) + T_cw[:3, 3]
                _draw_sphere(fr, c, prim.radius_m, base_colour(prim.rgba))
            elif isinstance(prim, Cylinder):
                _draw_cylinder(fr, T_cw @ prim.T_world_cylinder, prim.radius_m, prim.length_m, prim.capsule,
                               base_colour(prim.rgba))
            else:
                _draw_mesh(fr, prim, T_cw @ prim.T_world_mesh)

    def _resolve(self, fr: _Frame, base: NDArray[np.uint8] | None = None) -> NDArray[np.uint8]:
        """Colours from ids (one table lookup), times the shade where shaded items were drawn. With ``base``,
        the image of the static layer, only the rects of the items drawn since are looked up again."""
        _, _, _, ids3, out = self._buffers[(fr.cam.height, fr.cam.width)]
        lut = np.zeros((1, 256, 3), np.uint8)
        lut[0, :len(fr.palette)] = np.array(fr.palette, dtype=np.uint8)
        if base is None:
            cv2.merge([fr.ids, fr.ids, fr.ids], dst=ids3)
            cv2.LUT(ids3, lut, dst=out)
            rects = fr.shaded_rects
        else:
            np.copyto(out, base)
            rects = fr.drawn_rects
        # A rect's colours are a function of the buffers alone, so overlapping rects need no care.
        for r0, r1, c0, c1 in rects:
            ids = fr.ids[r0:r1, c0:c1]
            sh = fr.shade[r0:r1, c0:c1]
            out[r0:r1, c0:c1] = cv2.multiply(cv2.LUT(cv2.merge([ids, ids, ids]), lut), cv2.merge([sh, sh, sh]),
                                              scale=1.0 / 255.0)
        return out.copy()
