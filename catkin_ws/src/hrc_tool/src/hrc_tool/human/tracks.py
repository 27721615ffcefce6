"""Scripted hand scenarios: a visit sequence of WPs turned into a timed 30 Hz hand track.

Used to measure the predictor (scripts/tune_prediction, hrc_tool.experiment.prediction_eval) and by
the tests; `work_point` (where on a WP the hand works) is shared with the simulated participant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hrc_common.geometry import FloatArray
from hrc_tool.human.motion import TrackerNoise, min_jerk


@dataclass(frozen=True)
class Segment:
    kind: str          # "reach" or "dwell"
    wp: int            # target WP of a reach / WP of a dwell (-1 = home)
    start_s: float
    end_s: float


@dataclass(frozen=True)
class HandTrack:
    times_s: FloatArray        # (n,)
    true_xyz: FloatArray       # (n, 3) noise-free hand
    measured_xyz: FloatArray   # (n, 3) with tracker noise
    delivered: NDArray[np.bool_]  # (n,) bool: sample reached the tool (not dropped)
    segments: tuple[Segment, ...]


def work_point(wp_xyz: FloatArray, offset_xyz: FloatArray) -> FloatArray:
    point: FloatArray = np.asarray(wp_xyz, dtype=float) + np.asarray(offset_xyz, dtype=float)
    return point


def visit_track(
    wp_xyz: FloatArray,
    visits: list[tuple[int, float]],
    home_xyz: FloatArray,
    rng: np.random.Generator,
    reach_s: tuple[float, float] = (0.5, 1.5),
    hover_m: float = 0.085,
    work_jitter_m: float = 0.02,
    rate_hz: float = 30.0,
    noise: TrackerNoise | None = None,
    home_dwell_s: float = 1.0,
) -> HandTrack:
    """Hand starts at home, visits (wp, dwell_s) in order with min-jerk reaches, returns home.

    The working hand stands `hover_m` above the WP centre, displaced by up to `work_jitter_m`.
    """
    wp_xyz = np.asarray(wp_xyz, dtype=float)
    times: list[NDArray[np.floating[Any]]] = []
    points: list[FloatArray] = []
    segments: list[Segment] = []
    dt = 1.0 / rate_hz
    t = 0.0
    pos = np.asarray(home_xyz, dtype=float)

    def hold(p: FloatArray, duration: float, wp: int) -> None:
        nonlocal t
        ts = np.arange(t, t + duration, dt)
        times.append(ts)
        points.append(np.repeat(p[None, :], ts.size, axis=0))
        segments.append(Segment("dwell", wp, t, t + duration))
        t = t + ts.size * dt

    def reach(p_to: FloatArray, wp: int) -> None:
        nonlocal t, pos
        duration = float(rng.uniform(*reach_s))
        ts = np.arange(t, t + duration, dt)
        times.append(ts)
        points.append(min_jerk(pos, p_to, duration, ts - t))
        segments.append(Segment("reach", wp, t, t + duration))
        t = t + ts.size * dt
        pos = p_to

    hold(pos, home_dwell_s, -1)
    for wp, dwell_s in visits:
        offset = np.array([*rng.uniform(-work_jitter_m, work_jitter_m, 2), hover_m])
        reach(work_point(wp_xyz[wp], offset), wp)
        hold(pos, dwell_s, wp)
    reach(np.asarray(home_xyz, dtype=float), -1)
    hold(pos, home_dwell_s, -1)
    all_t = np.concatenate(times)
    true_xyz = np.concatenate(points)
    if noise is None:
        measured, delivered = true_xyz.copy(), np.ones(all_t.size, dtype=bool)
    else:
        measured, delivered = noise.apply(rng, true_xyz)
    return HandTrack(all_t, true_xyz, measured, delivered, tuple(segments))
