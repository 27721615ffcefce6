"""Prediction on real reaches: the re-anchored reach keeps its progress since S, the evidence takes a shorter
median than the rest/leave filter, and mid-reach (away from every WP) the raw hand. Hand-computed, pencil-and-paper
cases."""

import numpy as np
import pytest

from hrc_tool.tool.prediction import GoalPredictor, PredictionParams

# Two point goals 1 m either side of the origin along x.
GOALS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
RATE_HZ = 20.0


def _bare(**kw: object) -> PredictionParams:
    """The recursive filter with only the progress evidence: no heading, hazard, "none" or regions."""
    values: dict[str, object] = dict(beta=40.0, heading_sd_rad=0.0, switch_rate_hz=0.0, none_prior=0.0,
                                     goal_half_extent_m=(0.0, 0.0), reach_window=0)
    values.update(kw)
    return PredictionParams(**values)  # type: ignore[arg-type]


def test_a_re_anchored_reach_counts_the_progress_made_while_leaving_the_rest_point():
    predictor = GoalPredictor(_bare(filter_window=1, evidence_window=0), GOALS)
    for k in range(10):  # 0.5 s at rest at the origin: a rest point (rest_time_s 0.2)
        belief = predictor.update(k / RATE_HZ, [0.0, 0.0, 0.0])
    assert not belief.new_reach
    belief = predictor.update(10 / RATE_HZ, [0.06, 0.0, 0.0])  # 6 cm out: past leave_radius_m 0.05
    assert belief.new_reach
    np.testing.assert_allclose(belief.start_point, [0.0, 0.0, 0.0])
    # Evidence from S = origin, as Eq. 1: beta ((|S-g0| - |Q-g0|) - (|S-g1| - |Q-g1|)) = 40 (0.06 + 0.06) = 4.8.
    # (Before: the belief restarted at the prior on this sample, P = 0.5.)
    expected = 1.0 / (1.0 + np.exp(-4.8))
    assert belief.probabilities[0] == pytest.approx(expected, abs=1e-9)


def test_the_evidence_takes_the_median_of_the_last_evidence_window_samples():
    xs = [0.0, 0.0, 0.0, 0.02, 0.04]
    out = {}
    for window in (3, 5):
        # leave_radius_m 1 km: no re-anchoring; one reach from the first sample (x = 0).
        predictor = GoalPredictor(_bare(filter_window=5, evidence_window=window, leave_radius_m=1e3), GOALS)
        for k, x in enumerate(xs):
            belief = predictor.update(k / RATE_HZ, [x, 0.0, 0.0])
        out[window] = belief
    # Median of the last 3 x: 0.02 -> log odds 40 * 2 * 0.02 = 1.6. Of all 5: 0 -> no progress, P = 0.5.
    assert out[3].probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-1.6)), abs=1e-9)
    assert out[5].probabilities[0] == pytest.approx(0.5, abs=1e-9)
    # The rest / leave logic still sees the 5-sample median.
    np.testing.assert_allclose(out[3].hand, [0.0, 0.0, 0.0])


def test_evidence_window_must_not_be_negative():
    with pytest.raises(ValueError, match="evidence_window >= 0"):
        PredictionParams(evidence_window=-1)



def test_mid_reach_the_evidence_is_the_raw_hand_and_near_a_wp_its_median():
    """The same five samples as above (x = 0, 0, 0, 0.02, 0.04 m, goals at x = +-1 m). With reach_window 1 and the
    hand 0.96 m from the nearest goal (past reach_radius_m 0.15) the evidence is the raw x = 0.04: log odds
    40 * 2 * 0.04 = 3.2. With reach_radius_m 2 the hand is "near a WP" throughout and the evidence keeps the
    5-sample median, x = 0: P = 0.5. The rest / leave logic sees the 5-sample median either way."""
    xs = [0.0, 0.0, 0.0, 0.02, 0.04]
    out = {}
    for radius in (0.15, 2.0):
        predictor = GoalPredictor(_bare(filter_window=5, evidence_window=5, reach_window=1, reach_radius_m=radius,
                                        leave_radius_m=1e3), GOALS)
        for k, x in enumerate(xs):
            belief = predictor.update(k / RATE_HZ, [x, 0.0, 0.0])
        out[radius] = belief
    assert out[0.15].probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-3.2)), abs=1e-9)
    assert out[2.0].probabilities[0] == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(out[0.15].hand, [0.0, 0.0, 0.0])


