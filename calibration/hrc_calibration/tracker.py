"""Skeleton tracker extrinsics ``T_base_tracker`` by point-set registration (the hand held at the EE).

Procedure: the arm holds still at N positions spread over the shared workspace (not on one line); at each,
the participant holds the tracked hand at the EE tool point for about a second. Each hold gives one pair:
the EE position from the kinematics (robot_base) and the tracker's hand positions during the hold (tracker
frame), reduced to their per-axis median (robust to the tracker's outliers and dropouts, NaN = not tracked).
The rigid transform that best maps the tracker points onto the base points (least squares, Kabsch/Umeyama
without scale) is ``T_base_tracker``; the residual is the RMS / max distance of the mapped points (mm).

Any fixed offset between the hand joint and the EE tool point (the hand is not inside the EE) is not
observable and ends up in the result: hold the hand the same way at every position.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hrc_calibration.extrinsics import Extrinsics
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray

MIN_POINTS = 3
MIN_SPREAD = 0.05
"""Positions whose second principal extent is below this fraction of the first lie (nearly) on a line."""
MIN_TRACKED_FRACTION = 0.5


class TrackerCalibrationError(InputError):
    """Input that cannot give T_base_tracker; the message says what to do."""


@dataclass(frozen=True)
class TrackerCalibration:
    T_base_tracker: FloatArray
    rms_mm: float
    max_mm: float
    points: int

    def extrinsics(self, parent_frame: str = "robot_base", child_frame: str = "tracker") -> Extrinsics:
        return Extrinsics(parent_frame, child_frame, self.T_base_tracker.copy(), method="hand_at_ee_point_registration",
                          residual={"translation_m": self.rms_mm / 1000.0, "max_translation_m": self.max_mm / 1000.0,
                                    "samples": float(self.points)})


def hold_position(samples_tracker: ArrayLike, index: int = 0) -> FloatArray:
    """Per-axis median of the tracker's hand positions (m, (k, 3)) during one hold; NaN rows are dropouts."""
    s = np.asarray(samples_tracker, dtype=float)
    if s.ndim != 2 or s.shape[1] != 3 or s.shape[0] == 0:
        raise TrackerCalibrationError(f"hold {index}: expected (k, 3) hand positions, got shape {s.shape}")
    ok = np.all(np.isfinite(s), axis=1)
    if ok.sum() < max(1, int(np.ceil(MIN_TRACKED_FRACTION * s.shape[0]))):
        raise TrackerCalibrationError(f"hold {index}: the hand was tracked in only {int(ok.sum())} of {s.shape[0]} "
                                      "frames; repeat the hold facing the tracker, the hand not hidden by the arm")
    out: FloatArray = np.median(s[ok], axis=0)
    return out


def register(p_base: Sequence[ArrayLike], p_tracker: Sequence[ArrayLike]) -> TrackerCalibration:
    """``T_base_tracker`` minimising sum |p_base - T p_tracker|^2 (rigid, no scale)."""
    if len(p_base) != len(p_tracker):
        raise TrackerCalibrationError(f"mismatched counts: {len(p_base)} EE positions but {len(p_tracker)} hand "
                                      "positions; record one hand position per EE position")
    A = np.asarray(p_base, dtype=float).reshape(-1, 3) if len(p_base) else np.zeros((0, 3))
    B = np.asarray(p_tracker, dtype=float).reshape(-1, 3) if len(p_tracker) else np.zeros((0, 3))
    if A.shape[0] < MIN_POINTS:
        raise TrackerCalibrationError(f"only {A.shape[0]} positions, need at least {MIN_POINTS} (8 or more spread "
                                      "over the workspace are recommended): add holds at further EE positions")
    for name, P in (("EE", A), ("hand", B)):
        bad = np.where(~np.all(np.isfinite(P), axis=1))[0]
        if bad.size:
            raise TrackerCalibrationError(f"{name} position {int(bad[0])} contains NaN or infinite values; "
                                          "drop or repeat that hold")
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    s = np.linalg.svd(A - ca, compute_uv=False)
    if s[0] < 1e-6 or s[1] / s[0] < MIN_SPREAD:
        raise TrackerCalibrationError("degenerate positions: the EE positions lie (nearly) on one line "
                                      f"(spread {0.0 if s[0] < 1e-6 else s[1] / s[0]:.3f} < {MIN_SPREAD}); "
                                      "add positions off that line (spread over the table and in height)")
    H = (B - cb).T @ (A - ca)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(Vt.T @ U.T)))])
    R = Vt.T @ D @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = ca - R @ cb
    d = np.linalg.norm(A - (B @ R.T + T[:3, 3]), axis=1) * 1000.0
    return TrackerCalibration(T, float(np.sqrt(np.mean(d ** 2))), float(d.max()), int(A.shape[0]))
