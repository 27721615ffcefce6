"""Reach measures of simulated participants and of a recorded dataset, in the same (tracker) view.

Used by scripts/realism_check and the tests (docs/realism.md). A reach is a (n, 3) array of hand
positions sampled at `rate_hz`; its measures (`MEASURES`): duration (first to last sample, s), distance
(chord, m), chord / path length, peak speed (largest sample-to-sample speed, m/s) and the time of that
peak as a fraction of the duration (mid-interval time). On the participant's side the positions are the
working hand as the tracker delivered it (noise, latency, dropouts), cut at the reach's start and end
frames shifted by the tracker latency, so that the window holds the reach as the tracker saw it.

The dataset: intelligent-control-lab/Intent_Traj_Prediction, data/human_kinect.pkl (joblib; splits
train/valid/test with 'traj', lists of (n, 3) arrays in cm, Kinect camera frame, ~20 Hz, and 'action';
actions 0, 1, 3, 4, 6, 9 are reaches to six table items). Not part of this repository.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrc_common.geometry import FloatArray, transform_points
from hrc_tool.human.participant import ParticipantStep, SimulatedParticipant, run_until_done
from hrc_tool.human.participant_params import REACH_STARTED, REACHING, RETURNING
from hrc_tool.human.skeleton import INFERRED, JOINT_INDEX

MEASURES = ("duration_s", "distance_m", "chord_path", "peak_speed_mps", "peak_fraction")
DATASET_RATE_HZ = 20.0
DATASET_REACH_ACTIONS = (0, 1, 3, 4, 6, 9)
DATASET_HOWTO = ("get it with: git clone https://github.com/intelligent-control-lab/Intent_Traj_Prediction "
                 "(file data/human_kinect.pkl), then pass --data PATH or set HRC_KINECT_DATA")


def reach_measures(xyz: FloatArray, rate_hz: float) -> tuple[float, ...]:
    """The MEASURES of one reach (n >= 3 samples at rate_hz)."""
    xyz = np.asarray(xyz, dtype=float)
    steps = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    chord = float(np.linalg.norm(xyz[-1] - xyz[0]))
    k = int(np.argmax(steps))
    n = len(xyz)
    return ((n - 1) / rate_hz, chord, chord / max(float(steps.sum()), 1e-12), float(steps[k] * rate_hz),
            (k + 0.5) / (n - 1))


def load_dataset_reaches(path: str | Path) -> list[FloatArray]:
    """Every reach to the six items (all actors, all splits), m, as recorded."""
    import joblib  # the dataset's own format; only this loader needs it

    data = joblib.load(Path(path))
    return [np.asarray(t, dtype=float) / 100.0 for split in ("train", "valid", "test")
            for t, a in zip(data[split]["traj"], data[split]["action"], strict=True) if a in DATASET_REACH_ACTIONS]


def reach_windows(steps: Sequence[ParticipantStep]) -> list[tuple[int, int]]:
    """(first, last) frame of each reach: from its reach_started frame (hand still at the start) to the first
    frame that is not moving or starts the next reach (a withdrawal)."""
    segments, start = [], None
    for i, step in enumerate(steps):
        new_reach = any(e.kind == REACH_STARTED for e in step.events)
        if start is not None and (new_reach or step.state not in (REACHING, RETURNING)):
            segments.append((start, i))
            start = None
        if new_reach:
            start = i
    return segments


@dataclass
class ViewedReaches:
    measures: FloatArray          # (n_reaches, len(MEASURES)) tracker view
    true_measures: FloatArray     # (n_reaches, len(MEASURES)) noise-free hand, same windows (unshifted)
    skipped: int                  # reaches left out: the tracker lost the hand at an end or for > 20 % of it


def tracker_view_reaches(participant: SimulatedParticipant, steps: Sequence[ParticipantStep], rate_hz: float,
                         min_distance_m: float = 0.05, min_state: int = INFERRED) -> ViewedReaches:
    """Measures of every reach of a finished run, in the tracker's view (see the module docstring).

    Missing samples inside a reach (dropouts) are filled by linear interpolation; a reach whose first or
    last sample is missing, or more than 20 % of it, is skipped (counted), as a tracking gap would be.
    """
    joint = JOINT_INDEX[f"{participant.params.handedness}_hand"]
    T = participant.scene.T_base_tracker
    seen = np.full((len(steps), 3), np.nan)
    for i, s in enumerate(steps):
        if s.frame.tracking[joint] >= min_state and np.all(np.isfinite(s.frame.positions_m[joint])):
            seen[i] = transform_points(T, s.frame.positions_m[joint][None, :])[0]
    true = np.array([s.true_hand_xyz for s in steps])
    lag = int(np.ceil(participant.params.latency_s * rate_hz - 1e-9))  # frames the tracker's view lags
    rows, true_rows, skipped = [], [], 0
    for a, b in reach_windows(steps):
        if float(np.linalg.norm(true[b] - true[a])) < min_distance_m or b - a < 2:
            continue
        window = seen[a + lag:b + lag + 1]
        ok = np.all(np.isfinite(window), axis=1)
        if len(window) < b - a + 1 or not (ok[0] and ok[-1]) or np.sum(~ok) > 0.2 * len(window):
            skipped += 1
            continue
        if not ok.all():
            idx = np.arange(len(window))
            window = np.column_stack([np.interp(idx, idx[ok], window[ok, c]) for c in range(3)])
        rows.append(reach_measures(window, rate_hz))
        true_rows.append(reach_measures(true[a:b + 1], rate_hz))
    shape = (0, len(MEASURES))
    return ViewedReaches(np.array(rows) if rows else np.zeros(shape),
                         np.array(true_rows) if true_rows else np.zeros(shape), skipped)


def run_participants(make: Callable[[int], SimulatedParticipant], seeds: Sequence[int], rate_hz: float,
                     robot: Callable[[SimulatedParticipant], Any], max_duration_s: float = 300.0) -> ViewedReaches:
    """Run participant make(seed) for each seed with robot(participant) in lockstep at rate_hz; pooled reaches."""
    parts = []
    for seed in seeds:
        participant = make(seed)
        steps = run_until_done(participant, max_duration_s=max_duration_s, rate_hz=rate_hz, robot=robot(participant))
        parts.append(tracker_view_reaches(participant, steps, rate_hz))
    return ViewedReaches(np.concatenate([p.measures for p in parts]), np.concatenate([p.true_measures for p in parts]),
                         sum(p.skipped for p in parts))


def summary(values: FloatArray) -> tuple[float, float, float]:
    """(median, p5, p95) of the finite values."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(np.median(v)), float(np.percentile(v, 5)), float(np.percentile(v, 95))


def within_band(measures: FloatArray, reference: FloatArray) -> dict[str, tuple[float, float, float, bool]]:
    """Per measure: (median of `measures`, reference p5, reference p95, median within [p5, p95])."""
    out = {}
    for i, name in enumerate(MEASURES):
        median = summary(measures[:, i])[0]
        _, lo, hi = summary(reference[:, i])
        out[name] = (median, lo, hi, bool(lo <= median <= hi))
    return out
