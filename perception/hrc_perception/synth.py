"""Synthetic tag images with exact ground truth, independent of pybullet (ROS-free).

Each image is a textured background with ``tags_per_image`` official tag36h11 images warped onto it by
their exact homography (pinhole camera ``K``, no distortion), 4x supersampled and area-averaged, then
degraded like a real sensor: a lighting gradient across the image, Gaussian blur and Gaussian noise.
Every tag is placed at a random distance, faces the camera up to ``max_tilt_deg`` off its viewing
ray, turned by a random yaw about its normal; tags do not overlap and stay inside the image.

The scene of image ``k`` depends only on the seed and ``k``, not on the resolution: the same seed at
1280x720 and 1920x1080 gives the same tags at the same 3-D poses (the field of view is fixed), so
times and accuracies can be compared across resolutions.

Conventions are the package's (``hrc_perception.tags``, ``hrc_perception.detector``): ``T_camera_tag``
is the tag frame in the camera optical frame, ``corners_px`` in the package corner order with (0, 0)
at the centre of the top-left pixel.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray
from hrc_perception.tags import PRINTED_PER_TAG_SIZE, num_tags, tag_corners_tag, tag_image

SUPERSAMPLE = 4
TEXTURE_PX_PER_CELL = 24


@dataclass(frozen=True)
class SynthParams:
    width: int = 1280
    height: int = 720
    hfov_deg: float = 69.0               # horizontal field of view (an RGB-D camera's colour stream), degrees
    tags_per_image: int = 5
    tag_size_m: float = 0.06             # black-square edge, m
    distance_m: tuple[float, float] = (0.5, 1.4)   # camera to tag centre, m
    max_tilt_deg: float = 50.0           # tag normal away from the viewing ray, degrees
    blur_sigma_px: tuple[float, float] = (0.4, 1.2)   # Gaussian blur at 1280 px width (scaled with width), px
    noise_sigma: tuple[float, float] = (1.0, 6.0)     # Gaussian noise, grey levels (0-255)
    light_gain: tuple[float, float] = (0.35, 1.0)     # darkest / brightest gain of the lighting gradient
    edge_margin: float = 0.03            # tags keep this fraction of the width from the image border


@dataclass(frozen=True)
class SynthTag:
    id: int
    tag_size_m: float
    T_camera_tag: FloatArray       # (4, 4)
    corners_px: FloatArray         # (4, 2), package order, pixel-centre convention


@dataclass(frozen=True)
class SynthImage:
    gray: NDArray[np.uint8]
    K: FloatArray
    tags: list[SynthTag]


def camera_matrix(width: int, height: int, hfov_deg: float) -> FloatArray:
    fx = 0.5 * width / math.tan(math.radians(hfov_deg) / 2.0)
    return np.array([[fx, 0.0, (width - 1) / 2.0], [0.0, fx, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def _rot(axis: FloatArray, angle: float) -> FloatArray:
    R, _ = cv2.Rodrigues(np.asarray(axis, dtype=float) * angle)
    return np.asarray(R, dtype=float)


def _tag_pose(rng: np.random.Generator, p: SynthParams) -> FloatArray:
    """A tag pose: its centre on a random ray of the image (normalised coordinates), facing the camera
    within ``max_tilt_deg``. Drawn in normalised coordinates so that it does not depend on the resolution."""
    half_w = math.tan(math.radians(p.hfov_deg) / 2.0) * (1.0 - 2.0 * p.edge_margin - 0.08)
    half_h = half_w * p.height / p.width
    ray = np.array([rng.uniform(-half_w, half_w), rng.uniform(-half_h, half_h), 1.0])
    ray /= np.linalg.norm(ray)
    z = -ray                                       # tag normal towards the camera
    x = np.cross([0.0, 1.0, 0.0], z)               # roughly the image's x axis
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    tilt_axis_angle = rng.uniform(0.0, 2.0 * math.pi)
    # Uniform in cos(tilt) would favour steep tilts less than a real scene; uniform in the angle.
    tilt = math.radians(rng.uniform(0.0, p.max_tilt_deg))
    R = R @ _rot(np.array([math.cos(tilt_axis_angle), math.sin(tilt_axis_angle), 0.0]), tilt)
    R = R @ _rot(np.array([0.0, 0.0, 1.0]), rng.uniform(-math.pi, math.pi))
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = ray * rng.uniform(*p.distance_m)
    return T


def _project(T: FloatArray, pts: FloatArray, K: FloatArray) -> FloatArray:
    cam = pts @ T[:3, :3].T + T[:3, 3]
    uvw = cam @ K.T
    return np.asarray(uvw[:, :2] / uvw[:, 2:3], dtype=float)


def _background(rng: np.random.Generator, w: int, h: int) -> FloatArray:
    """Grey background with texture at several scales (table wood, clutter), values 60-220."""
    bg = np.zeros((h, w))
    for cells, amp in ((4, 50.0), (16, 25.0), (64, 12.0)):
        small = rng.uniform(-1.0, 1.0, (max(2, cells * h // w), cells))
        bg += amp * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    return np.clip(140.0 + bg, 60.0, 220.0)


def _lighting(rng: np.random.Generator, w: int, h: int, p: SynthParams) -> FloatArray:
    """Multiplicative lighting: a linear gradient in a random direction from the dark to the bright gain."""
    a = rng.uniform(0.0, 2.0 * math.pi)
    xs, ys = np.meshgrid(np.linspace(-0.5, 0.5, w), np.linspace(-0.5, 0.5, h) * h / w)
    s = xs * math.cos(a) + ys * math.sin(a)
    s = (s - s.min()) / max(1e-9, float(np.ptp(s)))
    lo = rng.uniform(p.light_gain[0], 0.7)
    return np.asarray(lo + (p.light_gain[1] - lo) * s, dtype=float)


def _overlaps(box: FloatArray, boxes: list[FloatArray], gap: float) -> bool:
    return any(box[0] < b[2] + gap and b[0] < box[2] + gap and box[1] < b[3] + gap and b[1] < box[3] + gap
               for b in boxes)


def synth_image(seed: int, index: int, params: SynthParams | None = None) -> SynthImage:
    """Image ``index`` of the set of ``seed`` (see the module docstring)."""
    p = SynthParams() if params is None else params
    w, h, s = p.width, p.height, SUPERSAMPLE
    K = camera_matrix(w, h, p.hfov_deg)
    rng = np.random.default_rng([seed, index])          # the scene: independent of the resolution
    printed = p.tag_size_m * PRINTED_PER_TAG_SIZE
    poses: list[tuple[int, FloatArray]] = []
    boxes: list[FloatArray] = []
    ids = rng.permutation(num_tags())
    for _ in range(200):
        if len(poses) == p.tags_per_image:
            break
        T = _tag_pose(rng, p)
        outline = _project(T, tag_corners_tag(printed), K) / w       # normalised by the width
        box = np.array([*outline.min(axis=0), *outline.max(axis=0)])
        m = p.edge_margin
        if box[0] < m or box[1] < m * h / w or box[2] > 1.0 - m or box[3] > (1.0 - m) * h / w:
            continue
        if _overlaps(box, boxes, 0.01):
            continue
        boxes.append(box)
        poses.append((int(ids[len(poses)]), T))
    # The degradations: drawn after the scene, from their own stream, so that they do not move the tags.
    deg = np.random.default_rng([seed, index, 1])
    Ks = K.copy()
    Ks[:2, :2] *= s
    Ks[:2, 2] = s * (K[:2, 2] + 0.5) - 0.5                   # pixel centres of the supersampled canvas
    canvas = cv2.resize(_background(deg, w, h).astype(np.float32), (w * s, h * s), interpolation=cv2.INTER_LINEAR)
    n_tex = 10 * TEXTURE_PX_PER_CELL
    # Texture pixel centre (u, v) -> tag-frame point (x right, y up), metres.
    A = np.array([[printed / n_tex, 0.0, printed * (0.5 / n_tex - 0.5)],
                  [0.0, -printed / n_tex, printed * (0.5 - 0.5 / n_tex)],
                  [0.0, 0.0, 1.0]])
    tags = []
    for tag_id, T in poses:
        tex = tag_image(tag_id, TEXTURE_PX_PER_CELL).astype(np.float32)
        # Paper white and ink black are not 255 / 0 under real light.
        tex = 25.0 + tex * (235.0 - 25.0) / 255.0
        H = Ks @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
        # Warp into the tag's bounding box only (the whole supersampled canvas is large).
        outline = _project(T, tag_corners_tag(printed), Ks)
        x0, y0 = (max(0, int(math.floor(v)) - 2) for v in outline.min(axis=0))
        x1, y1 = int(math.ceil(outline[:, 0].max())) + 3, int(math.ceil(outline[:, 1].max())) + 3
        x1, y1 = min(w * s, x1), min(h * s, y1)
        Hroi = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ H
        size = (x1 - x0, y1 - y0)
        warped = cv2.warpPerspective(tex, Hroi, size, flags=cv2.INTER_LINEAR, borderValue=0.0)
        mask = cv2.warpPerspective(np.ones_like(tex), Hroi, size, flags=cv2.INTER_LINEAR, borderValue=0.0)
        canvas[y0:y1, x0:x1] = canvas[y0:y1, x0:x1] * (1.0 - mask) + warped
        tags.append(SynthTag(tag_id, p.tag_size_m, T, _project(T, tag_corners_tag(p.tag_size_m), K)))
    img: FloatArray = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA).astype(float) * _lighting(deg, w, h, p)
    sigma = deg.uniform(*p.blur_sigma_px) * w / 1280.0
    img = np.asarray(cv2.GaussianBlur(img, (0, 0), sigma), dtype=float)
    img = img + deg.normal(0.0, deg.uniform(*p.noise_sigma), img.shape)
    gray = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    return SynthImage(gray, K, sorted(tags, key=lambda t: t.id))


def synth_set(seed: int, count: int, params: SynthParams | None = None) -> Iterator[SynthImage]:
    for k in range(count):
        yield synth_image(seed, k, params)
