"""Closest distance between line segments (the arm's links and the human's forearms, as capsules).

A segment is a pair of points (a, b) in robot_base, metres; a == b is a point. Exact (clamped closest
points on both segments), no sampling, never NaN for finite input.
"""

from __future__ import annotations

import numpy as np

from hrc_common.geometry import FloatArray

_EPS = 1e-12


def segment_distance(p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray) -> float:
    """Euclidean distance between segment p0-p1 and segment q0-q1 (each may be degenerate: a point)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    if a <= _EPS and e <= _EPS:
        return float(np.linalg.norm(r))
    if a <= _EPS:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= _EPS:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            # Parallel segments (denom 0): any s works; take 0 and let the clamps below find t.
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > _EPS * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return float(np.linalg.norm(p0 + s * d1 - (q0 + t * d2)))


def segment_distances(p0: FloatArray, p1: FloatArray, q0: FloatArray, q1: FloatArray) -> FloatArray:
    """``segment_distance`` over arrays of segments (..., 3), broadcast against each other; same rule."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    a_ok, e_ok = a > _EPS, e > _EPS
    a_safe, e_safe = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    general = np.where(denom > _EPS * a * e, np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * general + f) / e_safe
    s = np.where(t < 0.0, np.clip(-c / a_safe, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), general))
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments (points), as in segment_distance.
    s = np.where(~a_ok, 0.0, np.where(~e_ok, np.clip(-c / a_safe, 0.0, 1.0), s))
    t = np.where(~a_ok, np.where(e_ok, np.clip(f / e_safe, 0.0, 1.0), 0.0), np.where(~e_ok, 0.0, t))
    gap = p0 + s[..., None] * d1 - (q0 + t[..., None] * d2)
    out: FloatArray = np.linalg.norm(gap, axis=-1)
    return out


def min_distance(robot: FloatArray, human: FloatArray) -> tuple[float, int, int]:
    """Smallest distance between any robot segment and any human segment: (distance m, robot index,
    human index). ``robot`` and ``human`` have shape (n, 2, 3); inf and (-1, -1) when either is empty."""
    if robot.shape[0] == 0 or human.shape[0] == 0:
        return float("inf"), -1, -1
    d = segment_distances(robot[:, None, 0], robot[:, None, 1], human[None, :, 0], human[None, :, 1])
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[i, j]), int(i), int(j)
