"""AprilTag 36h11 detection and per-tag 6-DOF pose with OpenCV (ROS-free core).

Frames and conventions: see ``hrc_perception.tags`` (tag frame, corner order). Poses are
``T_camera_tag``: the tag frame in the camera optical frame (z forward, x right, y down), metres.
Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0).

Modes (measured on pybullet renders, see the package README / benchmark):
- ``accurate``: AprilTag-style corner refinement on the full-resolution image, IPPE square PnP.
- ``fast``: a cheap contour-based pass at native resolution proposes tags, and the same refinement
  runs only on upsampled crops around them (same pose accuracy, several times faster; it can miss
  the smallest tags the full search finds). With ``track=True`` (the fast preset) the crops of the
  previous frame's tags are searched first and the full-frame proposal pass runs only every
  ``full_search_every`` frames or when a tracked tag is lost: static tags cost ~1.5 ms each per
  frame, and a tag that enters the view is found within ``full_search_every`` frames.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, cast

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common.geometry import FloatArray
from hrc_perception.decode import MIN_CONTRAST, border_errors, counter_clockwise, decode_quads, tag_codes
from hrc_perception.edges import move_limit_px, moved_px, refine_corners_many
from hrc_perception.errors import PerceptionInputError
from hrc_perception.tags import BLACK_CELLS, OPENCV_TO_TAG_CORNER_ORDER, TOTAL_CELLS, aruco_dictionary, tag_corners_tag

DetectorMode = Literal["accurate", "fast"]
MODES: tuple[DetectorMode, ...] = ("accurate", "fast")
ENCODINGS = ("mono8", "rgb8", "bgr8", "rgba8", "bgra8")
_CHANNELS = {"mono8": 1, "rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4}
_TO_GRAY = {"rgb8": cv2.COLOR_RGB2GRAY, "bgr8": cv2.COLOR_BGR2GRAY, "rgba8": cv2.COLOR_RGBA2GRAY,
            "bgra8": cv2.COLOR_BGRA2GRAY}
_DIST_LENGTHS = (0, 4, 5, 8, 12, 14)
MIN_IMAGE_SIDE_PX = 16
_REFINE = {"apriltag": cv2.aruco.CORNER_REFINE_APRILTAG, "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
           "none": cv2.aruco.CORNER_REFINE_NONE}
MODE_PRESETS: dict[str, dict[str, float | int | str | bool]] = {
    # threshold_windows_px: the contour pass's adaptive-threshold window sizes "min,max,step" (px).
    "accurate": {"refine": "edges", "upsample": 1, "quad_decimate": 0.0, "roi": False, "track": False,
                 "threshold_windows_px": "19,19,10", "rescue_small": True},
    "fast": {"refine": "edges", "upsample": 1, "quad_decimate": 0.0, "roi": True, "track": True,
             "threshold_windows_px": "19,19,10", "rescue_small": True},
}
LEGACY_ACCURATE: dict[str, int | str | bool] = {"refine": "apriltag", "upsample": 2, "roi": False, "track": False,
                                               "opencv_ipp": True}
"""The earlier accurate mode (``TagDetector("accurate", **LEGACY_ACCURATE)``): cv2.aruco's AprilTag refinement
on the whole image upsampled 2x. About 10x slower than ``accurate``; kept for the benchmark."""
ROI_MARGIN = 0.35
"""ROI search: crop = candidate bounding box grown by this fraction of its size on every side."""
CROP_MIN_PERIMETER_RATE = 1.0
"""Contour pass in a crop around one tag: quads shorter in perimeter than this times the crop's longer side are skipped."""
RESCUE_MAX_SIDE_PX = 24.0
"""Undecoded quads of the contour pass up to this side (px), still unread after their refinement, are searched again
upsampled 2x (3 px per cell and less: the quad may be too far off for the edge fit; of the 72 larger and smaller
ones searched on the real-photo sets one was a tag, 12 px a side)."""
RESCUE_MAX_CANDIDATES = 40
"""Undecoded quads of the contour pass refined and read again per image, largest first (a cluttered image has
many quads that are no tag)."""
COARSE_MAX_BORDER_ERRORS = 12
"""Border cells (of 64) on the wrong side in an undecoded quad's coarse corners above which it is not read again
(tags cv2.aruco could not decode showed at most 9 on the AprilTag test photos; most non-tag quads 13 or more)."""
WIDE_MOVE_CELLS = 1.5
"""A decoded quad whose refinement moved a corner further than half a cell is refined again with this allowance
(cells) and kept if the refined quad decodes as the same id."""

