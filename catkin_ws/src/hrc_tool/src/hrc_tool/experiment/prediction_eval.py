"""Measure a predictor on scripted hand tracks: arrival latency, holding, false alarms.

The figures behind the predictor's defaults (scripts/tune_prediction) and its tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_tool.human.motion import TrackerNoise
from hrc_tool.human.tracks import HandTrack, visit_track
from hrc_tool.tool.prediction import GoalPredictor, PredictionParams

TABLE1_WP_XYZ = np.array([[0.45, -0.3, 0.035], [0.45, -0.1, 0.035], [0.45, 0.1, 0.035], [0.45, 0.3, 0.035]])
TABLE1_HOME_XYZ = np.array([0.9, 0.0, 0.15])


@dataclass(frozen=True)
class TrackScore:
    latencies_s: list[float]       # per dwell: arrival -> P(wp) above threshold for the rest of the dwell
    held_fraction: list[float]     # per dwell: longest run above threshold / dwell duration
    false_alarm_s: float           # mid-reach time with P > threshold on a WP that is not the target
    reach_s: float                 # total mid-reach time (true hand > transit_margin_m from both ends)


def run_track(params: PredictionParams, wp_xyz: FloatArray, track: HandTrack) -> tuple[FloatArray, FloatArray]:
    """Times and (n, N) probabilities of a predictor fed the delivered samples of `track`."""
    predictor = GoalPredictor(params, wp_xyz)
    times, probs = [], []
    for t, xyz, ok in zip(track.times_s, track.measured_xyz, track.delivered, strict=True):
        if ok:
            times.append(t)
            probs.append(predictor.update(float(t), xyz).probabilities)
    return np.asarray(times), np.asarray(probs)


def score_track(
    track: HandTrack, times: FloatArray, probs: FloatArray, threshold: float = 0.9, transit_margin_m: float = 0.06
) -> TrackScore:
    """Score one track. A reach counts as mid-transit where the true hand is more than
    transit_margin_m from both its start and end points (before that it is still at the WP)."""
    true_at = {float(t): x for t, x in zip(track.times_s, track.true_xyz, strict=True)}
    latencies, held = [], []
    false_alarm = 0.0
    reach_total = 0.0
    dt = np.diff(times, append=times[-1])
    for seg in track.segments:
        inside = (times >= seg.start_s) & (times < seg.end_s)
        if seg.kind == "reach":
            t_in = times[inside]
            if t_in.size == 0:
                continue
            x = np.array([true_at[float(t)] for t in t_in])
            mid = (np.linalg.norm(x - x[0], axis=1) > transit_margin_m) & (np.linalg.norm(x - x[-1], axis=1) > transit_margin_m)
            others = np.delete(probs[inside], seg.wp, axis=1) if seg.wp >= 0 else probs[inside]
            reach_total += float(np.sum(dt[inside][mid]))
            false_alarm += float(np.sum(dt[inside][mid & np.any(others > threshold, axis=1)]))
            continue
        if seg.wp < 0:
            continue
        above = probs[inside, seg.wp] > threshold
        t_in = times[inside]
        if above.size == 0 or not above[-1]:
            latencies.append(seg.end_s - seg.start_s)
        else:
            below = np.flatnonzero(~above)
            first_stable = 0 if below.size == 0 else below[-1] + 1
            latencies.append(float(t_in[first_stable] - seg.start_s))
        run = best = 0
        for a in above:
            run = run + 1 if a else 0
            best = max(best, run)
        held.append(best * float(np.median(np.diff(t_in))) / (seg.end_s - seg.start_s))
    return TrackScore(latencies, held, false_alarm, reach_total)


def table1_tracks(n: int, seed: int, noise: TrackerNoise | None, dwell_s: tuple[float, float] = (4.0, 10.0)) -> list[HandTrack]:
    rng = np.random.default_rng(seed)
    tracks = []
    for _ in range(n):
        order = rng.permutation(4)
        visits = [(int(w), float(rng.uniform(*dwell_s))) for w in order]
        tracks.append(visit_track(TABLE1_WP_XYZ, visits, TABLE1_HOME_XYZ, rng, noise=noise))
    return tracks
