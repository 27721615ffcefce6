"""The learned goal-relative cue (hrc_tool.experiment.goal_cue): its features by hand, a fit that recovers a known
rule, and the predictor falling back to the default belief before the hand has moved."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrc_tool.experiment.goal_cue import MIN_MOVE_M, CuePredictor, GoalCue, cue_features
from hrc_tool.tool.prediction import GoalPredictor, PredictionParams

GOALS = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def test_features_of_a_hand_heading_straight_for_goal_0_are_hand_computed() -> None:
    """S = origin, hand at x = 0.1 moving along +x. Goal 0 (1, 0): every heading error 0, progress (1 - 0.9) / 1,
    share 0.1. Goal 1 (0, 1): displacement and velocity -90 deg off its direction from S; from the hand it lies
    at atan2(1, -0.1) = 90 deg + atan(0.1); progress (1 - sqrt(1.01)) / 1; share 0.1."""
    f, moved = cue_features(np.zeros(3), np.array([0.1, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), GOALS)
    assert moved == pytest.approx(0.1)
    assert f[0] == pytest.approx([0, 0, 0, 0, 0, 0.1, 0.1, 0.01])
    e_hand = math.pi / 2 + math.atan(0.1)
    assert f[1] == pytest.approx([(math.pi / 2) ** 2, (math.pi / 2) ** 2, e_hand**2, math.pi / 2, e_hand,
                                  1 - math.sqrt(1.01), 0.1, 0.01])
    signed, _ = cue_features(np.zeros(3), np.array([0.1, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), GOALS, signed=True)
    assert signed[1, :3] == pytest.approx([-math.pi / 2, -math.pi / 2, -e_hand])


def test_a_slow_hand_has_no_velocity_heading() -> None:
    f, _ = cue_features(np.zeros(3), np.array([0.1, 0.0, 0.0]), np.array([0.0, 0.01, 0.0]), GOALS)
    assert f[1, 1] == 0.0 and f[1, 2] == 0.0 and f[1, 0] == pytest.approx((math.pi / 2) ** 2)


def _straight_reach(goal: np.ndarray, n: int = 20) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return s * goal[None, :]


def test_the_fit_learns_that_the_goal_is_the_one_the_hand_heads_for() -> None:
    """Ground truth: straight reaches from the origin to one of three goals. Fitted on them, the cue's most likely
    goal mid-reach of a new straight reach to each goal is that goal, and more so than uniform."""
    goals = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [-0.5, 0.0, 0.0]])
    cue = GoalCue.fit([(_straight_reach(g), i) for i, g in enumerate(goals)] * 2, goals, rate_hz=20.0)
    for i, g in enumerate(goals):
        hand = 0.3 * g
        ll = cue.log_likelihood(cue_features(np.zeros(3), hand, g, goals)[0])
        assert int(ll.argmax()) == i and ll[i] > math.log(1 / 3)
        assert np.exp(ll).sum() == pytest.approx(1.0)


def test_the_fit_needs_a_hand_that_moved() -> None:
    with pytest.raises(ValueError, match="no sample past MIN_MOVE_M"):
        GoalCue.fit([(np.zeros((5, 3)), 0)], GOALS, rate_hz=20.0)


def test_before_the_hand_moves_the_predictor_is_the_default_without_its_heading_term() -> None:
    params = PredictionParams(goal_half_extent_m=(0.0, 0.0))
    cue = GoalCue(np.ones(8), np.zeros(8), np.ones(8))
    predictor = CuePredictor(params, GOALS, cue, weight=1.0)
    plain = GoalPredictor(PredictionParams(goal_half_extent_m=(0.0, 0.0), heading_sd_rad=0.0), GOALS)
    for k in range(5):
        hand = np.array([0.5 * MIN_MOVE_M * k / 4, 0.0, 0.0])
        assert predictor.update(0.05 * k, hand) == pytest.approx(plain.update(0.05 * k, hand).probabilities)
