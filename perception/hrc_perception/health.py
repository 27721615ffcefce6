"""Why a WP is stale: what a real deployment can tell from its own inputs (ROS-free core).

A WP is stale when no measurement of it was accepted for ``stale_after_s``. The causes, checked in
this order over the window (now - ``stale_after_s``, now]:

- ``no frames``: no camera image arrived at all in the window (camera or driver down, topic remapped).
- ``frames refused``: images arrived, none was usable (bad encoding/size/CameraInfo: see last_error).
- ``frames too slow``: fewer than ``min_frames`` images were processed in the window: too few looks
  to blame the scene (camera rate too low, or the node cannot keep up and drops frames). Within the
  first window after the first image (a node just started) the count asked for is scaled down.
- ``outside the image``: the WP's last pose puts its tag (partly) outside the image or behind the
  camera (WP moved out of view, or wrong extrinsics).
- ``too small in the image``: the tag's last pose projects it with a shortest side below
  ``min_tag_side_px`` (too far or too steep to decode: 2 px per cell).
- ``detected but rejected (moved?)``: the tag was detected, but every measurement was rejected as an
  outlier against the kept estimate (the WP is being moved or held up; after ``moved_after``
  rejections in a row the estimator takes the new place).
- ``occluded by the arm`` / ``occluded by the human``: not detected, and the sight line from the camera
  centre to one of the tag's corners (its last pose) passes within ``arm_radius_m`` of a link of the arm
  (segments between its joint frames, from the joint states and the arm's kinematics) or within
  ``human_radius_m`` of a forearm or hand of the tracked skeleton (elbow-to-hand segments), as known no
  more than ``occluder_max_age_s`` ago (older data is not used: then the causes below). Any one corner
  hidden is enough: a tag with a corner covered does not decode. The arm is checked first.
- ``not detected (occluded or blurred?)``: the tag should be in the image, other tags were detected
  in the window, this one not: something stands between it and the camera (an arm, a hand), or the
  view of it is degraded (motion blur, glare, too steep).
- ``no tag detected at all (all occluded, camera blocked or dark?)``: the tag should be in the
  image, but no tag at all was detected in the window.

Sim ground truth (which body covers the tag) is not used here: it is not available on a real camera.
The occluders are what a real deployment knows: the arm's joint states and the body tracker's skeleton,
given as segments in robot_base (``Occluders``) by the caller (the node turns /joint_states and
/human/skeleton into them).

``stale_causes`` gives the cause of every WP of a status (``NOMINAL`` for a stale WP on the scene
file's pose). ``STATION_EVENTS`` are the causes a working station makes as the human and the arm
move (a tag hidden for a while, a WP held up or moved): information, not a warning; the others ask
the user to look at the camera or the scene.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrc_common.distance import segment_distances
from hrc_common.geometry import FloatArray
from hrc_perception.detector import project_points
from hrc_perception.tags import tag_corners_tag
from hrc_perception.workpieces import WorkpieceModel, WorkpieceState

NO_FRAMES = "no frames"
FRAMES_REFUSED = "frames refused"
FRAMES_TOO_SLOW = "frames too slow"
OUTSIDE_IMAGE = "outside the image"
TOO_SMALL = "too small in the image"
REJECTED = "detected but rejected (moved?)"
OCCLUDED_ARM = "occluded by the arm"
OCCLUDED_HUMAN = "occluded by the human"
NOT_DETECTED = "not detected (occluded or blurred?)"
NO_TAGS = "no tag detected at all (all occluded, camera blocked or dark?)"
CAUSES = (NO_FRAMES, FRAMES_REFUSED, FRAMES_TOO_SLOW, OUTSIDE_IMAGE, TOO_SMALL, REJECTED, OCCLUDED_ARM, OCCLUDED_HUMAN,
          NOT_DETECTED, NO_TAGS)
NOMINAL = "never detected: the scene file's nominal pose is published"   # a stale WP on its nominal fallback
# What happens at a working station as the human and the arm move: a tag hidden for a moment, a WP held up or
# moved. Logged as information; every other cause (no or refused frames, a tag out of view or too small, no
# tag at all, a tag never detected) asks the user to look at the camera or the scene.
STATION_EVENTS = frozenset({OCCLUDED_ARM, OCCLUDED_HUMAN, NOT_DETECTED, REJECTED})


@dataclass(frozen=True)
class HealthParams:
    min_frames: int = 3             # fewer processed frames than this within stale_after_s = "frames too slow"
    image_margin_px: float = 2.0    # a tag corner closer than this to the image border counts as outside, px
    min_tag_side_px: float = 10.0   # a tag whose shortest projected side is below this is "too small", px
    arm_radius_m: float = 0.04      # the arm's links as capsules of this radius about their axes, m (scripts/eval_occlusion)
    human_radius_m: float = 0.06    # the tracked forearms and hands as capsules of this radius, m
    occluder_max_age_s: float = 0.5  # joint states / skeletons older than this are not used, s

    def __post_init__(self) -> None:
        if int(self.min_frames) < 1:
            raise ValueError(f"min_frames must be >= 1, got {self.min_frames!r}")
        for name in ("arm_radius_m", "human_radius_m", "occluder_max_age_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if not (isinstance(self.image_margin_px, int | float) and math.isfinite(self.image_margin_px)
                and self.image_margin_px >= 0):
            raise ValueError(f"image_margin_px must be a number >= 0, got {self.image_margin_px!r}")


def tag_in_image(T_base_wp: FloatArray, T_wp_tag: FloatArray, tag_size_m: float, T_base_camera: FloatArray,
                 K: FloatArray, dist: FloatArray | None, width: int, height: int, margin_px: float = 0.0) -> bool:
    """True if the four corners of the tag of a WP at ``T_base_wp`` are in front of the camera and
    project inside the ``width`` x ``height`` image, at least ``margin_px`` from its border."""
    T_camera_tag = np.linalg.inv(T_base_camera) @ T_base_wp @ T_wp_tag
    corners = tag_corners_tag(tag_size_m)
    z = corners @ T_camera_tag[:3, :3].T[:, 2] + T_camera_tag[2, 3]
    if np.any(z <= 1e-6):
        return False
    px = project_points(T_camera_tag, corners, K, dist)
    m = float(margin_px)
    return bool(np.all((px[:, 0] >= m - 0.5) & (px[:, 0] <= width - 0.5 - m)
                       & (px[:, 1] >= m - 0.5) & (px[:, 1] <= height - 0.5 - m)))


def tag_side_px(T_base_wp: FloatArray, T_wp_tag: FloatArray, tag_size_m: float, T_base_camera: FloatArray,
                K: FloatArray, dist: FloatArray | None) -> float:
    """Shortest side, px, of the tag of a WP at ``T_base_wp`` projected into the image (0 behind the camera)."""
    T_camera_tag = np.linalg.inv(T_base_camera) @ T_base_wp @ T_wp_tag
    corners = tag_corners_tag(tag_size_m)
    if np.any(corners @ T_camera_tag[:3, :3].T[:, 2] + T_camera_tag[2, 3] <= 1e-6):
        return 0.0
    px = project_points(T_camera_tag, corners, K, dist)
    return float(np.min(np.linalg.norm(px - np.roll(px, 1, axis=0), axis=1)))


@dataclass(frozen=True)
class Occluders:
    """Bodies that can stand between the camera and a tag: ``segments`` (M, 2, 3) in robot_base, m (a == b:
    a sphere), each a capsule of ``radius_m``, as known at ``stamp_s`` (the caller's clock)."""

    segments: FloatArray
    radius_m: float
    stamp_s: float


def tag_corners_base(T_base_wp: FloatArray, T_wp_tag: FloatArray, tag_size_m: float) -> FloatArray:
    """(4, 3) corners of the tag of a WP at ``T_base_wp``, robot_base."""
    T = T_base_wp @ T_wp_tag
    out: FloatArray = tag_corners_tag(tag_size_m) @ T[:3, :3].T + T[:3, 3]
    return out


def sight_blocked(camera_xyz: FloatArray, points_xyz: FloatArray, occluders: Occluders) -> bool:
    """True if the segment from ``camera_xyz`` (3,) to any of ``points_xyz`` (P, 3) passes within
    ``occluders.radius_m`` of one of its segments (all robot_base, m)."""
    seg = np.asarray(occluders.segments, dtype=float).reshape(-1, 2, 3)
    if seg.shape[0] == 0:
        return False
    pts = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
    cam = np.broadcast_to(np.asarray(camera_xyz, dtype=float), pts.shape)
    d = segment_distances(cam[:, None, :], pts[:, None, :], seg[None, :, 0, :], seg[None, :, 1, :])
    return bool(np.any(d < occluders.radius_m))


def occlusion(now: float, camera_xyz: FloatArray, corners_xyz: FloatArray, arm: Occluders | None,
              human: Occluders | None, max_age_s: float) -> str:
    """``OCCLUDED_ARM``, ``OCCLUDED_HUMAN`` or "" for a tag with ``corners_xyz`` (4, 3) seen from
    ``camera_xyz`` (robot_base), from occluders at most ``max_age_s`` old at ``now`` (older or from the
    future beyond that: unknown, not used)."""
    for occ, cause in ((arm, OCCLUDED_ARM), (human, OCCLUDED_HUMAN)):
        if occ is not None and abs(now - occ.stamp_s) <= max_age_s and sight_blocked(camera_xyz, corners_xyz, occ):
            return cause
    return ""


class FrameLog:
    """Arrival times of camera images and, for the processed ones, which tag ids were detected.
    Keeps ``horizon_s`` of history (at least the stale window)."""

    def __init__(self, horizon_s: float):
        self.horizon_s = float(horizon_s)
        self.first_received: float | None = None
        self._received: deque[float] = deque()
        self._processed: deque[tuple[float, frozenset[int]]] = deque()

    def received(self, t: float) -> None:
        """An image arrived at ``t`` (usable or not)."""
        if self.first_received is None:
            self.first_received = t
        self._received.append(t)
        self._trim(t)

    def processed(self, t: float, detected_ids: frozenset[int] | set[int]) -> None:
        """An image arriving at ``t`` was processed; ``detected_ids``: the tags found in it."""
        self._processed.append((t, frozenset(detected_ids)))
        self._trim(t)

    def _trim(self, now: float) -> None:
        old = now - self.horizon_s
        while self._received and self._received[0] < old:
            self._received.popleft()
        while self._processed and self._processed[0][0] < old:
            self._processed.popleft()

    def n_received(self, since: float) -> int:
        return sum(1 for t in self._received if t > since)

    def processed_since(self, since: float) -> list[frozenset[int]]:
        return [ids for t, ids in self._processed if t > since]

    def last_processed(self) -> float | None:
        return self._processed[-1][0] if self._processed else None


def stale_cause(now: float, window_s: float, log: FrameLog, tag_id: int, in_image: bool,
                detected_age_s: float, min_frames: int, side_px: float = math.inf, min_side_px: float = 0.0,
                occluded: str = "") -> str:
    """The cause (one of ``CAUSES``) why the WP with ``tag_id`` has had no accepted measurement for
    ``window_s``. ``in_image``: its last pose projects inside the image (``tag_in_image``);
    ``detected_age_s``: s since its tag was last detected (accepted or not; inf if never); ``side_px``: its
    shortest projected side (``tag_side_px``), "too small" below ``min_side_px``; ``occluded``: what
    ``occlusion`` says now ("" = nothing known to be in the way)."""
    since = now - window_s
    if log.n_received(since) == 0:
        return NO_FRAMES
    frames = log.processed_since(since)
    if not frames:
        return FRAMES_REFUSED
    assert log.first_received is not None  # an image arrived in the window
    covered = min(1.0, max(0.0, now - log.first_received) / window_s) if window_s > 0 else 1.0
    if len(frames) < max(1, math.floor(int(min_frames) * covered)):
        return FRAMES_TOO_SLOW
    if not in_image:
        return OUTSIDE_IMAGE
    if side_px < min_side_px and not (detected_age_s <= window_s or any(tag_id in ids for ids in frames)):
        return TOO_SMALL
    if detected_age_s <= window_s or any(tag_id in ids for ids in frames):
        return REJECTED
    if occluded:
        return occluded
    if any(ids - {tag_id} for ids in frames):
        return NOT_DETECTED
    return NO_TAGS


@dataclass(frozen=True)
class CameraView:
    """What the diagnosis knows of the camera: its pose ``T_base_camera`` (4, 4) and, once a valid
    CameraInfo arrived, its intrinsics (``K`` (3, 3), ``dist``, image ``width`` x ``height`` px)."""

    T_base_camera: FloatArray
    K: FloatArray | None = None
    dist: FloatArray | None = None
    width: int = 0
    height: int = 0


def stale_causes(now: float, states: Sequence[WorkpieceState], models: Sequence[WorkpieceModel], log: FrameLog,
                 window_s: float, params: HealthParams, camera: CameraView, arm: Occluders | None,
                 human: Occluders | None) -> list[str]:
    """Per WP (scene order): why it is stale (``stale_cause``), ``NOMINAL`` for a stale WP on the
    scene file's pose, "" if it is not stale or never seen. Without intrinsics (``camera.K`` None) a
    tag counts as in the image and large enough: the frame checks decide then."""
    out = []
    for s, model in zip(states, models, strict=True):
        if not (s.seen and s.stale):
            out.append("")
            continue
        if s.nominal:
            out.append(NOMINAL)
            continue
        T_base_wp = s.T_base_wp
        in_image, side = True, math.inf
        if camera.K is not None:
            in_image = tag_in_image(T_base_wp, model.T_wp_tag, model.tag_size_m, camera.T_base_camera, camera.K,
                                    camera.dist, camera.width, camera.height, params.image_margin_px)
            side = tag_side_px(T_base_wp, model.T_wp_tag, model.tag_size_m, camera.T_base_camera, camera.K, camera.dist)
        occluded = occlusion(now, camera.T_base_camera[:3, 3], tag_corners_base(T_base_wp, model.T_wp_tag, model.tag_size_m),
                             arm, human, params.occluder_max_age_s)
        out.append(stale_cause(now, window_s, log, s.tag_id, in_image, s.detected_age_s, params.min_frames, side,
                               params.min_tag_side_px, occluded))
    return out
