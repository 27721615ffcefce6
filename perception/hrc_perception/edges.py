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
ALONG_STEP_PX = 1.0         # profile spacing along the edge, px
MAX_PROFILES = 100          # per edge
PEAK_WINDOW_PX = 2.0        # the edge is the centroid of the squared positive derivative within this of its peak
MIN_GOOD_FRACTION = 0.5     # of an edge's profiles with enough contrast, else the refinement gives up
CONTRAST_FRACTION = 0.3     # a profile's peak derivative below this fraction of the edge's median: unused


def _edge_lines(img: NDArray[np.float32], quad: FloatArray, reach: float) -> tuple[FloatArray, FloatArray] | None:
    """Lines (point (4, 2), unit direction (4, 2)) through the dark-to-bright transition of each edge i
    (corner i -> i + 1), searched ``reach`` px to either side along the outward normal; None if an
    edge has too few usable profiles. Vectorised over the four edges (one remap call)."""
    e = quad[[1, 2, 3, 0]] - quad
    lengths = np.sqrt(np.einsum("ij,ij->i", e, e))
    if np.any(lengths < 1e-6):
        return None
    normal = np.column_stack([e[:, 1], -e[:, 0]]) / lengths[:, None]
    inward = np.einsum("ij,ij->i", quad + 0.5 * e - quad.mean(axis=0), normal) < 0.0
    normal[inward] *= -1.0
    n_along = int(np.clip(lengths.max() / ALONG_STEP_PX, 6, MAX_PROFILES))
    t = np.linspace(0.12, 0.88, n_along)
    s = np.arange(-reach, reach + 1e-9, PROFILE_STEP_PX)
    base = quad[:, None, :] + t[None, :, None] * e[:, None, :]                       # (4, n, 2)
    pts = (base[:, :, None, :] + s[None, None, :, None] * normal[:, None, None, :]).astype(np.float32)
    prof = cv2.remap(img, pts[..., 0].reshape(4 * n_along, -1), pts[..., 1].reshape(4 * n_along, -1),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    d = np.diff(prof, axis=1).reshape(4, n_along, -1)                              # outward derivative
    s_mid = (0.5 * (s[1:] + s[:-1])).astype(np.float32)
    peak = np.argmax(d, axis=2)
    contrast = np.take_along_axis(d, peak[..., None], axis=2)[..., 0]
    half = int(round(PEAK_WINDOW_PX / PROFILE_STEP_PX))
    near = np.abs(np.arange(d.shape[2])[None, None, :] - peak[..., None]) <= half
    w = np.where(near, np.maximum(d, 0.0), 0.0) ** 2
    wsum = w.sum(axis=2)
    offset = (w * s_mid).sum(axis=2) / np.maximum(wsum, 1e-12)                     # (4, n)
    good = (contrast > 0) & (wsum > 0)
    med = np.array([np.median(c[g]) if g.any() else np.inf for c, g in zip(contrast, good, strict=True)])
    good &= contrast >= CONTRAST_FRACTION * med[:, None]
    if np.any(good.sum(axis=1) < max(3, MIN_GOOD_FRACTION * n_along)):
        return None
    # Weighted total-least-squares line per edge (weight = contrast): closed-form 2x2 principal axis.
    wt = np.where(good, contrast, 0.0).astype(float)
    p = base + offset[..., None] * normal[:, None, :]                                # (4, n, 2)
    W = wt.sum(axis=1)
    c = np.einsum("en,enk->ek", wt, p) / W[:, None]
    q = p - c[:, None, :]
    sxx = np.einsum("en,en->e", wt, q[..., 0] ** 2)
    syy = np.einsum("en,en->e", wt, q[..., 1] ** 2)
    sxy = np.einsum("en,en->e", wt, q[..., 0] * q[..., 1])
    ang = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return c, np.column_stack([np.cos(ang), np.sin(ang)])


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
        lines = _edge_lines(img, cur, reach)
        if lines is None:
            return None
        p, d = lines
        # Corner i = intersection of edge i - 1 and edge i: pa + u da = pb + v db.
        pa, da, pb, db = p[[3, 0, 1, 2]], d[[3, 0, 1, 2]], p, d
        det = da[:, 1] * db[:, 0] - da[:, 0] * db[:, 1]
        if np.any(np.abs(det) < 1e-9):
            return None
        r = pb - pa
        u = (r[:, 1] * db[:, 0] - r[:, 0] * db[:, 1]) / det
        cur = pa + u[:, None] * da
    out: FloatArray = np.asarray(cur + off, dtype=float)
    if float(np.max(np.linalg.norm(out - c, axis=1))) > max(2.0, 0.5 * cell):
        return None
    return out
