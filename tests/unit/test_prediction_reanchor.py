"""Prediction on real reaches: the re-anchored reach keeps its progress since S, and the
evidence takes a shorter median than the rest/leave filter. Hand-computed, pencil-and-paper cases."""

import numpy as np
import pytest

from hrc_tool.tool.prediction import GoalPredictor, PredictionParams

# Two point goals 1 m either side of the origin along x.
GOALS = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
RATE_HZ = 20.0


def _bare(**kw: object) -> PredictionParams:
    """The recursive filter with only the progress evidence: no heading, hazard, "none" or regions."""
    values: dict[str, object] = dict(beta=40.0, heading_sd_rad=0.0, switch_rate_hz=0.0, none_prior=0.0,
                                     goal_half_extent_m=(0.0, 0.0))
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

