"""A learned goal-relative reach cue on top of the default predictor: a measured alternative, not in the tool.

A conditional logit over the goals with weights shared by every goal, so it applies to any WP layout: for goal g,
features of the hand's reach so far relative to g (the heading error of the displacement since the start S and of
the velocity, to g from S and from the hand; the progress (|S-g| - |Q-g|) / |S-g|; the share of |S-g| travelled),
and P(g | features) = softmax_g(w . f_g). ``signed`` keeps the sign of the heading errors (how a person's reaches
bend), otherwise their magnitude only. The cue is added, with a weight, to the log belief of the default profile
without its heading term (the cue replaces it). Fitted and scored on the Kinect v2 reaches by scripts/tune_prediction
(actor A's training reaches -> its validation reaches) and scripts/eval_prediction (actor A -> held-out actor B);
docs/design.md, section 6, has the figures.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hrc_common.geometry import FloatArray
from hrc_tool.tool.prediction import GoalPredictor, PredictionParams

MIN_MOVE_M = 0.01      # m: the cue is off until the hand is this far from S (xy) ...
FULL_MOVE_M = 0.03     # m: ... and at full weight from this far
MIN_SPEED_MPS = 0.05   # m/s: slower, the velocity's heading errors are 0 (no direction)
VELOCITY_SAMPLES = 2   # the velocity is the displacement over this many samples


def _wrap(angle: FloatArray) -> FloatArray:
    wrapped: FloatArray = np.arctan2(np.sin(angle), np.cos(angle))
    return wrapped


def cue_features(start: FloatArray, hand: FloatArray, velocity: FloatArray, goals: FloatArray,
                 signed: bool = False) -> tuple[FloatArray, float]:
    """((N, F) features per goal, the hand's xy distance from ``start`` in m). ``goals`` (N, 3), the rest (3,)."""
    d = hand[:2] - start[:2]
    moved = float(np.hypot(d[0], d[1]))
    to_goal = goals[:, :2] - start[:2]
    span = np.maximum(np.hypot(to_goal[:, 0], to_goal[:, 1]), 1e-6)
    goal_dir = np.arctan2(to_goal[:, 1], to_goal[:, 0])
    err_disp = _wrap(np.arctan2(d[1], d[0]) - goal_dir)
    hand_to_goal = goals[:, :2] - hand[:2]
    zero = np.zeros(len(goals))
    if float(np.hypot(velocity[0], velocity[1])) > MIN_SPEED_MPS:
        heading = float(np.arctan2(velocity[1], velocity[0]))
        err_vel, err_vel_hand = _wrap(heading - goal_dir), _wrap(heading - np.arctan2(hand_to_goal[:, 1], hand_to_goal[:, 0]))
    else:
        err_vel, err_vel_hand = zero, zero
    progress = (span - np.hypot(hand_to_goal[:, 0], hand_to_goal[:, 1])) / span
    share = moved / span
    if signed:
        cols = [err_disp, err_vel, err_vel_hand, err_disp**2, err_vel**2, err_vel_hand**2, progress, share, share**2]
    else:
        cols = [err_disp**2, err_vel**2, err_vel_hand**2, np.abs(err_disp), np.abs(err_vel_hand), progress, share, share**2]
    return np.column_stack(cols), moved


@dataclass(frozen=True)
class GoalCue:
    weights: FloatArray   # (F,) on the standardised features
    mean: FloatArray      # (F,) feature means of the training samples
    scale: FloatArray     # (F,) feature standard deviations
    signed: bool = False

    def log_likelihood(self, features: FloatArray) -> FloatArray:
        """(N,) log P(g | features), normalised over the goals."""
        z = ((features - self.mean) / self.scale) @ self.weights
        z = z - z.max()
        out: FloatArray = z - np.log(np.exp(z).sum())
        return out

    @classmethod
    def fit(cls, reaches: Sequence[tuple[FloatArray, int]], goals: FloatArray, rate_hz: float, signed: bool = False,
            l2: float = 1e-3, iterations: int = 2000, step: float = 0.3) -> GoalCue:
        """Maximum likelihood (gradient descent, L2 ``l2``) over every sample past MIN_MOVE_M of ``reaches``
        ((n, 3) positions in m at ``rate_hz``, true goal index) to ``goals``."""
        feats, labels = [], []
        for xyz, goal in reaches:
            for k in range(len(xyz)):
                j = max(0, k - VELOCITY_SAMPLES)
                f, moved = cue_features(xyz[0], xyz[k], _velocity(j / rate_hz, xyz[j], k / rate_hz, xyz[k]), goals, signed)
                if moved > MIN_MOVE_M:
                    feats.append(f)
                    labels.append(goal)
        if not feats:
            raise ValueError("no sample past MIN_MOVE_M to fit the cue on")
        x = np.array(feats)                      # (samples, N, F)
        flat = x.reshape(-1, x.shape[2])
        mean, scale = flat.mean(axis=0), flat.std(axis=0) + 1e-9
        xs = (x - mean) / scale
        onehot = np.eye(x.shape[1])[np.array(labels)]
        w = np.zeros(x.shape[2])
        for _ in range(iterations):
            z = xs @ w
            z -= z.max(axis=1, keepdims=True)
            p = np.exp(z)
            p /= p.sum(axis=1, keepdims=True)
            w -= step * (np.einsum("sg,sgf->f", p - onehot, xs) / len(labels) + l2 * w)
        return cls(w, mean, scale, signed)


def _velocity(t0: float, x0: FloatArray, t1: float, x1: FloatArray) -> FloatArray:
    """The displacement from (t0, x0) to (t1, x1) over the time between them, m/s (0 for no time): the fit's and the
    predictor's velocity, over the last VELOCITY_SAMPLES samples."""
    v: FloatArray = (x1 - x0) / (t1 - t0) if t1 > t0 else np.zeros(3)
    return v


class CuePredictor:
    """The default predictor without its heading term, plus ``weight`` x the cue (ramped in from MIN_MOVE_M to
    FULL_MOVE_M of displacement from the reach's start S)."""

    def __init__(self, params: PredictionParams, goals: FloatArray, cue: GoalCue, weight: float) -> None:
        self._predictor = GoalPredictor(dataclasses.replace(params, heading_sd_rad=0.0), goals)
        self._goals = np.asarray(goals, dtype=float)
        self._cue, self._weight = cue, weight
        self._recent: list[tuple[float, FloatArray]] = []

    def update(self, now: float, hand_xyz: FloatArray) -> FloatArray:
        """The (N,) probabilities after the sample ``hand_xyz`` (m) taken at ``now`` (s)."""
        belief = self._predictor.update(now, hand_xyz)
        hand = np.asarray(hand_xyz, dtype=float)
        self._recent = [*self._recent[-VELOCITY_SAMPLES:], (now, hand)]
        features, moved = cue_features(belief.start_point, hand, _velocity(*self._recent[0], now, hand), self._goals,
                                       self._cue.signed)
        if moved <= MIN_MOVE_M:
            return belief.probabilities
        ramp = min(1.0, (moved - MIN_MOVE_M) / (FULL_MOVE_M - MIN_MOVE_M))
        log_p = belief.log_probabilities + self._weight * ramp * self._cue.log_likelihood(features)
        p = np.exp(log_p - log_p.max())
        out: FloatArray = p / p.sum()
        return out
