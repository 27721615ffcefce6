"""Workpiece poses in robot_base from tag detections, smoothed over frames (ROS-free core).

Frames: ``base`` = robot_base; ``camera`` = the camera optical frame; ``tag`` = the frame of
``hrc_perception.tags``; ``wp`` = a WP's frame (origin at the box centre, axes along the box edges,
as in the scene file: ``size_m`` = x, y, z extents). Each WP carries one tag, centred on its top face
with the tag x axis along the WP x axis (the convention of ``render.BoxSpec`` with ``tag_yaw_rad=0``):
T_wp_tag = translation (0, 0, size_z / 2 + tag_lift_m).

Two ways to turn a detection into a WP pose (``EstimatorParams.planar_prior``):
- ``planar_prior=True`` (default): the WPs lie on the table, so the tag lies in the horizontal plane
  z = WP top (known from the scene). The four corner rays are intersected with that plane and the
  tag square is fitted to the four points (2-D Procrustes: x, y, yaw). A 0.2 px corner error then
  moves the WP by < 1 mm at 1.5 m, where the free 6-DOF pose moves 5-10 mm along the viewing ray,
  and the 6-DOF pose's rare 60-80 degree flips of small tags (IPPE ambiguity) cannot happen. If the
  fitted square does not match the tag's size (RMS misfit > ``plane_misfit_m``: the WP is not lying
  on the table, e.g. held up by the human), the 6-DOF pose is used for that frame.
- ``planar_prior=False``: T_base_wp = T_base_camera @ T_camera_tag @ T_tag_wp (full 6-DOF).

Smoothing (WPs stand still between moves): per WP, the last ``window`` accepted measurements;
the estimate is the per-axis median of their positions and the average rotation (principal
eigenvector of sum q q^T) of their quaternions. A measurement farther than ``outlier_m`` /
``outlier_deg`` from the current estimate is rejected. A moved WP: once ``moved_after`` rejected
measurements in a row agree with each other (each within ``rest_m`` / ``rest_deg`` of the newest:
the WP is at rest again), it is taken to have been moved and its history restarts from those
measurements. While it is being carried, consecutive measurements differ by more than that, so no
pose along the way is taken (a WP sliding by less than ``rest_m`` over ``moved_after`` - 1 frame
periods, 7.5 mm/s at 5 Hz, looks at rest and is followed along). Measurements from the free 6-DOF pose (no planar prior, or a
lifted WP) agree within ``outlier_m`` / ``outlier_deg`` instead: their noise along the viewing ray is
several mm.
A WP never seen has no pose at all (``seen`` false); a WP seen before keeps its last estimate and
reports its age (s since the last accepted measurement) and ``stale`` when older than ``stale_after_s``.
``restore`` seeds estimates from before a restart (``restored`` true, no history): the first accepted
measurement replaces such an estimate, and one farther than the outlier limits replaces it after
``moved_after`` in a row, as for a moved WP.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from hrc_common.geometry import FloatArray, matrix_to_quat, quat_angle, quat_to_matrix
from hrc_perception.detector import Detection
from hrc_perception.tags import tag_corners_tag


@dataclass(frozen=True)
class EstimatorParams:
    window: int = 15                  # measurements kept per WP
    outlier_m: float = 0.01           # reject a measurement this far from the estimate, m
    outlier_deg: float = 5.0          # ... or turned this far from it, degrees
    moved_after: int = 3              # this many agreeing rejections in a row: the WP was moved, restart
    rest_m: float = 0.003             # rejected measurements within this of each other: the moved WP is at rest, m
    rest_deg: float = 1.5             # ... and turned at most this from each other, degrees
    planar_prior: bool = True         # WPs lie on the table: fit x, y, yaw in the known tag plane
    plane_misfit_m: float = 0.004     # RMS misfit of the square in the plane above which the prior is dropped, m
    stale_after_s: float = 2.0        # a WP not seen for this long is reported stale, s
    tag_lift_m: float = 0.0           # tag face above the WP top face (sticker thickness), m

    def __post_init__(self) -> None:
        if int(self.window) < 1 or int(self.moved_after) < 1:
            raise ValueError(f"window and moved_after must be >= 1, got {self.window}, {self.moved_after}")
        for name in ("outlier_m", "outlier_deg", "rest_m", "rest_deg", "plane_misfit_m", "stale_after_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if not (isinstance(self.tag_lift_m, int | float) and math.isfinite(self.tag_lift_m)):
            raise ValueError(f"tag_lift_m must be a finite number, got {self.tag_lift_m!r}")


@dataclass(frozen=True)
class WorkpieceModel:
    """What the estimator needs to know about one WP (from the scene file)."""

    name: str
    tag_id: int
    tag_size_m: float
    T_wp_tag: FloatArray          # (4, 4)
    top_z_m: float                # height of the tag face in robot_base when the WP lies on the table


@dataclass(frozen=True)
class WorkpieceState:
    """Estimate for one WP at time ``now``. ``position_m`` (3,) / ``quat_xyzw`` (4,) are None while
    the WP has never been seen; ``age_s`` is inf then."""

    name: str
    tag_id: int
    seen: bool
    position_m: FloatArray | None
    quat_xyzw: FloatArray | None
    age_s: float
    stale: bool
    n_samples: int
    method: str                   # "planar", "6dof", "restored", "nominal" or "" (never seen)
    restored: bool = False        # the pose is the one restored from before a restart (not measured since)
    detected_age_s: float = math.inf   # s since the tag was last detected, accepted or not (inf: never)
    nominal: bool = False         # the pose is the scene file's, assumed for a tag never detected (not measured)

    @property
    def T_base_wp(self) -> FloatArray:
        """(4, 4) pose of the WP in robot_base (only for a WP that has been seen)."""
        if self.position_m is None or self.quat_xyzw is None:
            raise ValueError(f"{self.name}: never seen, no pose")
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(self.quat_xyzw)
        T[:3, 3] = self.position_m
        return T


def models_from_scene(scene: Any, tag_lift_m: float = 0.0) -> list[WorkpieceModel]:
    """WP models in scene order from an ``hrc_common.scene.Scene`` (duck-typed)."""
    models = []
    for wp in scene.workpieces:
        T = np.eye(4)
        T[2, 3] = float(wp.size_m[2]) / 2.0 + tag_lift_m
        models.append(WorkpieceModel(name=str(wp.name), tag_id=int(wp.tag_id), tag_size_m=float(wp.tag_size_m),
                                     T_wp_tag=T, top_z_m=float(wp.position_m[2]) + T[2, 3]))
    return models


def quat_angle_deg(q_a: FloatArray, q_b: FloatArray) -> float:
    return math.degrees(float(quat_angle(q_a, q_b)))


def average_quat(quats: FloatArray) -> FloatArray:
    """Average rotation of (n, 4) unit quaternions: principal eigenvector of sum q q^T (sign-free)."""
    w, v = np.linalg.eigh(quats.T @ quats)
    q = v[:, int(np.argmax(w))]
    return -q if q[3] < 0 else q


def planar_tag_pose(corners_px: FloatArray, tag_size_m: float, plane_z_m: float, K: FloatArray, dist: FloatArray,
                    T_base_camera: FloatArray) -> tuple[FloatArray | None, float]:
    """(T_base_tag, RMS misfit m) for a tag lying face up in the plane z = ``plane_z_m`` of the base
    frame, from its (4, 2) corners (package order, OpenCV pixels). None if a corner ray misses the plane."""
    norm = cv2.undistortPoints(np.asarray(corners_px, dtype=np.float64).reshape(-1, 1, 2), K, dist).reshape(-1, 2)
    rays = np.column_stack([norm, np.ones(4)]) @ T_base_camera[:3, :3].T
    origin = T_base_camera[:3, 3]
    if np.any(np.abs(rays[:, 2]) < 1e-9):
        return None, math.inf
    s = (plane_z_m - origin[2]) / rays[:, 2]
    if np.any(s <= 0.0):
        return None, math.inf
    pts = origin + s[:, None] * rays                       # (4, 3) corners in the base frame
    model = tag_corners_tag(tag_size_m)[:, :2]
    # 2-D Procrustes (rotation + translation, no scale) of the model square onto the points.
    mc, pc = model.mean(axis=0), pts[:, :2].mean(axis=0)
    H = (model - mc).T @ (pts[:, :2] - pc)
    yaw = math.atan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1])
    c, si = math.cos(yaw), math.sin(yaw)
    R2 = np.array([[c, -si], [si, c]])
    t2 = pc - R2 @ mc
    misfit = float(np.sqrt(np.mean(np.sum((model @ R2.T + t2 - pts[:, :2]) ** 2, axis=1))))
    T = np.eye(4)
    T[:2, :2] = R2
    T[:2, 3] = t2
    T[2, 3] = plane_z_m
    return T, misfit


class WorkpieceEstimator:
    """Tag detections -> smoothed WP poses in robot_base, in scene order."""

    def __init__(self, models: Sequence[WorkpieceModel], params: EstimatorParams | None = None):
        if not models:
            raise ValueError("no workpieces")
        ids = [m.tag_id for m in models]
        if len(set(ids)) != len(ids):
            raise ValueError(f"duplicate tag ids {ids}")
        self.models = tuple(models)
        params = EstimatorParams() if params is None else params
        self.params = params
        self._index = {m.tag_id: i for i, m in enumerate(self.models)}
        self._T_tag_wp = [np.linalg.inv(m.T_wp_tag) for m in self.models]
        n = len(self.models)
        self._pos: list[deque[FloatArray]] = [deque(maxlen=int(params.window)) for _ in range(n)]
        self._quat: list[deque[FloatArray]] = [deque(maxlen=int(params.window)) for _ in range(n)]
        self._last_seen: list[float | None] = [None] * n
        self._last_detected: list[float | None] = [None] * n
        self._restored = [False] * n
        self._nominal = [False] * n
        self._rejected = [0] * n
        # The rejected measurements in a row that agree with the newest one: (position, quat, method).
        self._candidates: list[list[tuple[FloatArray, FloatArray, str]]] = [[] for _ in range(n)]
        self._method = [""] * n
        self._estimate: list[tuple[FloatArray, FloatArray] | None] = [None] * n

    @property
    def tag_ids(self) -> frozenset[int]:
        return frozenset(self._index)

    def tag_sizes_m(self) -> dict[int, float]:
        return {m.tag_id: m.tag_size_m for m in self.models}

    def measure(self, det: Detection, K: FloatArray, dist: FloatArray,
                T_base_camera: FloatArray) -> tuple[int, FloatArray, str] | None:
        """(WP index, T_base_wp (4, 4), method) for one detection, or None for a tag of no WP."""
        i = self._index.get(det.id)
        if i is None:
            return None
        model = self.models[i]
        if self.params.planar_prior:
            T_base_tag, misfit = planar_tag_pose(det.corners_px, model.tag_size_m, model.top_z_m, K, dist, T_base_camera)
            if T_base_tag is not None and misfit <= self.params.plane_misfit_m:
                return i, T_base_tag @ self._T_tag_wp[i], "planar"
        return i, T_base_camera @ det.T_camera_tag @ self._T_tag_wp[i], "6dof"

    def update(self, now: float, detections: Iterable[Detection], K: FloatArray, dist: FloatArray | None,
               T_base_camera: FloatArray) -> list[WorkpieceState]:
        """Add one frame's detections (any order, unknown ids ignored); returns the states at ``now``."""
        d = np.zeros(0) if dist is None else np.asarray(dist, dtype=float)
        for det in detections:
            m = self.measure(det, K, d, T_base_camera)
            if m is not None:
                self._add(now, *m)
        return self.states(now)

    def restore(self, i: int, position_m: FloatArray, quat_xyzw: FloatArray, last_seen_s: float) -> None:
        """Seed WP ``i`` with a pose from before a restart, last accepted at ``last_seen_s`` (same clock
        as ``now``). Only for a WP without an estimate; its history stays empty (n_samples 0)."""
        if self._estimate[i] is not None:
            raise ValueError(f"{self.models[i].name}: already has an estimate, not restoring over it")
        pos, quat = np.asarray(position_m, dtype=float).reshape(3), np.asarray(quat_xyzw, dtype=float).reshape(4)
        norm = float(np.linalg.norm(quat))
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)) and abs(norm - 1.0) < 1e-3
                and math.isfinite(last_seen_s)):
            raise ValueError(f"{self.models[i].name}: invalid restored pose {pos.tolist()} {quat.tolist()} at {last_seen_s}")
        self._estimate[i] = (pos.copy(), quat / norm)
        self._last_seen[i] = float(last_seen_s)
        self._method[i] = "restored"
        self._restored[i] = True

    def assume_nominal(self, i: int, position_m: FloatArray, quat_xyzw: FloatArray, now: float) -> None:
        """Give WP ``i``, never measured, the scene file's pose (a fixture's nominal place) as of ``now``,
        so that the tool can start; the first accepted measurement replaces it outright (no outlier
        test against a pose that was never measured)."""
        if self._estimate[i] is not None:
            raise ValueError(f"{self.models[i].name}: already has an estimate, not assuming the nominal pose over it")
        self.restore(i, position_m, quat_xyzw, now)
        self._method[i] = "nominal"
        self._restored[i] = False
        self._nominal[i] = True

    def last_seen(self, i: int) -> float | None:
        """Time of the last accepted (or restored) measurement of WP ``i``; None if it has none."""
        return self._last_seen[i]

    def _add(self, now: float, i: int, T_base_wp: FloatArray, method: str) -> None:
        pos, quat = T_base_wp[:3, 3].copy(), matrix_to_quat(T_base_wp[:3, :3])
        self._last_detected[i] = now
        if self._nominal[i]:
            self._estimate[i], self._nominal[i] = None, False
        est = self._estimate[i]
        accepted = [(pos, quat, method)]
        if est is not None:
            far = np.linalg.norm(pos - est[0]) > self.params.outlier_m or quat_angle_deg(quat, est[1]) > self.params.outlier_deg
            if far:
                self._rejected[i] += 1
                p = self.params
                lim_m, lim_deg = (p.rest_m, p.rest_deg) if method == "planar" else (p.outlier_m, p.outlier_deg)
                agree = [c for c in self._candidates[i] if c[2] == "planar" or method != "planar"]
                agree = [c for c in agree if np.linalg.norm(c[0] - pos) <= lim_m and quat_angle_deg(c[1], quat) <= lim_deg]
                self._candidates[i] = [*agree, (pos, quat, method)][-int(p.moved_after):]
                if len(self._candidates[i]) < p.moved_after:
                    return
                accepted = self._candidates[i]
                self._pos[i].clear()
                self._quat[i].clear()
        self._rejected[i] = 0
        self._candidates[i] = []
        for a_pos, a_quat, _ in accepted:
            if self._quat[i] and float(np.dot(a_quat, self._quat[i][0])) < 0.0:
                a_quat = -a_quat
            self._pos[i].append(a_pos)
            self._quat[i].append(a_quat)
        self._last_seen[i] = now
        self._method[i] = accepted[-1][2]
        self._restored[i] = False
        self._estimate[i] = (np.median(np.array(self._pos[i]), axis=0), average_quat(np.array(self._quat[i])))

    def states(self, now: float) -> list[WorkpieceState]:
        out = []
        for i, m in enumerate(self.models):
            est, seen_at = self._estimate[i], self._last_seen[i]
            if est is None or seen_at is None:
                out.append(WorkpieceState(m.name, m.tag_id, False, None, None, math.inf, True, 0, ""))
                continue
            age = max(0.0, now - seen_at)
            det_at = self._last_detected[i]
            out.append(WorkpieceState(m.name, m.tag_id, True, est[0].copy(), est[1].copy(), age,
                                      age > self.params.stale_after_s, len(self._pos[i]), self._method[i],
                                      self._restored[i], math.inf if det_at is None else max(0.0, now - det_at),
                                      self._nominal[i]))
        return out

    def all_seen(self) -> bool:
        return all(e is not None for e in self._estimate)


@dataclass
class PublishGate:
    """When the latched /workpieces/poses is (re)published: never before every WP has been seen once
    (no made-up poses), then whenever an estimate moves more than ``republish_m`` or turns more than
    ``republish_deg`` from what was last published."""

    republish_m: float
    republish_deg: float
    published: list[tuple[FloatArray, FloatArray]] | None = None

    @staticmethod
    def never_seen(states: Sequence[WorkpieceState]) -> list[str]:
        return [s.name for s in states if not s.seen]

    def should_publish(self, states: Sequence[WorkpieceState]) -> bool:
        """True (and remembered as published) when the poses of ``states`` are to be published now."""
        if self.never_seen(states):
            return False
        poses: list[tuple[FloatArray, FloatArray]] = []
        for s in states:
            assert s.position_m is not None and s.quat_xyzw is not None  # every state is seen here: it has a pose
            poses.append((s.position_m, s.quat_xyzw))
        if self.published is not None and not any(
                np.linalg.norm(pos - p) > self.republish_m or quat_angle_deg(quat, q) > self.republish_deg
                for (pos, quat), (p, q) in zip(poses, self.published, strict=True)):
            return False
        self.published = [(pos.copy(), quat.copy()) for pos, quat in poses]
        return True
