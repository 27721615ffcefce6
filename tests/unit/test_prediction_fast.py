"""The prediction's vectorised per-sample helpers against plain per-WP scalar math (and hand-computed cases).

GoalPredictor computes the WP regions' nearest points, distances, the heading term and the median filter
with a few numpy operations over all WPs at once (per-WP numpy calls on tiny arrays would dominate the
prediction's cost). These tests hold each helper to a one-WP-at-a-time formulation written from the
docstrings, so a faster rewrite cannot drift from what the module documents.
"""

import math
from collections import deque

import numpy as np
import pytest

from hrc_tool.tool.prediction import GoalPredictor, PredictionParams, log_normalize

HALF = (0.15, 0.035)   # the default WP region half extents, m


def _scene(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    wp = np.column_stack([rng.uniform(0.3, 0.6, n), rng.uniform(-0.5, 0.5, n), np.full(n, 0.035)])
    return wp, rng.uniform(-np.pi, np.pi, n)


def _region_point_scalar(q, centre, yaw, half) -> tuple[float, float, float]:
    """One WP: q's offset in the WP frame (u = (cos, sin), v = (-sin, cos)), clipped, back in xy."""
    c, s = math.cos(yaw), math.sin(yaw)
    rx, ry = q[0] - centre[0], q[1] - centre[1]
    lu = min(max(c * rx + s * ry, -half[0]), half[0])
    lv = min(max(-s * rx + c * ry, -half[1]), half[1])
    return centre[0] + c * lu - s * lv, centre[1] + s * lu + c * lv, centre[2]


def test_region_point_by_hand_at_45_degrees():
    # yaw 45 deg, q 0.1 m along +x from the centre: in the WP frame (0.0707, -0.0707); clipped across to
    # -0.035, so the nearest point is 0.0707 u - 0.035 v = (0.0707 * c + 0.035 * s, 0.0707 * s - 0.035 * c).
    predictor = GoalPredictor(PredictionParams(), np.array([[0.5, 0.0, 0.03]]), wp_yaw=np.array([math.pi / 4]))
    along, c = 0.1 / math.sqrt(2), 1 / math.sqrt(2)
    expected = [0.5 + along * c + 0.035 * c, along * c - 0.035 * c, 0.03]
    np.testing.assert_allclose(predictor.region_points(np.array([0.6, 0.0, 0.2]))[0], expected, atol=1e-12)


@pytest.mark.parametrize("half", [HALF, (0.0, 0.0), (0.05, 0.2)])
@pytest.mark.parametrize("n", [1, 4, 64])
def test_region_points_and_distances_equal_the_per_wp_scalar_math(n, half):
    wp, yaw = _scene(n, seed=n)
    predictor = GoalPredictor(PredictionParams(goal_half_extent_m=half), wp, wp_yaw=yaw)
    rng = np.random.default_rng(7)
    for q in np.column_stack([rng.uniform(0.2, 0.7, 50), rng.uniform(-0.6, 0.6, 50), rng.uniform(0.0, 0.4, 50)]):
        expected = np.array([_region_point_scalar(q, wp[i], yaw[i], half) for i in range(n)])
        np.testing.assert_allclose(predictor.region_points(q), expected, rtol=0, atol=1e-14)
        distances = [math.dist(q, point) for point in expected]
        np.testing.assert_allclose(predictor._region_distance(q), distances, rtol=0, atol=1e-14)


def _heading_scalar(q, start, region_xy, params: PredictionParams) -> tuple[list[float], float]:
    """One goal at a time: the signed angle from the start->goal direction to the start->hand direction,
    minus the curvature bias (fading with the share of the way covered), wrapped, in a Gaussian mixed with
    the outlier floor, ramped in between heading_min_m and heading_full_m."""
    dx, dy = q[0] - start[0], q[1] - start[1]
    moved = math.hypot(dx, dy)
    weight = min(1.0, (moved - params.heading_min_m) / (params.heading_full_m - params.heading_min_m))
    out = []
    for gx, gy in zip(region_xy[0] - start[0], region_xy[1] - start[1], strict=True):
        angle = math.atan2(gx * dy - gy * dx, gx * dx + gy * dy)
        expected = params.curvature_bias_rad * (1.0 - min(1.0, max(0.0, moved / max(math.hypot(gx, gy), 1e-6))))
        err = math.remainder(angle - expected, 2 * math.pi)
        out.append(weight * float(np.logaddexp(-0.5 * (err / params.heading_sd_rad) ** 2, math.log(params.heading_outlier))))
    return out, weight * math.log(params.heading_outlier)


@pytest.mark.parametrize("bias", [0.0, -0.35, 1.2])
def test_heading_equals_the_per_goal_scalar_math(bias):
    wp, yaw = _scene(13, seed=3)
    params = PredictionParams(curvature_bias_rad=bias)
    predictor = GoalPredictor(params, wp, wp_yaw=yaw)
    start = np.array([0.1, 0.05, 0.3])
    predictor.update(0.0, start)   # the first sample anchors the reach at S = start
    assert predictor._reach is not None and np.array_equal(predictor._reach.start, start)
    rng = np.random.default_rng(11)
    checked = 0
    for q in start + np.column_stack([rng.uniform(-0.2, 0.4, 40), rng.uniform(-0.4, 0.4, 40), np.zeros(40)]):
        heading, none = predictor._heading(q)
        xy = predictor._region_xy(q)
        expected, expected_none = _heading_scalar(q, start, xy, params)
        assert heading is not None
        np.testing.assert_allclose(heading, expected, rtol=0, atol=1e-12)
        assert none == pytest.approx(expected_none, abs=1e-15)
        checked += 1
    assert checked == 40
    # Within heading_min_m of S: no heading term at all.
    assert predictor._heading(start + [0.005, 0.005, 0.0]) == (None, 0.0)


@pytest.mark.parametrize("window", [1, 2, 3, 4, 5, 6])
def test_median_filter_equals_numpy_median(window):
    predictor = GoalPredictor(PredictionParams(filter_window=window, evidence_window=0), _scene(4, 0)[0])
    samples = np.random.default_rng(window).normal(0.0, 0.1, (12, 3))
    for k, sample in enumerate(samples):
        predictor._raw.append(sample)
        last = samples[max(0, k + 1 - window):k + 1]
        assert np.array_equal(predictor._median(window), np.median(last, axis=0))
    # A shorter window than the deque holds (evidence_window below filter_window): the last samples only.
    predictor._raw = deque(samples[:6], maxlen=6)
    assert np.array_equal(predictor._median(3), np.median(samples[3:6], axis=0))


def test_log_normalize_by_hand_and_far_from_zero():
    # log([1, 2, 1] / 4)
    np.testing.assert_allclose(log_normalize(np.log([1.0, 2.0, 1.0])), np.log([0.25, 0.5, 0.25]), rtol=0, atol=1e-15)
    shifted = log_normalize(np.array([-1000.0, -1000.0 + math.log(3.0)]))   # exp underflows without the shift
    np.testing.assert_allclose(np.exp(shifted), [0.25, 0.75], rtol=0, atol=1e-12)   # ulp(1000) ~ 1e-13