# cv2.aruco's AprilTag corner refinement (a port of the AprilTag library's quad fitting) reports corners
# with (0, 0) at the top-left corner of the first pixel, like the library: subtract half a pixel to get
# OpenCV's pixel-centre convention. Measured against projected ground truth on renders; tests pin it.
APRILTAG_REFINE_CORNER_OFFSET_PX = -0.5
IPPE_GOOD_ENOUGH_PX = 0.5
"""IPPE square's reprojection error up to which the other solvers are not tried (its failures are tens of px or NaN)."""


@dataclass(frozen=True)
class Detection:
    """One detected tag.

    ``corners_px`` (4, 2): bottom-left, bottom-right, top-right, top-left of the official tag image
    (see ``hrc_perception.tags``), OpenCV pixel-centre convention. ``T_camera_tag`` (4, 4).
    ``reprojection_error_px``: RMS distance between the detected corners and the corners of the
    estimated pose projected back into the image.
    """

    id: int
    corners_px: FloatArray
    T_camera_tag: FloatArray
    reprojection_error_px: float
    tag_size_m: float


def check_camera(K: object, dist: object | None) -> tuple[FloatArray, FloatArray]:
    """Validated (3, 3) camera matrix and distortion vector as float64; raises PerceptionInputError."""
    try:
        K_arr = np.asarray(K, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PerceptionInputError(f"camera matrix K is not numeric: {exc}") from None
    if K_arr.size == 9:
        K_arr = K_arr.reshape(3, 3)
    if K_arr.shape != (3, 3):
        raise PerceptionInputError(f"camera matrix K must be 3x3 (9 values), got shape {K_arr.shape}")
    if not np.all(np.isfinite(K_arr)):
        raise PerceptionInputError("camera matrix K contains NaN or inf")
    fx, fy = K_arr[0, 0], K_arr[1, 1]
    if fx <= 0.0 or fy <= 0.0:
        raise PerceptionInputError(f"camera matrix K has non-positive focal length (fx={fx}, fy={fy}); "
                                   "is the CameraInfo uncalibrated (all zeros)?")
    if not np.allclose(K_arr[2], [0.0, 0.0, 1.0]) or K_arr[1, 0] != 0.0:
        raise PerceptionInputError(f"camera matrix K must have last row [0, 0, 1] and K[1,0] = 0, got {K_arr.tolist()}")
    if dist is None:
        d_arr = np.zeros(0)
    else:
        try:
            d_arr = np.asarray(dist, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise PerceptionInputError(f"distortion coefficients are not numeric: {exc}") from None
    if d_arr.size not in _DIST_LENGTHS:
        raise PerceptionInputError(f"distortion must have one of {_DIST_LENGTHS} coefficients, got {d_arr.size}")
    if not np.all(np.isfinite(d_arr)):
        raise PerceptionInputError("distortion coefficients contain NaN or inf")
    return K_arr, d_arr


def to_gray(image: object, encoding: str | None = None) -> NDArray[np.uint8]:
    """Validated 8-bit grey image. ``encoding`` as in sensor_msgs/Image; None infers from the channel
    count (3 channels -> rgb8, 4 -> rgba8). Raises PerceptionInputError naming the problem."""
    if not isinstance(image, np.ndarray):
        raise PerceptionInputError(f"image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise PerceptionInputError(f"image is empty (shape {image.shape})")
    if image.dtype != np.uint8:
        raise PerceptionInputError(f"image must be 8-bit (uint8), got dtype {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[..., 0]
    if image.ndim not in (2, 3):
        raise PerceptionInputError(f"image must be HxW or HxWxC, got shape {image.shape}")
    channels = 1 if image.ndim == 2 else image.shape[2]
    if encoding is None:
        encoding = {1: "mono8", 3: "rgb8", 4: "rgba8"}.get(channels)
        if encoding is None:
            raise PerceptionInputError(f"image has {channels} channels; expected 1, 3 or 4")
    if encoding not in _CHANNELS:
        raise PerceptionInputError(f"unsupported image encoding {encoding!r}; expected one of {ENCODINGS}")
    if _CHANNELS[encoding] != channels:
        raise PerceptionInputError(f"encoding {encoding} needs {_CHANNELS[encoding]} channels, image has {channels}")
    h, w = image.shape[:2]
    if min(h, w) < MIN_IMAGE_SIDE_PX:
        raise PerceptionInputError(f"image {w}x{h} is too small (min side {MIN_IMAGE_SIDE_PX} px)")
    gray = image if encoding == "mono8" else cv2.cvtColor(image, _TO_GRAY[encoding])
    return np.ascontiguousarray(gray)


def _decoding_params() -> cv2.aruco.DetectorParameters:
    params = cv2.aruco.DetectorParameters()
    # Small tags (2-3 px per cell): read each bit from the middle half of its cell, on a finer
    # resampling grid, instead of OpenCV's defaults (0.13 margin, 4 px per cell) that let the
    # blurred neighbours flip bits. Found on renders of 30 mm tags at 1 m; no false positives seen.
    params.perspectiveRemovePixelPerCell = 8
    params.perspectiveRemoveIgnoredMarginPerCell = 0.25
    return params


def _inside(points: FloatArray, quads: FloatArray) -> NDArray[np.bool_]:
    """(P, Q) whether each point of ``points`` (P, 2) lies inside each convex quad of ``quads`` (Q, 4, 2) (either winding)."""
    if len(quads) == 0 or len(points) == 0:
        return np.zeros((len(points), len(quads)), dtype=bool)
    e = np.roll(quads, -1, axis=1) - quads                                   # (Q, 4, 2)
    r = points[:, None, None, :] - quads[None]                               # (P, Q, 4, 2)
    cross = e[None, ..., 0] * r[..., 1] - e[None, ..., 1] * r[..., 0]        # (P, Q, 4)
    return np.asarray(np.all(cross >= 0.0, axis=2) | np.all(cross <= 0.0, axis=2))


def _pose_matrix(rvec: cv2.typing.MatLike, tvec: cv2.typing.MatLike) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    return T


class TagDetector:
    """Detects tag36h11 tags and estimates each tag's pose in the camera optical frame.

    ``tag_size_m``: black-square edge of every tag; ``tag_sizes_m`` overrides it per id.
    ``ids``: if given, tags with other ids are dropped (they may belong to something else).
    ``all_duplicates``: a tag id found more than once in one image is ambiguous for a WP pose, so by
    default every copy is dropped; True keeps them all (a general-purpose detector). Either way the
    ids of the last image are in ``last_duplicates``.
    ``opencv_ipp``: let OpenCV use its IPP kernels during ``detect`` (off by default: on the 2-vCPU VM
    the benchmarks ran on, cv2.aruco's contour pass with IPP spent half its time in ``cpuid``
    instructions, which trap to the hypervisor; without IPP it is 2-3x faster, same detections).
    ``refine``: ``edges`` (the presets: contour pass at native resolution, then ``hrc_perception.edges``)
    or one of cv2.aruco's ``apriltag``, ``subpix``, ``none`` (with ``upsample``; ``apriltag`` with
    ``upsample=2`` and ``roi=False`` is the earlier accurate mode, ``LEGACY_ACCURATE``, kept for the benchmark).
    """

    def __init__(self, mode: DetectorMode = "accurate", tag_size_m: float = 0.03, tag_sizes_m: Mapping[int, float] | None = None,
                 ids: set[int] | frozenset[int] | None = None, max_reprojection_error_px: float = 3.0,
                 upsample: int | None = None, quad_decimate: float | None = None, refine: str | None = None,
                 roi: bool | None = None, track: bool | None = None, full_search_every: int = 10,
                 all_duplicates: bool = False, opencv_ipp: bool = False):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        sizes = dict(tag_sizes_m or {})
        for key, size in [("tag_size_m", tag_size_m), *((f"tag_sizes_m[{k}]", v) for k, v in sizes.items())]:
            if not (np.isfinite(size) and size > 0.0):
                raise ValueError(f"{key} must be a positive length in metres, got {size}")
        preset = MODE_PRESETS[mode]
        self.mode = mode
        self.upsample = int(preset["upsample"] if upsample is None else upsample)
        self.refine = str(preset["refine"] if refine is None else refine)
        self.roi = bool(preset["roi"] if roi is None else roi)
        self.track = bool(preset["track"] if track is None else track) and self.roi
        self.all_duplicates = bool(all_duplicates)
        self.opencv_ipp = bool(opencv_ipp)
        self.rescue_small = bool(preset["rescue_small"]) and self.refine == "edges"
        if full_search_every < 1:
            raise ValueError(f"full_search_every must be >= 1, got {full_search_every}")
        self.full_search_every = int(full_search_every)
        self._tracked: dict[int, FloatArray] = {}   # tag id -> (4, 2) corners in the previous frame
        self._tracked_shape: tuple[int, ...] | None = None
        self._frames_since_full = 0
        self.last_search = "none"
        """"full" or "tracked": how the last ``detect`` call searched (for benchmarks and logs)."""
        self.last_duplicates: list[int] = []
        """Tag ids found more than once in the last image (sorted)."""
        quad_decimate = float(preset["quad_decimate"] if quad_decimate is None else quad_decimate)
        if self.upsample < 1:
            raise ValueError(f"upsample must be >= 1, got {self.upsample}")
        if self.refine != "edges" and self.refine not in _REFINE:
            raise ValueError(f"refine must be one of {('edges', *_REFINE)}, got {self.refine!r}")
        self.tag_size_m = float(tag_size_m)
        self.tag_sizes_m = {int(k): float(v) for k, v in sizes.items()}
        self.ids = frozenset(ids) if ids is not None else None
        self.max_reprojection_error_px = float(max_reprojection_error_px)
        params = _decoding_params()
        params.cornerRefinementMethod = _REFINE.get(self.refine, cv2.aruco.CORNER_REFINE_NONE)
        params.aprilTagQuadDecimate = quad_decimate
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(), params)
        tag_codes()   # built once per process (~30 ms), not in the first frame
        # The contour-based pass at native resolution: proposes tags (ROI search) or, with the edge
        # refinement, is the search itself. Its adaptive-threshold windows are the mode's.
        coarse = _decoding_params()
        lo, hi, step = (int(v) for v in str(preset["threshold_windows_px"]).split(","))
        coarse.adaptiveThreshWinSizeMin, coarse.adaptiveThreshWinSizeMax, coarse.adaptiveThreshWinSizeStep = lo, hi, step
        self._coarse = cv2.aruco.ArucoDetector(aruco_dictionary(), coarse)
        # In a crop around one tag (tracking, rescue) the tag spans most of the crop: quads with a
        # perimeter below the crop's side are noise, and decoding each of them costs more than the tag.
        coarse.minMarkerPerimeterRate = CROP_MIN_PERIMETER_RATE
        self._coarse_crop = cv2.aruco.ArucoDetector(aruco_dictionary(), coarse)

    def size_of(self, tag_id: int) -> float:
        return self.tag_sizes_m.get(tag_id, self.tag_size_m)

    def detect(self, image: NDArray[np.uint8], K: FloatArray, dist: FloatArray | None = None,
               encoding: str | None = None) -> list[Detection]:
        """Detections sorted by id. ``image`` (H, W) or (H, W, C) uint8, see ``to_gray`` for ``encoding``;
        ``K`` (3, 3) OpenCV camera matrix; ``dist`` OpenCV distortion coefficients (None = none)."""
        ipp = cv2.ipp.useIPP()   # per thread in OpenCV: set and restored around this call only
        cv2.ipp.setUseIPP(self.opencv_ipp)
        try:
            return self._detect(image, K, dist, encoding)
        finally:
            cv2.ipp.setUseIPP(ipp)

    def _detect(self, image: NDArray[np.uint8], K: FloatArray, dist: FloatArray | None,
                encoding: str | None) -> list[Detection]:
        K_arr, d_arr = check_camera(K, dist)
        gray = to_gray(image, encoding)
        found = [(i, c) for i, c in self._search(gray) if self.ids is None or i in self.ids]
        counts = Counter(i for i, _ in found)
        self.last_duplicates = sorted(i for i, n in counts.items() if n > 1)
        out = []
        for tag_id, corners in found:
            if counts[tag_id] > 1 and not self.all_duplicates:
                continue
            det = self._pose(tag_id, corners, K_arr, d_arr)
            if det is not None:
                out.append(det)
        if self.track:
            self._tracked = {d.id: d.corners_px for d in out if counts[d.id] == 1}
        return sorted(out, key=lambda d: (d.id, float(d.corners_px[:, 0].mean()), float(d.corners_px[:, 1].mean())))

    def reset_tracking(self) -> None:
        """Forget the previous frame's tags: the next ``detect`` searches the whole image."""
        self._tracked = {}
        self._tracked_shape = None

    def _search(self, gray: NDArray[np.uint8]) -> list[tuple[int, FloatArray]]:
        if self.track and self._tracked and self._tracked_shape == gray.shape \
                and self._frames_since_full + 1 < self.full_search_every:
            found = []
            for tag_id, corners in self._tracked.items():
                found += [(i, c) for i, c in self._find_crop(gray, corners) if i == tag_id]
            if len({i for i, _ in found}) == len(self._tracked) == len(found):
                self._frames_since_full += 1
                self.last_search = "tracked"
                return found
        self._frames_since_full = 0
        self._tracked_shape = gray.shape
        self.last_search = "full"
        if self.refine == "edges":
            return self._find_edges(gray, gray, 0, 0)
        if not self.roi:
            return self._find(gray, 0, 0)
        return self._find_roi(gray)

    def _crop_box(self, shape: tuple[int, ...], corners: FloatArray) -> tuple[int, int, int, int] | None:
        h, w = shape[:2]
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        grow = ROI_MARGIN * (hi - lo).max() + 4.0
        x0, y0 = (int(max(0, np.floor(v - grow))) for v in lo)
        x1, y1 = int(min(w, np.ceil(hi[0] + grow) + 1)), int(min(h, np.ceil(hi[1] + grow) + 1))
        if x1 - x0 < 8 or y1 - y0 < 8:
            return None
        return x0, y0, x1, y1

    def _find_crop(self, gray: NDArray[np.uint8], corners: FloatArray) -> list[tuple[int, FloatArray]]:
        """Refined search in a crop around ``corners`` (4, 2), grown by ROI_MARGIN."""
        box = self._crop_box(gray.shape, corners)
        if box is None:
            return []
        x0, y0, x1, y1 = box
        if self.refine == "edges":
            return self._find_edges(gray, np.ascontiguousarray(gray[y0:y1, x0:x1]), x0, y0, crop=True)
        return self._find(gray[y0:y1, x0:x1], x0, y0)

    def _find_edges(self, gray: NDArray[np.uint8], sub: NDArray[np.uint8], x0: int, y0: int,
                    crop: bool = False) -> list[tuple[int, FloatArray]]:
        """Contour pass on ``sub`` (cut from ``gray`` at (x0, y0); ``crop``: around one tag), each quad
        refined on ``gray``; the quads cv2.aruco could not decode are refined and read again."""
        corners_cv, ids, rejected = (self._coarse_crop if crop else self._coarse).detectMarkers(sub)
        offset = np.array([x0, y0], dtype=float)
        proposals: list[tuple[int, FloatArray]] = []  # (tag id, coarse corners in ``gray``)
        if ids is not None:
            for c, tag_id in zip(corners_cv, ids.ravel(), strict=True):
                corners = c.reshape(4, 2)[list(OPENCV_TO_TAG_CORNER_ORDER)].astype(float)
                if self.ids is None or int(tag_id) in self.ids:
                    proposals.append((int(tag_id), corners + offset))
        cands = self._candidates(gray, rejected, [c for _, c in proposals], offset) \
            if self.rescue_small and rejected else []
        # One refinement for all quads of the image (its cost is mostly per call). An undecoded quad is read
        # after its refinement, so it may move further than a decoded one: its corners are coarser.
        # Every quad may move WIDE_MOVE_CELLS: an undecoded one is read afterwards, and a decoded one that moved
        # further than half a cell (a coarse corner pulled off by a neighbouring tag or the edge of a cube touching
        # the border) is kept only if the refined quad reads as the same tag.
        refined = refine_corners_many(gray, [coarse for _, coarse in proposals] + [q for _, q in cands],
                                      max_move_cells=WIDE_MOVE_CELLS)
        refined, refined_cands = refined[:len(proposals)], refined[len(proposals):]
        far = [(k, r) for k, r in enumerate(refined)
               if r is not None and moved_px(proposals[k][1], r) > move_limit_px(proposals[k][1], 0.5)]
        if far:
            checks = decode_quads(gray, [r for _, r in far])
            for (k, _), d in zip(far, checks, strict=True):
                refined[k] = d.corners_px if d is not None and d.id == proposals[k][0] else None
        found = [(pid, r) for (pid, _), r in zip(proposals, refined, strict=True) if r is not None]
        if cands:
            found += self._reread(gray, sub, cands, refined_cands, [r for _, r in found], offset)
        return found

    def _candidates(self, gray: NDArray[np.uint8], rejected: Sequence[cv2.typing.MatLike], accepted: list[FloatArray],
                    offset: FloatArray) -> list[tuple[float, FloatArray]]:
        """(longest side px, (4, 2) corners in ``gray``) of the quads cv2.aruco could not decode that may be tags,
        the largest ``RESCUE_MAX_CANDIDATES``; ``accepted``: the coarse corners of the decoded ones."""
        quads = np.array([r.reshape(4, 2) for r in rejected], dtype=float) + offset
        # A quad centred inside a tag already found is that tag again (or its data cells), and one around a
        # tag's centre is that tag's white border or something the tag is on (tags do not overlap); one whose
        # border cells are far from a black ring in a white one is no tag (most of a cluttered image's quads).
        # A quad may also be the outer edge of the white border (a tag on a dark surface): then the black
        # square is the quad shrunk to 8/10 about its centre.
        found = np.array(accepted).reshape(-1, 4, 2)
        keep = ~_inside(quads.mean(axis=1), found).any(axis=1) & ~_inside(found.mean(axis=1), quads).any(axis=0)
        if not keep.any():
            return []
        ccw = np.array([counter_clockwise(q) for q in quads[keep]])
        centre = ccw.mean(axis=1, keepdims=True)
        inner = centre + (BLACK_CELLS / TOTAL_CELLS) * (ccw - centre)
        contrast, bad = border_errors(gray, np.concatenate([ccw, inner]))   # one sampling call for both
        plausible = ((contrast >= MIN_CONTRAST) & (bad <= COARSE_MAX_BORDER_ERRORS)).reshape(2, -1)
        quads = np.where(plausible[0][:, None, None] | ~plausible[1][:, None, None], ccw, inner)
        sides = np.max(np.linalg.norm(quads - np.roll(quads, 1, axis=1), axis=2), axis=1)
        order = [k for k in np.argsort(-sides, kind="stable") if plausible[0, k] or plausible[1, k]][:RESCUE_MAX_CANDIDATES]
        return [(float(sides[k]), quads[k]) for k in order]

    def _reread(self, gray: NDArray[np.uint8], sub: NDArray[np.uint8], cands: list[tuple[float, FloatArray]],
                refined: list[FloatArray | None], accepted: list[FloatArray], offset: FloatArray) -> list[tuple[int, FloatArray]]:
        """The candidates (``_candidates``) read from their refined corners (``hrc_perception.decode``); those
        still unread and no more than ``RESCUE_MAX_SIDE_PX`` on a side are searched again on a 2x-upsampled
        crop of ``sub``. ``accepted``: the refined corners of the tags found so far."""
        centres = [c.mean(axis=0) for c in accepted]
        ok_quads = [(k, r) for k, r in enumerate(refined) if r is not None]
        ok = [k for k, _ in ok_quads]
        decoded = decode_quads(gray, [r for _, r in ok_quads])
        out: list[tuple[int, FloatArray]] = []
        read = set()
        for k, d in zip(ok, decoded, strict=True):
            if d is None or (self.ids is not None and d.id not in self.ids):
                continue
            read.add(k)
            ctr = d.corners_px.mean(axis=0)
            if any(np.linalg.norm(ctr - c) < 2.0 for c in centres):
                continue
            centres.append(ctr)
            out.append((d.id, d.corners_px))
        small = [(s, q - offset) for k, (s, q) in enumerate(cands) if k not in read and s <= RESCUE_MAX_SIDE_PX]
        if small:
            up = self._rescue(sub, small, [c - offset for c in centres], int(offset[0]), int(offset[1]))
            up = [(pid, c) for pid, c in up if self.ids is None or pid in self.ids]
            refined_up = refine_corners_many(gray, [c for _, c in up])
            out += [(pid, r) for (pid, _), r in zip(up, refined_up, strict=True) if r is not None]
        return out

    def _rescue(self, sub: NDArray[np.uint8], cands: list[tuple[float, FloatArray]], centres: list[FloatArray],
                x0: int, y0: int) -> list[tuple[int, FloatArray]]:
        """Small quads (``cands``: (side px, (4, 2) corners in ``sub``)) still unread (2-3 px per cell: the
        quad is too far off for the edge fit): searched again on a crop around each, upsampled 2x. Coarse
        corners in the image ``sub`` was cut from at (x0, y0); ``centres`` (in ``sub``) of the tags found."""
        centres = list(centres)
        out = []
        for _, q in cands:
            box = self._crop_box(sub.shape, q)
            if box is None:
                continue
            bx0, by0, bx1, by1 = box
            up = cv2.resize(sub[by0:by1, bx0:bx1], None, fx=2, fy=2, interpolation=cv2.INTER_LINEAR)
            corners_cv, ids, _ = self._coarse_crop.detectMarkers(up)
            if ids is None:
                continue
            for c, tag_id in zip(corners_cv, ids.ravel(), strict=True):
                corners = (c.reshape(4, 2)[list(OPENCV_TO_TAG_CORNER_ORDER)].astype(float) - 0.5) / 2.0
                corners += np.array([bx0, by0], dtype=float)
                if not any(np.linalg.norm(corners.mean(axis=0) - cc) < 2.0 for cc in centres):
                    centres.append(corners.mean(axis=0))
                    out.append((int(tag_id), corners + np.array([x0, y0], dtype=float)))
        return out

    def _find(self, gray: cv2.typing.MatLike, x0: int, y0: int) -> list[tuple[int, FloatArray]]:
        """(tag id, (4, 2) corners in package order, OpenCV convention) in the image ``gray`` was cut
        from at offset (x0, y0), with cv2.aruco's own corner refinement."""
        u = self.upsample
        if u > 1:
            gray = cv2.resize(gray, None, fx=u, fy=u, interpolation=cv2.INTER_LINEAR)
        corners_cv, ids, _ = self._detector.detectMarkers(gray)
        if ids is None:
            return []
        found = []
        for c, tag_id in zip(corners_cv, ids.ravel(), strict=True):
            corners = c.reshape(4, 2)[list(OPENCV_TO_TAG_CORNER_ORDER)].astype(float)
            if self.refine == "apriltag":
                corners += APRILTAG_REFINE_CORNER_OFFSET_PX
            # cv2.resize keeps pixel centres aligned: x_up = u * x + (u - 1) / 2.
            corners = (corners - (u - 1) / 2.0) / u + np.array([x0, y0], dtype=float)
            found.append((int(tag_id), corners))
        return found

    def _find_roi(self, gray: NDArray[np.uint8]) -> list[tuple[int, FloatArray]]:
        corners_cv, ids, _ = self._coarse.detectMarkers(gray)
        if ids is None:
            return []
        found = []
        for c, tag_id in zip(corners_cv, ids.ravel(), strict=True):
            if self.ids is not None and int(tag_id) not in self.ids:
                continue
            found += [(i, cc) for i, cc in self._find_crop(gray, c.reshape(4, 2).astype(float)) if i == int(tag_id)][:1]
        return found

    def _pose(self, tag_id: int, corners: FloatArray, K: FloatArray, dist: FloatArray) -> Detection | None:
        size = self.size_of(tag_id)
        T, err = solve_tag_pose(corners, size, K, dist)
        if T is None or err > self.max_reprojection_error_px or T[2, 3] <= 0.0:
            return None
        return Detection(id=tag_id, corners_px=corners, T_camera_tag=T, reprojection_error_px=err, tag_size_m=size)


def solve_tag_pose(corners_px: FloatArray, tag_size_m: float, K: FloatArray,
                   dist: FloatArray) -> tuple[FloatArray | None, float]:
    """(T_camera_tag, RMS reprojection error px) from (4, 2) corners in this package's order.

    IPPE square is the accurate solver, but it returns a wrong pose (tens of px of reprojection error)
    for an exactly fronto-parallel tag, which a top-down camera over an axis-aligned tag produces, and NaN
    for corners that form an exactly symmetric trapezoid (a tag straight ahead of a level camera); then
    OpenCV's general planar IPPE (~2x the time) and, if still needed, SQPnP (~50x) are solved as well and
    the candidate with the smallest reprojection error wins.
    """
    obj = tag_corners_tag(tag_size_m)
    # IPPE_SQUARE wants the corners in the order (-s/2, s/2), (s/2, s/2), (s/2, -s/2), (-s/2, -s/2).
    ippe = [3, 2, 1, 0]
    candidates: list[tuple[float, FloatArray]] = []
    for flag in (cv2.SOLVEPNP_IPPE_SQUARE, cv2.SOLVEPNP_IPPE, cv2.SOLVEPNP_SQPNP):
        if candidates and min(c[0] for c in candidates) <= IPPE_GOOD_ENOUGH_PX:
            break   # the later solvers cost more; only needed when IPPE square failed
        try:
            n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj[ippe], corners_px[ippe], K, dist, flags=flag)
        except cv2.error:
            continue
        for i in range(n):
            err = float(np.asarray(errs).ravel()[i])
            if np.isfinite(err):
                candidates.append((err, _pose_matrix(rvecs[i], tvecs[i])))
    if not candidates:
        return None, float("inf")
    err, T = min(candidates, key=lambda c: c[0])
    return T, err


MIN_CORNER_SIGMA_PX = 0.1
"""Corner noise assumed by ``pose_covariance`` when the reprojection error is smaller (px)."""


def pose_covariance(det: Detection, K: FloatArray) -> FloatArray:
    """First-order (6, 6) covariance of ``det.T_camera_tag`` in ROS PoseWithCovariance order (x, y, z in m,
    then rotations about x, y, z in rad), camera optical frame, diagonal. Corner noise sigma = the
    reprojection error (at least MIN_CORNER_SIGMA_PX); with z the depth, f the focal length and s the tag
    size: lateral sigma = z sigma / (2 f) (four corners), depth sigma = z^2 sigma / (f s) (from the
    apparent size), rotation sigma = 2 z sigma / (f s). An approximation for consumers that want a
    weight (RViz, fusion), not a calibrated uncertainty."""
    sigma = max(MIN_CORNER_SIGMA_PX, float(det.reprojection_error_px))
    z = max(1e-6, float(det.T_camera_tag[2, 3]))
    f = 0.5 * float(K[0, 0] + K[1, 1])
    s = det.tag_size_m
    lateral, depth, rot = z * sigma / (2.0 * f), z * z * sigma / (f * s), 2.0 * z * sigma / (f * s)
    return np.diag(np.array([lateral, lateral, depth, rot, rot, rot]) ** 2)


def project_points(T_camera_frame: FloatArray, points_frame: ArrayLike, K: ArrayLike,
                   dist: ArrayLike | None = None) -> FloatArray:
    """Project (N, 3) points given in some frame into (N, 2) pixels (OpenCV convention)."""
    pts = np.asarray(points_frame, dtype=float) @ T_camera_frame[:3, :3].T + T_camera_frame[:3, 3]
    d = np.zeros(0) if dist is None else np.asarray(dist, dtype=float)
    px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), np.asarray(K, dtype=float), d)
    # cv2's stubs type every output as integer|floating; projectPoints of float64 points returns float64.
    return cast(FloatArray, px.reshape(-1, 2))
