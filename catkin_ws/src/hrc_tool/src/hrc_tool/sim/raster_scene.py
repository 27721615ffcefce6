"""pybullet's visual geometry as ``hrc_tool.sim.raster`` primitives: the fast renderer of a pybullet client.

Shapes are read once with ``getVisualShapeData`` (boxes, spheres, cylinders, capsules, OBJ meshes with the
MTL's ``map_Kd`` texture) and again whenever the number of bodies changes (the station adds forearm bodies
lazily); poses are read every frame: bases with ``getBasePositionAndOrientation`` (the COM frame, turned
into the base frame with the base's local inertial frame), links with ``getLinkStates`` (URDF link frames),
and each visual's local frame on top, as pybullet reports it relative to the link frame.

Not seen by this renderer: a colour or texture changed with ``changeVisualShape`` after the shapes were
read (call ``refresh``), a texture set from a file other than the OBJ's ``map_Kd``, planes
(``GEOM_PLANE``, refused), shadows (the station renders none). Every call passes the client id.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pybullet as p
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray, quat_to_matrix
from hrc_tool.sim.raster import (
    DEFAULT_LIGHTING,
    Box,
    Cylinder,
    Lighting,
    Mesh,
    Primitive,
    RasterCamera,
    Rasteriser,
    Sphere,
    may_be_visible,
)

STILL_FRAMES = 2
"""A body whose link poses were the same in this many consecutive renders joins the cached static layer."""


def _pose(xyz: object, quat_xyzw: object) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.asarray(quat_xyzw, dtype=float))
    T[:3, 3] = np.asarray(xyz, dtype=float)
    return T


@dataclass(frozen=True)
class _ObjMesh:
    vertices: FloatArray              # (n, 3) unscaled
    faces: NDArray[np.int64]          # (m, 3)
    uvs: FloatArray                   # (m, 3, 2)
    texture: NDArray[np.uint8] | None


def _grey_texture(path: Path) -> NDArray[np.uint8]:
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError(f"raster: cannot read texture {path}")
    if image.ndim == 3:
        channels = image[..., :3]
        if not (np.array_equal(channels[..., 0], channels[..., 1]) and np.array_equal(channels[..., 0], channels[..., 2])):
            raise ValueError(f"raster: texture {path} is not grey; the raster draws grey textures (the tags) only")
        image = channels[..., 0]
    return np.ascontiguousarray(image.astype(np.uint8))


def load_obj(path: Path) -> _ObjMesh:
    """Vertices, triangles (polygons fanned), per-corner UVs and the grey ``map_Kd`` texture of an OBJ file."""
    verts: list[list[float]] = []
    tex: list[list[float]] = []
    faces: list[tuple[int, int, int]] = []
    uvs: list[list[list[float]]] = []
    texture_file: Path | None = None
    for line in path.read_text().splitlines():
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            verts.append([float(v) for v in parts[1:4]])
        elif parts[0] == "vt":
            tex.append([float(v) for v in parts[1:3]])
        elif parts[0] == "f":
            corners = [c.split("/") for c in parts[1:]]
            vi = [int(c[0]) - 1 for c in corners]
            ti = [int(c[1]) - 1 if len(c) > 1 and c[1] else -1 for c in corners]
            for k in range(1, len(vi) - 1):
                faces.append((vi[0], vi[k], vi[k + 1]))
                uvs.append([tex[ti[j]] if ti[j] >= 0 else [0.0, 0.0] for j in (0, k, k + 1)])
        elif parts[0] == "mtllib":
            mtl = path.parent / parts[1]
            for mline in mtl.read_text().splitlines() if mtl.exists() else []:
                mparts = mline.split()
                if mparts and mparts[0] == "map_Kd":
                    texture_file = mtl.parent / mparts[-1]
    return _ObjMesh(vertices=np.array(verts, dtype=float), faces=np.array(faces, dtype=np.int64),
                    uvs=np.array(uvs, dtype=float).reshape(-1, 3, 2),
                    texture=None if texture_file is None else _grey_texture(texture_file))


@dataclass(frozen=True)
class _Visual:
    body: int
    link: int                          # -1 = base
    geom: int
    dims: tuple[float, ...]
    T_link_visual: FloatArray
    rgba: tuple[float, float, float, float]
    mesh: _ObjMesh | None


class PybulletRaster:
    """The raster renderer of one pybullet client's visual shapes."""

    def __init__(self, client: int, lighting: Lighting = DEFAULT_LIGHTING):
        self.client = client
        self.rasteriser = Rasteriser(lighting)
        self._meshes: dict[str, _ObjMesh] = {}
        self._visuals: dict[int, list[_Visual]] = {}   # body unique id -> its visual shapes
        self._n_bodies = -1
        self._generation = 0                  # shapes read again -> a new static layer
        self._last_pose: dict[int, bytes] = {}
        self._com_base: dict[int, FloatArray] = {}     # body -> T_com_base (inverse of its local inertial frame)
        self._still: dict[int, int] = {}

    def refresh(self) -> None:
        """Read every body's visual shapes again (after ``changeVisualShape``, say)."""
        self._visuals = {}
        self._com_base = {}
        self._n_bodies = -1
        self._generation += 1
        self._sync_bodies()

    def _sync_bodies(self) -> None:
        """Read the shapes of bodies added since the last call, forget removed ones."""
        c = self.client
        n = p.getNumBodies(physicsClientId=c)
        if n == self._n_bodies:
            return
        bodies = {p.getBodyUniqueId(k, physicsClientId=c) for k in range(n)}
        for body in set(self._visuals) - bodies:
            del self._visuals[body]
            self._com_base.pop(body, None)
        for body in sorted(bodies - set(self._visuals)):
            self._visuals[body] = [self._visual(body, data) for data in p.getVisualShapeData(body, physicsClientId=c)]
        self._n_bodies = n

    def _visual(self, body: int, data: tuple) -> _Visual:  # type: ignore[type-arg]
        _, link, geom, dims, mesh_file, pos, orn, rgba = data[:8]
        if geom == p.GEOM_PLANE:
            raise ValueError(f"raster: body {body} has a GEOM_PLANE visual; use a thin box")
        mesh = None
        if geom == p.GEOM_MESH:
            name = mesh_file.decode() if isinstance(mesh_file, bytes) else str(mesh_file)
            if name not in self._meshes:
                self._meshes[name] = load_obj(Path(name))
            mesh = self._meshes[name]
        return _Visual(body, int(link), int(geom), tuple(float(v) for v in dims), _pose(pos, orn),
                       (float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3])), mesh)

    def _link_poses(self) -> dict[tuple[int, int], FloatArray]:
        c = self.client
        keys: list[tuple[int, int]] = []
        xyz: list[object] = []
        quats: list[object] = []
        for body, visuals in self._visuals.items():
            wanted = {v.link for v in visuals}
            if -1 in wanted:
                pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=c)
                keys.append((body, -1))
                xyz.append(pos)
                quats.append(orn)
            moving = sorted(wanted - {-1})
            if moving:
                states = p.getLinkStates(body, moving, computeForwardKinematics=True, physicsClientId=c)
                for link, state in zip(moving, states, strict=True):
                    keys.append((body, link))
                    xyz.append(state[4])
                    quats.append(state[5])
        if not keys:
            return {}
        T = np.tile(np.eye(4), (len(keys), 1, 1))
        T[:, :3, :3] = quat_to_matrix(np.asarray(quats, dtype=float))
        T[:, :3, 3] = np.asarray(xyz, dtype=float)
        poses = dict(zip(keys, T, strict=True))
        for key in keys:
            if key[1] == -1:
                # pybullet reports a base's COM frame; the visual frames hang off its link frame.
                poses[key] = poses[key] @ self._T_com_base(key[0])
        return poses

    def _T_com_base(self, body: int) -> FloatArray:
        if body not in self._com_base:
            inertial = p.getDynamicsInfo(body, -1, physicsClientId=self.client)
            self._com_base[body] = np.asarray(np.linalg.inv(_pose(inertial[3], inertial[4])), dtype=float)
        return self._com_base[body]

    def primitives(self) -> list[Primitive]:
        """Every visual shape at its current pose (world frame)."""
        return [prim for _, prim in self._placed(self._current_poses())]

    def _current_poses(self) -> dict[tuple[int, int], FloatArray]:
        self._sync_bodies()
        return self._link_poses()

    def _placed(self, poses: dict[tuple[int, int], FloatArray]) -> list[tuple[int, Primitive]]:
        out: list[tuple[int, Primitive]] = []
        for v in (v for visuals in self._visuals.values() for v in visuals):
            if v.rgba[3] == 0.0:
                continue  # TinyRenderer skips invisible shapes too
            T = poses[(v.body, v.link)] @ v.T_link_visual
            prim: Primitive
            if v.geom == p.GEOM_BOX:
                prim = Box(T, (v.dims[0] / 2.0, v.dims[1] / 2.0, v.dims[2] / 2.0), v.rgba)
            elif v.geom == p.GEOM_SPHERE:
                prim = Sphere(T[:3, 3].copy(), v.dims[0], v.rgba)
            elif v.geom in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
                prim = Cylinder(T, radius_m=v.dims[1], length_m=v.dims[0], rgba=v.rgba, capsule=v.geom == p.GEOM_CAPSULE)
            elif v.mesh is not None:
                scale = np.asarray(v.dims[:3], dtype=float)
                prim = Mesh(T, v.mesh.vertices * scale, v.mesh.faces, v.mesh.uvs, v.rgba, v.mesh.texture)
            else:
                continue
            out.append((v.body, prim))
        return out

    def _split_static(self, poses: dict[tuple[int, int], FloatArray]) -> tuple[frozenset[int], tuple[tuple[int, bytes], ...]]:
        """Bodies that have not moved for ``STILL_FRAMES`` renders, and a key of their poses."""
        signature: dict[int, list[bytes]] = {}
        for (body, _link), T in sorted(poses.items()):
            signature.setdefault(body, []).append(T.tobytes())
        still = {}
        for body, parts in signature.items():
            sig = b"".join(parts)
            previous = self._last_pose.get(body)
            still[body] = self._still.get(body, 0) + 1 if previous == sig else 0
            self._last_pose[body] = sig
        self._still = still
        static = frozenset(b for b, n in still.items() if n >= STILL_FRAMES)
        return static, tuple((b, self._last_pose[b]) for b in sorted(static))

    def render(self, cam: RasterCamera, supersample: int = 1, blur_sigma_px: float = 0.0,
               texture_samples: int = 1) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 image of ``cam`` (see ``Rasteriser.render`` for the antialiasing). Bodies that stood
        still for ``STILL_FRAMES`` renders are drawn from a cached layer (the table, the WPs, a waiting arm):
        the image is the same."""
        poses = self._current_poses()
        placed = [(body, prim) for body, prim in self._placed(poses) if may_be_visible(cam, prim)]
        seen = {body for body, _ in placed}
        static_bodies, key = self._split_static({k: T for k, T in poses.items() if k[0] in seen})
        static = [prim for body, prim in placed if body in static_bodies]
        moving = [prim for body, prim in placed if body not in static_bodies]
        return self.rasteriser.render(cam, moving, supersample, blur_sigma_px, static=static,
                                      static_key=(self._generation, key), texture_samples=texture_samples)
