"""Holds for the tracker calibration, found in two recorded time series (ROS-free).

Input: the EE position in robot_base (the robot's EE pose stream, ~100 Hz) and the tracked hand position in
the tracker frame (the raw tracker output, before ``T_base_tracker`` is applied; NaN = not tracked, ~30 Hz).
A **hold** is an interval in which the EE is still (its speed, measured over ``speed_window_s``, below
``still_speed_mps``) for at least ``min_still_s``; the first ``trim_start_s`` and last ``trim_end_s`` of it are
dropped (the operator brings the hand to the tool point after the arm stops and withdraws it before it moves).
Per hold: the EE position (median over the trimmed interval) and every hand sample in it, untracked ones as NaN,
i.e. what ``load_holds`` reads from a HOLDS.yaml, so ``hold_position`` and ``register`` run on it unchanged.

A hold is rejected (and counted) when its trimmed interval has fewer than ``min_hand_samples`` hand samples
(the tracker stream stopped or the hold was short) or the hand was tracked in fewer than
``MIN_TRACKED_FRACTION`` of them (the solver's own rule). Still intervals shorter than ``min_still_s`` are
counted as too short; gaps in the EE stream longer than ``max_gap_s`` end a still interval (unknown motion).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike

from hrc_calibration.tracker import MIN_POINTS, MIN_TRACKED_FRACTION, TrackerCalibrationError
from hrc_common.geometry import FloatArray


@dataclass(frozen=True)
class HoldParams:
    still_speed_mps: float = 0.005
    """EE speed (m/s) below which the arm counts as still; a 100 Hz arm at rest moves < 0.1 mm/s."""
    speed_window_s: float = 0.1
    """Speed = displacement over this window (s) / window: robust to jittery stamps and repeated samples."""
    min_still_s: float = 1.5
    """Shortest still interval (s, before trimming) that can be a hold."""
    trim_start_s: float = 0.5
    """Dropped at the start of each still interval (s): the hand still on its way to the tool point."""
    trim_end_s: float = 0.2
    """Dropped at the end (s): the hand leaving, the arm starting to move."""
    min_hand_samples: int = 15
    """Fewest hand samples (tracked or not) in the trimmed interval (0.5 s at 30 Hz)."""
    max_gap_s: float = 0.1
    """A longer gap between EE samples is unknown motion: it ends a still interval."""

    def __post_init__(self) -> None:
        for name in ("still_speed_mps", "speed_window_s", "min_still_s", "max_gap_s"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) <= 0.0:
                raise TrackerCalibrationError(f"hold parameter {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("trim_start_s", "trim_end_s"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0.0:
                raise TrackerCalibrationError(f"hold parameter {name} must be >= 0, got {getattr(self, name)!r}")
        if self.trim_start_s + self.trim_end_s >= self.min_still_s:
            raise TrackerCalibrationError(f"hold parameters: trim_start_s + trim_end_s ({self.trim_start_s} + "
                                          f"{self.trim_end_s} s) must be below min_still_s ({self.min_still_s} s)")
        if self.min_hand_samples < 1:
            raise TrackerCalibrationError(f"hold parameter min_hand_samples must be >= 1, got {self.min_hand_samples}")


@dataclass(frozen=True)
class Hold:
    start_s: float                  # trimmed interval, the streams' time base
    end_s: float
    ee_m: FloatArray                # (3,) robot_base
    hand_tracker_m: FloatArray      # (k, 3) tracker frame, NaN rows = not tracked


@dataclass(frozen=True)
class HoldSegmentation:
    holds: list[Hold]
    still_intervals: int = 0        # EE-still intervals found (kept or not)
    too_short: int = 0              # still for less than min_still_s
    too_few_samples: int = 0        # fewer than min_hand_samples hand samples
    untracked: int = 0              # hand tracked in under MIN_TRACKED_FRACTION of the samples
    params: HoldParams = field(default_factory=HoldParams)

    @property
    def rejected(self) -> int:
        return self.too_short + self.too_few_samples + self.untracked

    def summary(self) -> str:
        return (f"{len(self.holds)} holds kept of {self.still_intervals} still intervals; rejected: "
                f"{self.too_short} still < {self.params.min_still_s:g} s, {self.too_few_samples} with < "
                f"{self.params.min_hand_samples} hand samples, {self.untracked} with the hand tracked in < "
                f"{MIN_TRACKED_FRACTION:.0%} of the samples")

    def require(self, minimum: int = MIN_POINTS) -> list[Hold]:
        """The holds, or a TrackerCalibrationError saying what was found and what to do."""
        if len(self.holds) >= minimum:
            return self.holds
        if self.still_intervals == 0:
            raise TrackerCalibrationError(
                f"no hold found: the EE was never still (speed < {self.params.still_speed_mps * 1000:g} mm/s); "
                "check the EE topic, or stop the arm at each position for a few seconds")
        raise TrackerCalibrationError(
            f"only {len(self.holds)} usable holds, need at least {minimum} ({self.summary()}); hold the arm still "
            f"for at least {self.params.min_still_s:g} s per position with the hand tracked at the tool point, "
            "or loosen the hold parameters")


def _series(times: ArrayLike, values: ArrayLike, name: str) -> tuple[FloatArray, FloatArray]:
    t = np.asarray(times, dtype=float).reshape(-1)
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] != t.shape[0]:
        raise TrackerCalibrationError(f"{name}: expected {t.shape[0]} positions of 3 numbers, got shape {v.shape}")
    if not np.all(np.isfinite(t)):
        raise TrackerCalibrationError(f"{name}: times contain NaN or infinite values")
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def still_mask(t: FloatArray, p: FloatArray, params: HoldParams) -> FloatArray:
    """Per EE sample: True when the EE is still (speed over the window around it below the threshold)."""
    n = t.shape[0]
    if n < 2:
        return np.zeros(n, dtype=bool)
    half = params.speed_window_s / 2.0
    lo = np.searchsorted(t, t - half, side="left")
    hi = np.searchsorted(t, t + half, side="right") - 1
    span = t[hi] - t[lo]
    ok = np.all(np.isfinite(p), axis=1)
    dist = np.linalg.norm(p[hi] - p[lo], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = np.where(span > 0.0, dist / np.where(span > 0.0, span, 1.0), np.inf)
    still = ok & ok[lo] & ok[hi] & (speed < params.still_speed_mps) & (span >= 0.5 * params.speed_window_s)
    return np.asarray(still, dtype=bool)


def segment_holds(ee_times_s: ArrayLike, ee_base_m: ArrayLike, hand_times_s: ArrayLike,
                  hand_tracker_m: ArrayLike, params: HoldParams | None = None) -> HoldSegmentation:
    """The holds in an EE stream (robot_base) and a hand stream (tracker frame, NaN = not tracked)."""
    params = params or HoldParams()
    te, pe = _series(ee_times_s, ee_base_m, "EE positions")
    th, ph = _series(hand_times_s, hand_tracker_m, "hand positions")
    still = still_mask(te, pe, params)
    gap = np.zeros(te.shape[0], dtype=bool)
    gap[1:] = np.diff(te) > params.max_gap_s        # sample i follows a gap: a new interval starts there
    holds: list[Hold] = []
    intervals = short = few = untracked = 0
    i, n = 0, te.shape[0]
    while i < n:
        if not still[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and still[j + 1] and not gap[j + 1]:
            j += 1
        intervals += 1
        t0, t1 = te[i], te[j]
        i = j + 1
        if t1 - t0 < params.min_still_s:
            short += 1
            continue
        a, b = t0 + params.trim_start_s, t1 - params.trim_end_s
        ee_sel = (te >= a) & (te <= b)
        hand = ph[(th >= a) & (th <= b)]
        if hand.shape[0] < params.min_hand_samples:
            few += 1
            continue
        tracked = int(np.all(np.isfinite(hand), axis=1).sum())
        if tracked < max(1, int(np.ceil(MIN_TRACKED_FRACTION * hand.shape[0]))):
            untracked += 1
            continue
        holds.append(Hold(float(a), float(b), np.median(pe[ee_sel], axis=0), hand.copy()))
    return HoldSegmentation(holds, intervals, short, few, untracked, params)


# --- HOLDS.yaml ------------------------------------------------------------------------------------------

def holds_to_yaml(holds: Sequence[Hold], comment: str = "") -> str:
    """HOLDS.yaml text: ``holds: [{ee_m, hand_tracker_m (null = not tracked), start_s, end_s}, ...]``."""
    rows = []
    for h in holds:
        rows.append({"ee_m": [round(float(v), 6) for v in h.ee_m],
                     "hand_tracker_m": [None if not np.all(np.isfinite(p)) else [round(float(v), 6) for v in p]
                                        for p in h.hand_tracker_m],
                     "start_s": round(h.start_s, 6), "end_s": round(h.end_s, 6)})
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    return head + yaml.safe_dump({"holds": rows}, default_flow_style=None, sort_keys=False)


def save_holds(holds: Sequence[Hold], path: str | Path, comment: str = "") -> Path:
    path = Path(path)
    text = holds_to_yaml(holds, comment)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def load_holds(path: str | Path) -> tuple[list[FloatArray], list[FloatArray]]:
    """(EE positions (3,) robot_base, hand samples (k, 3) tracker frame with NaN = not tracked) per hold."""
    path = Path(path)
    doc = yaml.safe_load(path.read_text())
    holds = doc.get("holds") if isinstance(doc, dict) else None
    if not isinstance(holds, list):
        raise TrackerCalibrationError(f"{path}: expected a mapping with a list 'holds'")
    ee: list[FloatArray] = []
    hand: list[FloatArray] = []
    for i, h in enumerate(holds):
        try:
            ee.append(np.asarray(h["ee_m"], dtype=float).reshape(3))
            hand.append(np.array([[np.nan] * 3 if p is None else p for p in h["hand_tracker_m"]], dtype=float))
        except (KeyError, TypeError, ValueError) as exc:
            raise TrackerCalibrationError(f"{path}: holds[{i}]: expected ee_m (3 numbers) and hand_tracker_m "
                                          "(a list of [x, y, z])") from exc
    return ee, hand
