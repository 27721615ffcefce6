"""Sub-pixel tag corners from the four edges of the black square (ROS-free).

The coarse corners of a contour-based detection (about a pixel off) are refined like this: along each
edge of the quad, short intensity profiles are sampled across the edge (bilinear, on the grey image,
pixel-centre convention); on each profile the edge is where the intensity rises fastest from the
black square to the white border (centroid of the squared positive derivative around its peak; of the
derivative itself on a noise-free edge that rises within one pixel, a render's, where squared weights lock onto
pixel centres); a line is
fitted through those points (weighted total least squares, weight = edge contrast) and adjacent lines
are intersected. Two passes, the second on a narrower band around the first pass's lines; the first,
whose lines only centre that band, samples its profiles at half the density. The profiles cover the
edge up to 5 % of its length from either corner: on a rendered or sensor image a slanted edge is a
staircase of pixel rows, and the longer the stretch fitted, the less its ends are extrapolated.

Only the black-to-white transition counts, so a neighbouring data-cell edge (white to black going
outward) does not pull the line; profiles reach at most half a cell to either side. Profiles of
little contrast (an occluded or washed-out stretch of the edge) get no weight; an edge with too few
usable profiles makes the refinement give up (``None``), and so does a result that moved a corner
more than half a cell away from the coarse one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray

PROFILE_STEP_PX = 0.25      # sample spacing across the edge, px
ALONG_STEP_PX = 1.0         # profile spacing along the edge, px
MAX_PROFILES = 100          # per edge
PEAK_WINDOW_PX = 2.0        # the edge is the centroid of the squared positive derivative within this of its peak
MIN_GOOD_FRACTION = 0.5     # of an edge's profiles with enough contrast, else the refinement gives up
CONTRAST_FRACTION = 0.3     # a profile's peak derivative below this fraction of the edge's median: unused
BATCH_SIZE_RATIO = 3.0      # quads refined in one vectorised batch differ in cell size by at most this factor
FIRST_STEP_PX = 0.5         # sample spacing across the edge in the first pass (its lines only centre the second's band), px
SECOND_REACH_CELLS = 0.5    # the second pass's profiles reach this many cells to either side of the first's line
SECOND_REACH_MAX_PX = 3.0   # ... and at most this far, px
SHARP_RISE_FRACTION = 0.97  # an edge whose steepest 2 px hold this fraction of its rise is fitted as sharp (linear weights)
SHARP_MIN_REACH_PX = 1.5    # ... judged only on profiles reaching this far to either side, px
SHARP_MAX_DIP = 0.02        # ... and whose derivative near the peak falls below zero by at most this fraction of its rise
EDGE_MARGIN = 0.05          # fraction of an edge's length at either end without profiles (the corners' blur)


def _median_rows(values: NDArray[np.float32], mask: NDArray[np.bool_]) -> FloatArray:
    """Median over the last axis of ``values`` where ``mask`` (np.median's even-count convention), inf
    where no value is masked in; one sort for all rows."""
    n = mask.sum(axis=-1)
    a = np.sort(np.where(mask, values, np.inf), axis=-1)
    lo = np.take_along_axis(a, np.maximum((n - 1) // 2, 0)[..., None], axis=-1)[..., 0]
    hi = np.take_along_axis(a, np.minimum(n // 2, a.shape[-1] - 1)[..., None], axis=-1)[..., 0]
    out: FloatArray = np.where(n > 0, 0.5 * (lo.astype(float) + hi.astype(float)), np.inf)
    return out


def _edge_lines(imgs: list[NDArray[np.float32]], quads: FloatArray, reach: FloatArray,
                step_px: float = PROFILE_STEP_PX,
                sharp_edges: bool = False) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Lines (point (T, 4, 2), unit direction (T, 4, 2)) through the dark-to-bright transition of each
    edge i (corner i -> i + 1) of T quads (``quads`` (T, 4, 2) in the coordinates of ``imgs[k]``),
    searched ``reach[k]`` px to either side along the outward normal, and whether each quad's four
    lines were measured (False: an edge has too few usable profiles). Vectorised over quads and
    edges; a quad's profiles and samples are padded to the batch's longest and masked out."""
    T = quads.shape[0]
    e = quads[:, [1, 2, 3, 0]] - quads                                                # (T, 4, 2)
    lengths = np.sqrt(np.einsum("tij,tij->ti", e, e))
    ok = np.all(lengths >= 1e-6, axis=1)
    lengths = np.where(lengths < 1e-6, 1.0, lengths)
    normal = np.stack([e[..., 1], -e[..., 0]], axis=-1) / lengths[..., None]
    inward = ((quads + 0.5 * e - quads.mean(axis=1, keepdims=True)) * normal).sum(axis=-1) < 0.0
    normal[inward] *= -1.0
    n_along = np.clip(lengths.max(axis=1) / ALONG_STEP_PX, 6, MAX_PROFILES).astype(int)   # (T,)
    n_max = int(n_along.max())
    j = np.arange(n_max)
    profile_ok = j[None, :] < n_along[:, None]                                            # (T, N)
    t = EDGE_MARGIN + (1.0 - 2.0 * EDGE_MARGIN) * np.minimum(j[None, :], n_along[:, None] - 1) / (n_along[:, None] - 1)
    n_samples = np.floor(2.0 * reach / step_px + 1e-9).astype(int) + 1              # samples from -reach to reach
    i = np.arange(int(n_samples.max()))
    s = -reach[:, None] + step_px * i[None, :]                                   # (T, S)
    base = quads[:, :, None, :] + t[:, None, :, None] * e[:, :, None, :]                  # (T, 4, N, 2)
    # Sample maps (T, 4, N, S), x and y apart (cv2.remap wants contiguous float32 maps).
    b32, s32, n32 = base.astype(np.float32), s.astype(np.float32)[:, None, None, :], normal.astype(np.float32)
    map_x = b32[..., 0, None] + s32 * n32[:, :, None, None, 0]
    map_y = b32[..., 1, None] + s32 * n32[:, :, None, None, 1]
    rows = 4 * n_max
    prof = np.stack([cv2.remap(img, map_x[k].reshape(rows, -1), map_y[k].reshape(rows, -1), cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_REPLICATE) for k, img in enumerate(imgs)])
    d: NDArray[np.float32] = np.diff(prof, axis=-1).reshape(T, 4, n_max, -1)
    if np.any(n_samples != n_samples[0]):
        # Outward derivative, -inf past a quad's own samples (no peak, no weight there).
        sample_ok = i[None, :-1] < (n_samples[:, None] - 1)                              # (T, S - 1)
        d = np.where(sample_ok[:, None, None, :], d, np.float32(-np.inf))
    peak = np.argmax(d, axis=-1)
    contrast = np.take_along_axis(d, peak[..., None], axis=-1)[..., 0]
    # Only the samples within PEAK_WINDOW_PX of the peak weigh; the edge is their weighted mean position
    # (derivative sample k lies at s = -reach + (k + 1/2) step_px); a product with [1, k] gives the moments.
    half = int(round(PEAK_WINDOW_PX / step_px))
    k_mid = np.arange(d.shape[-1], dtype=np.float32)
    near = np.abs(k_mid - peak.astype(np.float32)[..., None]) <= half
    lin = np.where(near, np.maximum(d, 0.0), np.float32(0.0))
    k_pos = k_mid + 0.5
    sq = (lin * lin) @ np.stack([np.ones_like(k_pos), k_pos], axis=1)                  # (T, 4, N, 2)
    wsum = sq[..., 0]
    k_edge = sq[..., 1] / np.maximum(wsum, 1e-12)
    good = (contrast > 0) & (wsum > 0) & profile_ok[:, None, :]
    good &= contrast >= CONTRAST_FRACTION * _median_rows(contrast, good)[..., None]
    if sharp_edges:
        # Squared weights lock onto pixel centres on an edge that rises within one pixel (a render's: the
        # estimate swings by up to ~0.1 px with the edge's phase in the pixel grid, which changes along a
        # slanted edge and tilts its line); linear weights are exact there, squared ones better on blurred,
        # noisy edges. Sharp = the steepest 2 px of the profile hold SHARP_RISE_FRACTION of its rise (a
        # blur of 0.5 px gives ~0.9), judged per edge, and only on profiles long enough to tell; and the
        # profile rises monotonically near its peak (the negative derivative within the peak window sums to at
        # most SHARP_MAX_DIP of the positive: 0 on a render, 0.06-0.35 on the sharpest edges of the real photos,
        # whose sensor noise and JPEG ringing the linear weights follow more than the squared ones).
        mom = lin @ np.stack([np.ones_like(k_pos), k_pos], axis=1)                     # (T, 4, N, 2)
        m0 = np.maximum(mom[..., 0], 1e-12)
        k_lin = mom[..., 1] / m0
        span = int(round(2.0 / step_px))
        c = np.concatenate([np.zeros((*lin.shape[:-1], 1), np.float32), np.cumsum(lin, axis=-1)], axis=-1)
        rise = np.ones(lin.shape[:-1], np.float32) if c.shape[-1] <= span \
            else (c[..., span:] - c[..., :-span]).max(axis=-1) / np.maximum(c[..., -1], 1e-12)
        sharp = (_median_rows(rise.astype(np.float32), good) >= SHARP_RISE_FRACTION) \
            & (reach[:, None] >= SHARP_MIN_REACH_PX)                                      # (T, 4)
        # Negative part of the derivative in the window = its positive part minus its sum, which telescopes to
        # the profile's end values (the window clipped to the quad's own samples).
        lo = np.maximum(peak - half, 0)
        hi = np.minimum(peak + half, (n_samples - 2)[:, None, None]) + 1
        p4 = prof.reshape(T, 4, n_max, -1)
        rise_sum = np.take_along_axis(p4, hi[..., None], axis=-1)[..., 0] - np.take_along_axis(p4, lo[..., None], axis=-1)[..., 0]
        dip = (mom[..., 0] - rise_sum) / m0
        sharp &= _median_rows(dip.astype(np.float32), good) <= SHARP_MAX_DIP
        k_edge = np.where(sharp[..., None], k_lin, k_edge)
    offset = -reach[:, None, None] + step_px * k_edge                                    # (T, 4, N)
    ok &= np.all(good.sum(axis=-1) >= np.maximum(3, MIN_GOOD_FRACTION * n_along)[:, None], axis=1)
    # Weighted total-least-squares line per edge (weight = contrast): closed-form 2x2 principal axis.
    wt = np.where(good, contrast, 0.0).astype(float)
    p = base + offset[..., None] * normal[:, :, None, :]                              # (T, 4, N, 2)
    W = np.maximum(wt.sum(axis=-1), 1e-12)
    c = np.einsum("ten,tenk->tek", wt, p) / W[..., None]
    q = p - c[:, :, None, :]
    sxx = np.einsum("ten,ten->te", wt, q[..., 0] ** 2)
    syy = np.einsum("ten,ten->te", wt, q[..., 1] ** 2)
    sxy = np.einsum("ten,ten->te", wt, q[..., 0] * q[..., 1])
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return c, np.stack([np.cos(ang), np.sin(ang)], axis=-1), ok


def _refine_batch(imgs: list[NDArray[np.float32]], c0: FloatArray, off_arr: FloatArray, cell_arr: FloatArray,
                  passes: int) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Refined corners (T, 4, 2) of T quads ``c0`` in image coordinates (``imgs[k]`` cut at ``off_arr[k]``) and
    whether each refinement succeeded."""
    cur = c0 - off_arr
    alive = np.ones(len(c0), dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(passes):
            reach = np.maximum(2.0, np.minimum(0.8 * cell_arr, 6.0)) if k == 0 \
                else np.maximum(1.0, np.minimum(SECOND_REACH_CELLS * cell_arr, SECOND_REACH_MAX_PX))
            if k == 0:
                p, d, ok = _edge_lines(imgs, cur, reach, FIRST_STEP_PX)
            else:
                p, d, ok = _edge_lines(imgs, cur, reach, PROFILE_STEP_PX, sharp_edges=True)
            # Corner i = intersection of edge i - 1 and edge i: pa + u da = pb + v db.
            pa, da, pb, db = p[:, [3, 0, 1, 2]], d[:, [3, 0, 1, 2]], p, d
            det = da[..., 1] * db[..., 0] - da[..., 0] * db[..., 1]
            ok &= np.all(np.abs(det) >= 1e-9, axis=1)
            r = pb - pa
            u = (r[..., 1] * db[..., 0] - r[..., 0] * db[..., 1]) / np.where(ok[:, None], det, 1.0)
            new = pa + u[..., None] * da
            alive &= ok & np.all(np.isfinite(new), axis=(1, 2))
            cur = np.where(alive[:, None, None], new, cur)   # a failed quad keeps finite corners
    return cur + off_arr, alive


def cell_px(corners_px: FloatArray, cells: int = 8) -> float:
    """Mean cell size (px) of the quad ``corners_px`` (4, 2) with ``cells`` cells along an edge."""
    c = np.asarray(corners_px, dtype=float).reshape(4, 2)
    return float(np.mean(np.linalg.norm(c[[1, 2, 3, 0]] - c, axis=1))) / cells


def move_limit_px(corners_px: FloatArray, max_move_cells: float, cells: int = 8) -> float:
    """How far (px) a refinement may move a corner of the coarse quad ``corners_px``: ``max_move_cells`` cells,
    at least 2 px."""
    return max(2.0, max_move_cells * cell_px(corners_px, cells))


def moved_px(coarse_px: FloatArray, refined_px: FloatArray) -> float:
    """The largest corner move (px) from ``coarse_px`` to ``refined_px`` (both (4, 2))."""
    return float(np.max(np.linalg.norm(np.asarray(refined_px) - np.asarray(coarse_px), axis=1)))


def refine_corners(gray: NDArray[np.uint8], corners_px: FloatArray, cells: int = 8,
                   passes: int = 2, max_move_cells: float = 0.5) -> FloatArray | None:
    """Refined (4, 2) corners of the dark square ``corners_px`` (any consistent winding), or None if
    the edges cannot be measured or a corner moved more than ``max_move_cells`` cells (at least 2 px).
    ``cells``: cells along an edge of the dark square (8 for tag36h11)."""
    return refine_corners_many(gray, [corners_px], cells, passes, max_move_cells)[0]


def refine_corners_many(gray: NDArray[np.uint8], corners_px: Sequence[FloatArray], cells: int = 8,
                        passes: int = 2, max_move_cells: float | Sequence[float] = 0.5) -> list[FloatArray | None]:
    """``refine_corners`` of several quads in one image, vectorised over them (the per-call numpy
    overhead, not the arithmetic, is most of a tag's cost): the same result per quad. ``max_move_cells``:
    one allowance for all quads or one per quad."""
    allowance = np.broadcast_to(np.asarray(max_move_cells, dtype=float), (len(corners_px),))
    h, w = gray.shape
    imgs: list[NDArray[np.float32]] = []
    coarse, offs, cells_px, index = [], [], [], []
    for k, corners in enumerate(corners_px):
        c = np.asarray(corners, dtype=float).reshape(4, 2)
        if not np.all(np.isfinite(c)):
            continue
        lo = np.floor(c.min(axis=0)).astype(int) - 8
        hi = np.ceil(c.max(axis=0)).astype(int) + 9
        x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
        x1, y1 = min(w, int(hi[0])), min(h, int(hi[1]))
        if x1 - x0 < 4 or y1 - y0 < 4:
            continue
        off = np.array([x0, y0], dtype=float)
        cell = cell_px(c, cells)
        if not math.isfinite(cell) or cell < 1.0:
            continue
        imgs.append(gray[y0:y1, x0:x1].astype(np.float32))
        coarse.append(c)
        offs.append(off)
        cells_px.append(cell)
        index.append(k)
    out: list[FloatArray | None] = [None] * len(corners_px)
    if not index:
        return out
    # Quads of similar size share a batch: the profiles are padded to the batch's largest quad.
    order = sorted(range(len(index)), key=lambda n: cells_px[n])
    start = 0
    while start < len(order):
        end = start + 1
        while end < len(order) and cells_px[order[end]] <= BATCH_SIZE_RATIO * cells_px[order[start]]:
            end += 1
        batch = order[start:end]
        refined, alive = _refine_batch([imgs[n] for n in batch], np.array([coarse[n] for n in batch]),
                                       np.array([offs[n] for n in batch])[:, None, :], np.array([cells_px[n] for n in batch]),
                                       passes)
        for m, n in enumerate(batch):
            if alive[m] and moved_px(coarse[n], refined[m]) <= max(2.0, allowance[index[n]] * cells_px[n]):
                out[index[n]] = np.asarray(refined[m], dtype=float)
        start = end
    return out
