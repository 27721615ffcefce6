"""Sub-pixel tag corners from the four edges of the black square (ROS-free).

The coarse corners of a contour-based detection (about a pixel off) are refined like this: along each
edge of the quad, short intensity profiles are sampled across the edge (bilinear, on the grey image,
pixel-centre convention); on each profile the edge is where the intensity rises fastest from the
black square to the white border (centroid of the squared positive derivative around its peak); a line is
fitted through those points (weighted total least squares, weight = edge contrast) and adjacent lines
are intersected. Two passes, the second on a narrower band around the first pass's lines.

Only the black-to-white transition counts, so a neighbouring data-cell edge (white to black going
outward) does not pull the line; profiles reach at most half a cell to either side. Profiles of
little contrast (an occluded or washed-out stretch of the edge) get no weight; an edge with too few
usable profiles makes the refinement give up (``None``), and so does a result that moved a corner
more than half a cell away from the coarse one.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray

PROFILE_STEP_PX = 0.25      # sample spacing across the edge, px
ALONG_STEP_PX = 0.5         # profile spacing along the edge, px
MAX_PROFILES = 200          # per edge
PEAK_WINDOW_PX = 2.0        # the edge is the centroid of the squared positive derivative within this of its peak
MIN_GOOD_FRACTION = 0.5     # of an edge's profiles with enough contrast, else the refinement gives up
CONTRAST_FRACTION = 0.3     # a profile's peak derivative below this fraction of the edge's median: unused


def _edge_points(img: NDArray[np.float32], quad: FloatArray, reach: float) -> list[tuple[FloatArray, FloatArray]] | None:
    """Per edge i (corner i -> i + 1): (points (n, 2), weights (n,)) on the dark-to-bright transition,
    searched ``reach`` px to either side along the outward normal. One remap call for all four edges."""
    a, b = quad, np.roll(quad, -1, axis=0)
    e = b - a
    lengths = np.linalg.norm(e, axis=1)
    normal = np.column_stack([e[:, 1], -e[:, 0]]) / np.maximum(lengths, 1e-9)[:, None]
    outward = np.sum((0.5 * (a + b) - quad.mean(axis=0)) * normal, axis=1) < 0.0
    normal[outward] *= -1.0
    n_along = int(np.clip(lengths.max() / ALONG_STEP_PX, 6, MAX_PROFILES))
    t = np.linspace(0.12, 0.88, n_along)
    s = np.arange(-reach, reach + 1e-9, PROFILE_STEP_PX)
    base = a[:, None, :] + t[None, :, None] * e[:, None, :]                          # (4, n, 2)
    pts = base[:, :, None, :] + s[None, None, :, None] * normal[:, None, None, :]    # (4, n, k, 2)
    flat = pts.reshape(4 * n_along, len(s), 2).astype(np.float32)
    prof = cv2.remap(img, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    d = np.diff(prof.astype(float), axis=1)                                         # outward derivative
    s_mid = 0.5 * (s[1:] + s[:-1])
    peak = np.argmax(d, axis=1)
    contrast = d[np.arange(len(d)), peak]
    half = int(round(PEAK_WINDOW_PX / PROFILE_STEP_PX))
    near = np.abs(np.arange(d.shape[1])[None, :] - peak[:, None]) <= half
    w = np.where(near, np.clip(d, 0.0, None), 0.0) ** 2
    wsum = w.sum(axis=1)
    offset = (w * s_mid[None, :]).sum(axis=1) / np.maximum(wsum, 1e-12)
    out = []
    for i in range(4):
        sl = slice(i * n_along, (i + 1) * n_along)
        c_i, ws_i = contrast[sl], wsum[sl]
        good = (c_i > 0) & (ws_i > 0)
        if not np.any(good):
            return None
        good &= c_i >= CONTRAST_FRACTION * float(np.median(c_i[good]))
        if good.sum() < max(3, MIN_GOOD_FRACTION * n_along):
            return None
        out.append((base[i][good] + offset[sl][good, None] * normal[i][None, :], c_i[good]))
    return out


def _fit_line(pts: FloatArray, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(point on the line, unit direction) of the weighted total-least-squares line through ``pts``."""
    c = (w[:, None] * pts).sum(axis=0) / w.sum()
    q = pts - c
    cov = (w[:, None, None] * q[:, :, None] * q[:, None, :]).sum(axis=0)
    vals, vecs = np.linalg.eigh(cov)
    return c, vecs[:, int(np.argmax(vals))]


def _intersect(p1: FloatArray, d1: FloatArray, p2: FloatArray, d2: FloatArray) -> FloatArray | None:
    A = np.column_stack([d1, -d2])
    if abs(float(np.linalg.det(A))) < 1e-9:
        return None
    ab = np.linalg.solve(A, p2 - p1)
    return np.asarray(p1 + ab[0] * d1, dtype=float)


def refine_corners(gray: NDArray[np.uint8], corners_px: FloatArray, cells: int = 8,
                   passes: int = 2) -> FloatArray | None:
    """Refined (4, 2) corners of the dark square ``corners_px`` (any consistent winding), or None if
    the edges cannot be measured. ``cells``: cells along an edge of the dark square (8 for tag36h11)."""
    c = np.asarray(corners_px, dtype=float).reshape(4, 2)
    if not np.all(np.isfinite(c)):
        return None
    h, w = gray.shape
    lo = np.floor(c.min(axis=0)).astype(int) - 8
    hi = np.ceil(c.max(axis=0)).astype(int) + 9
    x0, y0 = max(0, int(lo[0])), max(0, int(lo[1]))
    x1, y1 = min(w, int(hi[0])), min(h, int(hi[1]))
    if x1 - x0 < 4 or y1 - y0 < 4:
        return None
    img = gray[y0:y1, x0:x1].astype(np.float32)
    off = np.array([x0, y0], dtype=float)
    cur = c - off
    cell = float(np.mean([np.linalg.norm(cur[(i + 1) % 4] - cur[i]) for i in range(4)])) / cells
    if not math.isfinite(cell) or cell < 1.0:
        return None
    for k in range(passes):
        reach = max(2.0, min(0.8 * cell, 6.0)) if k == 0 else max(1.0, min(0.35 * cell, 3.0))
        edges = _edge_points(img, cur, reach)
        if edges is None:
            return None
        lines = [_fit_line(*got) for got in edges]
        new = []
        for i in range(4):
            p = _intersect(*lines[(i - 1) % 4], *lines[i])
            if p is None:
                return None
            new.append(p)
        cur = np.array(new)
    out: FloatArray = np.asarray(cur + off, dtype=float)
    if float(np.max(np.linalg.norm(out - c, axis=1))) > max(2.0, 0.5 * cell):
        return None
    return out