def test_a_change_of_evidence_source_keeps_eq1_at_the_current_point():
    """The evidence telescopes on whichever point it is computed: Eq. 1 at the evidence point. Goals at x = +-1 m,
    reach_radius_m 0.15; the hand steps x = 0.80 (x5), then 0.90 (x3). The 5-sample median (the rest / leave
    filter, which decides "near") reaches 0.90 on the third 0.90 sample: from then on the hand is 0.10 m from goal 0,
    near it, and the evidence is the median 0.90. Before, mid-reach, it was the raw hand (0.90 on the two samples
    before). Either way the log odds are Eq. 1's 40 * ((|S-g0| - |Q-g0|) - (|S-g1| - |Q-g1|)) = 40 * 2 * 0.10 = 8
    from S = 0.80 (no double count at the switch)."""
    predictor = GoalPredictor(_bare(filter_window=5, evidence_window=5, reach_window=1, leave_radius_m=1e3), GOALS)
    xs = [0.80] * 5 + [0.90] * 3
    beliefs = [predictor.update(k / RATE_HZ, [x, 0.0, 0.0]) for k, x in enumerate(xs)]
    expected = 1.0 / (1.0 + np.exp(-8.0))
    np.testing.assert_allclose(beliefs[-1].hand, [0.90, 0.0, 0.0])
    for b in beliefs[5:]:   # raw 0.90 (mid-reach), raw 0.90, then the median 0.90 (near goal 0)
        assert b.probabilities[0] == pytest.approx(expected, abs=1e-9)


def test_reach_window_and_radius_must_not_be_negative():
    with pytest.raises(ValueError, match="reach_window and reach_radius_m must be >= 0"):
        PredictionParams(reach_window=-1)
    with pytest.raises(ValueError, match="reach_window and reach_radius_m must be >= 0"):
        PredictionParams(reach_radius_m=-0.1)


def test_a_raw_sample_farther_than_reach_gate_from_the_filtered_hand_is_an_outlier():
    """Goals at x = +-1 m, one reach from x = 0 (1 m from both: away from every WP). Four samples at x = 0, then one
    at x = 0.3: the 5-sample median (the filtered hand) stays at 0, and the raw sample is 0.3 m from it. Past
    reach_gate_m 0.1 it is an outlier and the evidence keeps the median: no progress, P = 0.5. Without the gate
    (0), or with a gate wider than 0.3 m, the evidence is the raw x = 0.3: log odds 40 * 2 * 0.3 = 24."""
    out = {}
    for gate in (0.1, 0.0, 0.5):
        predictor = GoalPredictor(_bare(filter_window=5, evidence_window=5, reach_window=1, reach_gate_m=gate,
                                        leave_radius_m=1e3), GOALS)
        for k, x in enumerate([0.0, 0.0, 0.0, 0.0, 0.3]):
            belief = predictor.update(k / RATE_HZ, [x, 0.0, 0.0])
        out[gate] = belief.probabilities[0]
    assert out[0.1] == pytest.approx(0.5, abs=1e-9)
    assert out[0.0] == pytest.approx(1.0 / (1.0 + np.exp(-24.0)), abs=1e-9)
    assert out[0.5] == out[0.0]


def _reach_from(goal_radius_m: float) -> tuple[float, np.ndarray]:
    """The hand rests at x = -0.9 (0.1 m from goal 1 at x = -1) for 0.5 s, then moves +x at 3 cm a sample for six
    samples (-0.87 ... -0.72). The 5-sample median leaves the rest point by more than leave_radius_m 0.05 on the
    fourth (median -0.84): a new reach from S = -0.8985 (the rest point eased 5 % towards the median -0.87 on the
    third). Returns P(goal 0) and S after the sixth sample (median -0.78, raw -0.72)."""
    predictor = GoalPredictor(_bare(filter_window=5, evidence_window=5, reach_window=1, goal_radius_m=goal_radius_m), GOALS)
    xs = [-0.9] * 10 + [-0.9 + 0.03 * k for k in range(1, 7)]
    for k, x in enumerate(xs):
        belief = predictor.update(k / RATE_HZ, [x, 0.0, 0.0])
    return float(belief.probabilities[0]), belief.start_point


def test_a_reach_that_leaves_a_wp_keeps_the_median_mid_reach_and_one_from_a_rest_away_takes_the_raw_hand():
    """Eq. 1 from S = -0.8985 (log odds 40 * ((|S-g0| - |Q-g0|) - (|S-g1| - |Q-g1|)) = 40 * 2 * (Q - S)). With
    goal_radius_m 0.15 the rest at -0.9 is at goal 1 (0.1 m away): the reach leaves a WP and, mid-reach (the median
    -0.78 is 0.22 m from goal 1, past reach_radius_m 0.15), the evidence stays the median: 40 * 2 * 0.1185 = 9.48.
    With goal_radius_m 0.05 the same rest is away from every WP: the evidence is the raw -0.72, 40 * 2 * 0.1785 =
    14.28."""
    p_from_wp, start = _reach_from(0.15)
    np.testing.assert_allclose(start, [-0.8985, 0.0, 0.0], atol=1e-12)
    assert p_from_wp == pytest.approx(1.0 / (1.0 + np.exp(-9.48)), abs=1e-9)
    p_from_away, start = _reach_from(0.05)
    np.testing.assert_allclose(start, [-0.8985, 0.0, 0.0], atol=1e-12)
    assert p_from_away == pytest.approx(1.0 / (1.0 + np.exp(-14.28)), abs=1e-9)


def test_reach_gate_must_not_be_negative():
    with pytest.raises(ValueError, match="reach_gate_m must be >= 0"):
        PredictionParams(reach_gate_m=-0.01)
    with pytest.raises(ValueError, match="reach_gate_m must be >= 0"):
        PredictionParams(reach_gate_m=float("nan"))
