"""Human goal prediction: hand-computed cases, invariants, and the arrival requirement."""

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_tool.experiment.prediction_eval import TABLE1_WP_XYZ, run_track, score_track, table1_tracks
from hrc_tool.human.motion import TrackerNoise
from hrc_tool.human.tracks import visit_track
from hrc_tool.tool.prediction import COST_SQUARED, GoalPredictor, PredictionParams

TWO_GOALS = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])


def _raw(**kw):
    """The seed paper's Eq. 1 without filtering or dwell cost, for pencil-and-paper checks."""
    return PredictionParams.paper(**kw)


def test_first_sample_gives_the_uniform_prior():
    belief = GoalPredictor(_raw(beta=1.0), TWO_GOALS).update(0.0, [0.5, 1.0, 0.0])
    np.testing.assert_allclose(belief.probabilities, [0.5, 0.5])


@pytest.mark.parametrize(("beta", "expected_p0"), [(1.0, 0.60210), (2.0, 0.69602)])
def test_two_goal_linear_cost_by_hand(beta, expected_p0):
    # S = (0.5, 1, 0) is 1.1180 m from both goals; Q = (0, 1, 0) is 1 m from g0, sqrt(2) from g1.
    # log P0/P1 = beta * ((|S-g0| - |Q-g0|) - (|S-g1| - |Q-g1|)) = beta * (sqrt(2) - 1).
    predictor = GoalPredictor(_raw(beta=beta), TWO_GOALS)
    predictor.update(0.0, [0.5, 1.0, 0.0])
    belief = predictor.update(0.1, [0.0, 1.0, 0.0])
    assert belief.probabilities[0] == pytest.approx(expected_p0, abs=1e-5)
    assert belief.most_likely == 0


def test_two_goal_squared_seed_variant_by_hand():
    # Seed humpred.py: cost_g = (beta L + beta |Q-g|)^2 - (beta |S-g|)^2, L = 0.5 m walked.
    # log P0/P1 = -(0.5 + 1)^2 + (0.5 + sqrt 2)^2 = sqrt(2)  ->  P0 = 1 / (1 + exp(-sqrt 2)).
    predictor = GoalPredictor(_raw(beta=1.0, cost="squared"), TWO_GOALS)
    predictor.update(0.0, [0.5, 1.0, 0.0])
    belief = predictor.update(0.1, [0.0, 1.0, 0.0])
    assert belief.probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-np.sqrt(2.0))), abs=1e-6)


def test_dwell_time_cost_by_hand():
    # Hand sits still at g0 from t = 0: S = Q, so only the time cost speaks.
    # After 1 s, g1 has paid beta * kappa * 1 s = 2 * 0.5 = 1 more: P0 = 1 / (1 + e^-1).
    params = PredictionParams.paper(beta=2.0, time_cost_mps=0.5, rest_time_s=0.0)
    predictor = GoalPredictor(params, TWO_GOALS)
    belief = None
    for k in range(11):
        belief = predictor.update(0.1 * k, [0.0, 0.0, 0.0])
    assert belief.probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-1.0)), abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(*[st.floats(-1e4, 1e4)] * 3), min_size=1, max_size=30),
    st.sampled_from(["linear", "squared"]),
    st.floats(0.1, 100.0),
)
def test_probabilities_sum_to_one_and_stay_finite(points, cost, beta):
    params = PredictionParams(beta=beta) if cost == "linear" else PredictionParams.paper(beta=beta, cost=cost)
    predictor = GoalPredictor(params, TABLE1_WP_XYZ)
    for k, xyz in enumerate(points):
        belief = predictor.update(0.033 * k, np.array(xyz))
        assert np.all(np.isfinite(belief.probabilities))
        assert np.all(belief.probabilities >= 0)
        assert belief.probabilities.sum() == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize(("bad", "match"), [([np.nan, 0, 0], "hand position: contains NaN or infinite values"),
                                           ([0, np.inf, 0], "hand position: contains NaN or infinite values"),
                                           ([0, 0], r"hand position: expected shape \(3,\), got \(2,\)")])
def test_bad_hand_sample_is_refused_and_state_is_kept(bad, match):
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    before = predictor.update(0.0, TABLE1_WP_XYZ[1] + [0, 0, 0.08])
    with pytest.raises(InputError, match=match):
        predictor.update(0.03, bad)
    after = predictor.update(0.06, TABLE1_WP_XYZ[1] + [0, 0, 0.08])
    assert after.hand_seq == before.hand_seq + 1


def _eq1(start, path, wps, beta):
    """Eq. 1 by hand (uniform prior, linear cost): P(g) ~ exp(-beta (L + |Q - g| - |S - g|))."""
    length = sum(np.linalg.norm(np.subtract(b, a)) for a, b in zip(path[:-1], path[1:], strict=True))
    d_q = np.linalg.norm(wps - path[-1], axis=1)
    d_s = np.linalg.norm(wps - start, axis=1)
    w = np.exp(-beta * (length + d_q - d_s))
    return w / w.sum()


def test_a_bad_sample_changes_nothing():
    # Paper profile (Eq. 1 from S, raw hand): A, B, a NaN sample, C. The NaN is refused and forgotten:
    # S stays A, no new reach, and the belief is Eq. 1 over the path A -> B -> C.
    predictor = GoalPredictor(PredictionParams.paper(), TABLE1_WP_XYZ)
    a = np.array([0.45, 0.0, 0.3])
    b, c = a + [0.0, 0.05, -0.02], a + [0.0, 0.1, -0.04]
    predictor.update(0.0, a)
    predictor.update(1 / 30, b)
    with pytest.raises(InputError, match="hand position"):
        predictor.update(2 / 30, [np.nan, 0.0, 0.3])
    belief = predictor.update(3 / 30, c)
    assert not belief.new_reach
    np.testing.assert_allclose(belief.start_point, a, atol=1e-12)
    np.testing.assert_allclose(belief.probabilities, _eq1(a, [a, b, c], TABLE1_WP_XYZ, 10.0), atol=1e-9)
    assert belief.hand_seq == 3


def test_a_gap_longer_than_max_gap_starts_a_new_reach():
    # Paper profile: A at 0, B at 1/30 s, then nothing for 0.6 s (> max_gap_s 0.5): C starts a new reach
    # from C itself, so Eq. 1 has L = 0 and |Q - g| = |S - g|: the uniform prior. A gap of 0.4 s does not.
    a = np.array([0.45, 0.0, 0.3])
    b, c = a + [0.0, 0.05, -0.02], a + [0.0, 0.1, -0.04]
    for gap_s, new in ((0.6, True), (0.4, False)):
        predictor = GoalPredictor(PredictionParams.paper(), TABLE1_WP_XYZ)
        predictor.update(0.0, a)
        predictor.update(1 / 30, b)
        belief = predictor.update(1 / 30 + gap_s, c)
        assert belief.new_reach is new
        if new:
            np.testing.assert_allclose(belief.start_point, c, atol=1e-12)
            np.testing.assert_allclose(belief.probabilities, np.full(4, 0.25), atol=1e-12)
        else:
            np.testing.assert_allclose(belief.probabilities, _eq1(a, [a, b, c], TABLE1_WP_XYZ, 10.0), atol=1e-9)


def _middle_of_row_track():
    # Reach from above WP 0 to above WP 1 (WP 2 lies further along the same line) and rest there.
    rng = np.random.default_rng(0)
    return visit_track(TABLE1_WP_XYZ, [(0, 3.0), (1, 6.0)], TABLE1_WP_XYZ[0] + [0, 0, 0.085], rng, work_jitter_m=0.0)


def test_pure_path_length_cost_cannot_recognise_a_hand_resting_mid_row():
    # The reason for the dwell time cost: with kappa = 0 the WP beyond gains as much progress.
    track = _middle_of_row_track()
    times, probs = run_track(PredictionParams.paper(beta=20.0), TABLE1_WP_XYZ, track)
    dwell = next(s for s in track.segments if s.kind == "dwell" and s.wp == 1)
    during = (times > dwell.start_s + 0.5) & (times < dwell.end_s)
    assert np.max(probs[during, 1]) < 0.6


def test_default_recognises_arrival_mid_row_within_half_a_second():
    track = _middle_of_row_track()
    times, probs = run_track(PredictionParams(), TABLE1_WP_XYZ, track)
    score = score_track(track, times, probs)
    assert score.latencies_s[1] <= 0.5
    assert score.held_fraction[1] > 0.9


def test_table1_sessions_with_tracker_noise_meet_the_arrival_requirement():
    """P^T = 0.9 reached within about 0.5 s of arrival, held while working, not mid-reach."""
    latencies, held, false_s, reach_s = [], [], 0.0, 0.0
    for track in table1_tracks(8, seed=7, noise=TrackerNoise()):
        times, probs = run_track(PredictionParams(), TABLE1_WP_XYZ, track)
        score = score_track(track, times, probs)
        latencies += score.latencies_s
        held += score.held_fraction
        false_s += score.false_alarm_s
        reach_s += score.reach_s
    assert np.median(latencies) <= 0.5
    assert np.percentile(latencies, 90) <= 1.0
    assert min(held) > 0.75 and np.median(held) > 0.9
    # 0.25: measured 0.21 with the default 5-sample median (3 samples gave 0.15 but let a two-sample tracker
    # glitch re-anchor a dwell and stall a whole session; docs/design.md, section 6). Mostly the origin WP's P
    # while the filtered hand still sits over its footprint, and returns home along a WP's long axis.
    assert false_s / reach_s < 0.25


def test_leaving_a_rest_re_anchors_the_start_point():
    params = PredictionParams(filter_window=1)
    predictor = GoalPredictor(params, TABLE1_WP_XYZ)
    rest = TABLE1_WP_XYZ[0] + [0, 0, 0.085]
    for k in range(15):
        belief = predictor.update(k / 30, rest)
    assert belief.probabilities[0] > 0.9
    moved = rest + [0, 0.06, 0]
    belief = predictor.update(15 / 30, moved)
    assert belief.new_reach
    np.testing.assert_allclose(belief.start_point, rest, atol=1e-9)
    assert belief.probabilities[0] < 0.9


# --- the default profile's recursive filter (carry_belief) -----------------------------------------

REST_0 = TABLE1_WP_XYZ[0] + [0, 0, 0.085]


def _dwell(predictor, t0, t1, xyz, rate_hz=30.0):
    out = []
    for t in np.arange(t0, t1, 1.0 / rate_hz):
        out.append((float(t), predictor.update(float(t), xyz)))
    return out


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-1.0, 1.0)] * 3), min_size=2, max_size=20), st.floats(1.0, 60.0))
def test_recursive_filter_without_additions_is_eq1(points, beta):
    # Folding beta * (d(Q_prev) - d(Q)) in sample by sample telescopes to Eq. 1's beta (|S-g| - |Q-g|).
    plain = dict(beta=beta, time_cost_mps=0.0, filter_window=1, leave_radius_m=1e3)
    eq1 = GoalPredictor(PredictionParams.paper(**plain), TABLE1_WP_XYZ)
    rec = GoalPredictor(PredictionParams.paper(**plain, carry_belief=True, none_prior=0.0), TABLE1_WP_XYZ)
    for k, xyz in enumerate(points):
        a, b = eq1.update(0.05 * k, np.array(xyz)), rec.update(0.05 * k, np.array(xyz))
        np.testing.assert_allclose(b.log_probabilities, a.log_probabilities, atol=1e-7)


def test_a_tracking_gap_during_a_dwell_keeps_the_belief():
    # A 0.6 s gap (max_gap_s 0.5) in a dwell is not a new reach: starting one would reset the belief to
    # uniform and restart Algorithm I's continuous timer.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    before = _dwell(predictor, 0.0, 3.0, REST_0)
    assert before[-1][1].probabilities[0] > 0.9
    after = _dwell(predictor, 3.6, 5.0, REST_0)
    assert all(b.probabilities[0] > 0.9 for _, b in after)
    assert not any(b.new_reach for _, b in after)
    paper = GoalPredictor(PredictionParams.paper(), TABLE1_WP_XYZ)
    _dwell(paper, 0.0, 3.0, REST_0)
    assert _dwell(paper, 3.6, 3.7, REST_0)[0][1].new_reach  # the paper profile restarts (humpred.py)


def test_working_motion_over_the_wp_keeps_the_belief():
    # Screw to screw: 8 cm along the 0.3 m WP at 0.2 m/s and back, twice; no new reach, P stays up.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    _dwell(predictor, 0.0, 2.0, REST_0)
    t, pos, seen = 2.0, REST_0, []
    for _ in range(2):
        for target in (REST_0 + [0.08, 0, 0], REST_0):
            for k in range(1, 13):   # 0.4 s at 30 Hz
                t += 1 / 30
                seen.append(predictor.update(t, pos + (target - pos) * k / 12))
            seen += [b for _, b in _dwell(predictor, t + 1 / 30, t + 1.0, target)]
            t, pos = t + 1.0, target
    assert not any(b.new_reach for b in seen)
    assert min(b.probabilities[0] for b in seen) > 0.9


@pytest.mark.parametrize(("gap_s", "bursts", "seed"), [(0.3, 10, 3), (0.6, 20, 4)])
def test_bursts_of_samples_keep_the_belief(gap_s, bursts, seed):
    # Samples timed on arrival under CPU load (the station as fast as possible): nothing for gap_s (0.6 s is
    # longer than max_gap_s), then 9 samples within 1 ms, repeatedly. The speed estimate must not read the
    # clump as fast motion.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    _dwell(predictor, 0.0, 2.0, REST_0)
    rng = np.random.default_rng(seed)
    t, seen = 2.0, []
    for _ in range(bursts):
        t += gap_s
        for k in range(9):
            seen.append(predictor.update(t + 1e-4 * k, REST_0 + rng.normal(0.0, 0.01, 3)))
    assert min(b.probabilities[0] for b in seen) > 0.9


@pytest.mark.parametrize("rate_hz", [20.0, 30.0])
def test_the_tracker_rate_does_not_change_the_arrival_latency_much(rate_hz):
    track = visit_track(TABLE1_WP_XYZ, [(0, 3.0), (1, 6.0)], TABLE1_WP_XYZ[0] + [0, 0, 0.085],
                        np.random.default_rng(0), work_jitter_m=0.0, rate_hz=rate_hz)
    times, probs = run_track(PredictionParams(), TABLE1_WP_XYZ, track)
    score = score_track(track, times, probs)
    assert score.latencies_s[1] <= 0.5 and score.held_fraction[1] > 0.9


def test_wp_regions_follow_the_yaw():
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ[:1], wp_yaw=np.array([np.pi / 2]))
    # yaw 90 deg: the 0.3 m long axis now runs along y; 0.1 m along y from the centre is inside the region.
    inside = predictor.region_points(TABLE1_WP_XYZ[0] + [0.0, 0.1, 0.0])
    np.testing.assert_allclose(inside[0], TABLE1_WP_XYZ[0] + [0.0, 0.1, 0.0], atol=1e-12)
    outside = predictor.region_points(TABLE1_WP_XYZ[0] + [0.1, 0.0, 0.0])
    np.testing.assert_allclose(outside[0], TABLE1_WP_XYZ[0] + [0.035, 0.0, 0.0], atol=1e-12)



# --- parameter validation (mutation testing, docs/mutation.md): each bound refused just past it, accepted on it ---

@pytest.mark.parametrize(("bad", "match"), [
    (dict(cost="cubic"), r"cost must be 'linear' or 'squared', got 'cubic'"),
    *[({name: 0.0}, rf"{name} must be a positive number, got 0.0") for name in
      ("beta", "goal_radius_m", "rest_speed_mps", "leave_radius_m", "speed_window_s", "max_gap_s")],
    (dict(beta=np.nan), "beta must be a positive number, got nan"),
    (dict(max_gap_s=-0.5), "max_gap_s must be a positive number, got -0.5"),
    (dict(time_cost_mps=-0.1), r"time_cost_mps must be >= 0, got -0.1"),
    (dict(time_cost_mps=np.nan), r"time_cost_mps must be >= 0, got nan"),
    *[(b, r"rest_time_s must be >= 0, filter_window >= 1 and evidence_window >= 0")
      for b in ({"rest_time_s": -0.1}, {"filter_window": 0}, {"evidence_window": -1})],
    *[(dict(none_prior=v), r"none_prior must be in \[0, 1\)") for v in (1.0, -0.1)],
    *[(dict(heading_outlier=v), r"heading_outlier must be in \(0, 1\]") for v in (0.0, -0.1, 1.5)],
    *[({name: v}, rf"{name} must be >= 0, got {v}") for name in
      ("switch_rate_hz", "heading_sd_rad", "work_speed_mps", "heading_min_m") for v in (-0.1, np.nan)],
    *[(dict(goal_half_extent_m=v), "goal_half_extent_m must be two numbers >= 0")
      for v in ((0.1,), (0.1, 0.1, 0.1), (-0.1, 0.0), (0.1, -0.1), (np.nan, 0.0))],
    *[(dict(curvature_bias_rad=v), "curvature_bias_rad must be within") for v in (1.6, -1.6, np.nan)],
    (dict(heading_full_m=0.01), "heading_full_m must exceed heading_min_m"),   # equal to heading_min_m 0.01
    (dict(max_step_s=0.0), "max_step_s must be > 0"),
    (dict(cost="squared"), r"carry_belief needs cost 'linear'"),
], ids=lambda v: str(v) if isinstance(v, dict) else "")
def test_bad_prediction_parameters_are_refused_naming_the_bound(bad, match):
    with pytest.raises(ValueError, match=match):
        PredictionParams(**bad)


def test_prediction_parameters_on_their_bounds_are_accepted():
    PredictionParams(time_cost_mps=0.0, rest_time_s=0.0, filter_window=1, evidence_window=0, none_prior=0.0,
                     heading_outlier=1.0, switch_rate_hz=0.0, heading_sd_rad=0.0, work_speed_mps=0.0,
                     heading_min_m=0.0, heading_full_m=1e-3, goal_half_extent_m=(0.0, 0.0), max_step_s=1e-3)
    for bias in (np.pi / 2, -np.pi / 2):
        assert PredictionParams(curvature_bias_rad=bias).curvature_bias_rad == bias
    params = PredictionParams(cost="squared", carry_belief=False, goal_half_extent_m=[1, 0])  # type: ignore[arg-type]
    assert params.cost is COST_SQUARED and params.goal_half_extent_m == (1.0, 0.0)
    assert all(type(v) is float for v in params.goal_half_extent_m)


def test_the_code_defaults_are_the_documented_default_profile():
    import yaml

    config = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/tool.yaml"
    block = yaml.safe_load(config.read_text())["human_goal_prediction"]
    for node_key in ("hand_time_source", "restart_warmup_s", "restart_warmup_max_s"):
        block.pop(node_key)
    assert PredictionParams(**block) == PredictionParams()


def test_prediction_parameters_and_beliefs_are_immutable():
    import dataclasses

    belief = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ).update(0.0, REST_0)
    for obj, name in ((PredictionParams(), "beta"), (belief, "probabilities")):
        with pytest.raises(dataclasses.FrozenInstanceError, match=f"cannot assign to field '{name}'"):
            setattr(obj, name, None)


# Two point goals 1 m either side of the origin along x, for closed-form checks of the recursive filter.
PAIR = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
BARE = dict(beta=10.0, filter_window=1, evidence_window=0, goal_half_extent_m=(0.0, 0.0), switch_rate_hz=0.0,
            heading_sd_rad=0.0, none_prior=0.0)


def test_the_goal_switch_hazard_mixes_the_belief_towards_the_prior_by_hand():
    # 0 -> 6 cm towards g0 in 0.05 s: log odds beta * (0.06 + 0.06) = 1.2 (the hazard mixes the prior with
    # itself first). Held still for 0.05 s more: no evidence, and P = (1 - m) P + m / 2, m = 1 - exp(-0.5 * 0.05).
    predictor = GoalPredictor(PredictionParams(**{**BARE, "switch_rate_hz": 0.5}), PAIR)
    predictor.update(0.0, [0.0, 0.0, 0.0])
    moved = predictor.update(0.05, [0.06, 0.0, 0.0])
    p = 1.0 / (1.0 + np.exp(-1.2))
    assert moved.probabilities[0] == pytest.approx(p, abs=1e-12)
    held = predictor.update(0.10, [0.06, 0.0, 0.0])
    m = 1.0 - np.exp(-0.025)
    assert held.probabilities[0] == pytest.approx((1.0 - m) * p + m * 0.5, abs=1e-12)


@pytest.mark.parametrize("q", [(0.06, 0.03), (0.016, 0.012)], ids=["full-weight", "half-weight"])
def test_heading_curvature_and_the_none_hypothesis_by_hand(q):
    # Goals 0.5 m either side of S = 0 along x. One step from S to Q: the progress, the heading term with a
    # curvature bias of 0.3 rad, and "none"
    # (prior 0.2, no progress, the heading floor), whose mass is spread evenly over the two WPs in the output.
    # The heading weight ramps from 0 at heading_min_m 1 cm to 1 at heading_full_m 3 cm: |Q| = 6.7 cm -> 1,
    # |Q| = 2 cm -> 0.5.
    sd, floor, bias, none = 0.25, 0.05, 0.3, 0.2
    params = PredictionParams(**{**BARE, "heading_sd_rad": sd, "heading_outlier": floor, "curvature_bias_rad": bias,
                                 "none_prior": none})
    predictor = GoalPredictor(params, PAIR / 2)
    predictor.update(0.0, [0.0, 0.0, 0.0])
    belief = predictor.update(0.05, [q[0], q[1], 0.0])
    moved = np.hypot(*q)
    weight = min(1.0, (moved - 0.01) / 0.02)
    assert weight == pytest.approx(1.0 if q[0] == 0.06 else 0.5)
    progress = [0.5 - np.hypot(0.5 - q[0], q[1]), 0.5 - np.hypot(0.5 + q[0], q[1])]
    # The hand's direction measured from each goal's direction, counter-clockwise: atan2(qy, qx) from +x for g0;
    # from -x for g1 that is atan2(qy, qx) - pi. The expected heading is bias * (1 - moved / 0.5 m).
    angles = [np.arctan2(q[1], q[0]), np.arctan2(q[1], q[0]) - np.pi]
    expected = bias * (1.0 - moved / 0.5)
    fit = [weight * np.logaddexp(-0.5 * ((a - expected) / sd) ** 2, np.log(floor)) for a in angles]
    w = [(1.0 - none) / 2 * np.exp(10.0 * progress[j] + fit[j]) for j in range(2)]
    w_none = none * floor**weight
    p0 = (w[0] + w_none / 2) / (w[0] + w[1] + w_none)
    assert belief.probabilities[0] == pytest.approx(p0, abs=1e-12)


def test_dwell_evidence_of_the_recursive_filter_by_hand():
    # Held still on g0 (speed 0, inside goal_radius_m): each 0.05 s adds beta * kappa * dt = 10 * 0.5 * 0.05
    # = 0.25 to g0's log odds; 5 samples are 4 intervals: P0 = 1 / (1 + e^-1).
    predictor = GoalPredictor(PredictionParams(**{**BARE, "time_cost_mps": 0.5}), PAIR)
    for k in range(5):
        belief = predictor.update(0.05 * k, [1.0, 0.0, 0.0])
    assert belief.probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-1.0)), abs=1e-12)


def test_resting_away_from_every_wp_drops_the_heading_term():
    # The heading is a cue of a reach in progress: once the hand rests away from every WP (farther than
    # goal_radius_m from each region), the output is the running belief alone, which the heading never enters:
    # the same as a twin predictor without the heading term. During the reach the two differ.
    home = np.array([0.15, 0.1, 0.12])
    start = TABLE1_WP_XYZ[1] + [0.0, 0.0, 0.085]
    twins = [GoalPredictor(PredictionParams(), TABLE1_WP_XYZ), GoalPredictor(PredictionParams(heading_sd_rad=0.0), TABLE1_WP_XYZ)]
    path = [(k / 30, start) for k in range(30)] + [(1.0 + k / 30, start + (home - start) * k / 15) for k in range(1, 16)]
    path += [(1.5 + k / 30, home) for k in range(1, 46)]
    outs = [[b.update(t, xyz).probabilities for t, xyz in path] for b in twins]
    assert np.max(np.abs(outs[0][35] - outs[1][35])) > 0.01          # mid-reach: the heading counts
    # At home from sample 45: the hand is slow from about sample 52 (median filter and 0.2 s speed window past
    # the reach), a rest only after rest_time_s 0.2 s (6 samples) more. Slow but not resting: the heading counts.
    assert np.max(np.abs(outs[0][55] - outs[1][55])) > 0.01
    np.testing.assert_allclose(outs[0][-1], outs[1][-1], atol=1e-12)  # resting at home: it does not


def test_a_hand_over_the_far_end_of_a_wp_counts_as_at_it():
    # 14 cm along WP 0's 0.3 m long axis (x at yaw 0) and 8.5 cm above: 8.5 cm from its region (inside
    # goal_radius_m 0.15) though 16.4 cm from its centre. Resting there for 2 s, the dwell evidence decides WP 0.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    seen = _dwell(predictor, 0.0, 2.0, TABLE1_WP_XYZ[0] + [0.14, 0.0, 0.085])
    assert seen[-1][1].probabilities[0] > 0.9


def test_working_motion_over_another_wp_than_the_first_keeps_the_belief():
    # As test_working_motion_over_the_wp_keeps_the_belief, on WP 1: 8 cm along it in 0.4 s, no new reach.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ)
    rest = TABLE1_WP_XYZ[1] + [0, 0, 0.085]
    _dwell(predictor, 0.0, 1.5, rest)
    seen = [predictor.update(1.5 + k / 30, rest + [0.08 * k / 12, 0.0, 0.0]) for k in range(1, 13)]
    assert not any(b.new_reach for b in seen) and min(b.probabilities[1] for b in seen) > 0.9


def test_the_speed_window_drops_a_sample_exactly_one_window_old():
    # Paper profile, speed_window_s 0.25, rest_time_s 0 (times exact in binary). x: 0 at 0 s, 0.1 m from 0.125 s.
    # At 0.375 s the sample of 0.125 s is one window behind the one of 0.25 s, so the 0 s sample is dropped: speed
    # (0.1 - 0.1) / 0.25 s = 0, slow, a rest point at 0.1 m. Leaving it by 0.1 m at 0.5 s starts a new reach from
    # there. (Keeping the 0 s sample, the speed would be 0.1 / 0.375 = 0.27 m/s: no rest, no new reach.) The first
    # sample has no speed (0: slow, a rest point at once), so the jump at 0.125 s is a new reach too.
    predictor = GoalPredictor(PredictionParams.paper(speed_window_s=0.25, rest_time_s=0.0), TWO_GOALS)
    seen = [predictor.update(t, [x, 1.0, 0.0]) for t, x in ((0.0, 0.0), (0.125, 0.1), (0.25, 0.1), (0.375, 0.1), (0.5, 0.2))]
    assert [b.new_reach for b in seen] == [True, True, False, False, True]
    np.testing.assert_allclose(seen[-1].start_point, [0.1, 1.0, 0.0], atol=1e-12)
    # x 0, 0.05, 0.1, 0.1, 0.2: the rest point at 0 is left (by 0.0975 m > 0.05 m) only at 0.25 s. At 0.375 s the
    # speed is over the window from the 0.125 s sample: 0.05 / 0.25 = 0.2 m/s, not slow (a window that dropped
    # that sample too would read 0 and make a rest point), so leaving at 0.5 s is no new reach.
    predictor = GoalPredictor(PredictionParams.paper(speed_window_s=0.25, rest_time_s=0.0), TWO_GOALS)
    seen = [predictor.update(0.125 * k, [x, 1.0, 0.0]) for k, x in enumerate((0.0, 0.05, 0.1, 0.1, 0.2))]
    assert [b.new_reach for b in seen] == [True, False, True, False, False]


def test_a_rest_needs_rest_time_of_slow_samples():
    # Paper profile, rest_time_s 0.25: one slow sample (the first, at 10 s) is no rest, so the 0.1 m jump at
    # 10.125 s is no new reach; with rest_time_s 0 the first sample is a rest point and the jump leaves it.
    for rest_time_s, new in ((0.25, False), (0.0, True)):
        predictor = GoalPredictor(PredictionParams.paper(rest_time_s=rest_time_s), TWO_GOALS)
        predictor.update(10.0, [0.0, 1.0, 0.0])
        assert predictor.update(10.125, [0.1, 1.0, 0.0]).new_reach is new


@pytest.mark.parametrize("wps", [np.zeros((0, 3)), np.zeros((4, 2)), np.zeros(3)], ids=["none", "xy-only", "flat"])
def test_workpiece_positions_of_the_wrong_shape_are_refused(wps):
    with pytest.raises(InputError, match=re.escape(f"workpiece positions: expected shape (N>0, 3), got {wps.shape}")):
        GoalPredictor(PredictionParams(), wps)


def test_wp_regions_follow_a_diagonal_yaw():
    # yaw 45 deg: the long axis runs along (1, 1)/sqrt 2. 0.1 m along it is inside the region (< 0.15 m); 0.1 m
    # along (1, -1)/sqrt 2 is across it, clipped to the 0.035 m half width.
    predictor = GoalPredictor(PredictionParams(), TABLE1_WP_XYZ[:1], wp_yaw=np.array([np.pi / 4]))
    along, across = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0), np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)
    np.testing.assert_allclose(predictor.region_points(TABLE1_WP_XYZ[0] + 0.1 * along)[0], TABLE1_WP_XYZ[0] + 0.1 * along,
                               atol=1e-12)
    np.testing.assert_allclose(predictor.region_points(TABLE1_WP_XYZ[0] + 0.1 * across)[0], TABLE1_WP_XYZ[0] + 0.035 * across,
                               atol=1e-12)


def test_paper_profile_dwell_needs_the_rest_speed():
    # Paper profile with a time cost (beta 2, kappa 0.5): the hand moves at 0.15 m/s along y next to g0 (inside
    # goal_radius_m), above rest_speed_mps 0.12, so it is not "at" g0 and both goals pay the same time away
    # (work_speed_mps is the recursive filter's): only Eq. 1's progress speaks, at Q = (0, 0.075, 0).
    predictor = GoalPredictor(PredictionParams.paper(beta=2.0, time_cost_mps=0.5), TWO_GOALS)
    for k in range(17):   # 0.5 s at 32 Hz
        belief = predictor.update(k / 32, [0.0, 0.15 * k / 32, 0.0])
    log_odds = 2.0 * ((0.0 - 0.075) - (1.0 - np.hypot(1.0, 0.075)))
    assert belief.probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-log_odds)), abs=1e-9)


def test_the_median_of_two_samples_is_their_mean():
    # filter_window 3, two samples x = 0 and 0.06: Q = 0.03, Eq. 1 log odds beta (0.03 + 0.03) = 0.6.
    predictor = GoalPredictor(PredictionParams.paper(filter_window=3), PAIR)
    predictor.update(0.0, [0.0, 0.0, 0.0])
    belief = predictor.update(0.05, [0.06, 0.0, 0.0])
    np.testing.assert_allclose(belief.hand, [0.03, 0.0, 0.0], atol=1e-12)
    assert belief.probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(-0.6)), abs=1e-12)


def test_humpred_squared_cost_on_a_three_sample_detour_by_hand():
    # humpred.py: P_i ∝ exp(-(C_sofar + C(Q, g_i))^2) / exp(-C(S, g_i)^2), C = W x distance, C_sofar = W x the
    # summed step lengths (not |Q - S|). W = beta = 1; g0 = (0, 0, 0), g1 = (0.3, 0, 0); S = (0, 0.4, 0) is 0.4
    # and 0.5 m from them. Q1 = (0.3, 0.4, 0): L = 0.3, 0.5 / 0.4 m to go:
    #   cost0 = (0.3 + 0.5)^2 - 0.4^2 = 0.48, cost1 = (0.3 + 0.4)^2 - 0.5^2 = 0.24, log P0/P1 = -0.24.
    # Q2 = (0.3, 0, 0) = g1: L = 0.3 + 0.4 = 0.7 (|Q2 - S| would be 0.5 and give -0.48):
    #   cost0 = (0.7 + 0.3)^2 - 0.16 = 0.84, cost1 = 0.7^2 - 0.25 = 0.24, log P0/P1 = -0.6.
    predictor = GoalPredictor(_raw(beta=1.0, cost="squared"), np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]))
    np.testing.assert_allclose(predictor.update(0.0, [0.0, 0.4, 0.0]).probabilities, [0.5, 0.5])
    assert predictor.update(0.1, [0.3, 0.4, 0.0]).probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(0.24)), abs=1e-12)
    assert predictor.update(0.2, [0.3, 0.0, 0.0]).probabilities[0] == pytest.approx(1.0 / (1.0 + np.exp(0.6)), abs=1e-12)


def _glitch_run(filter_window: int) -> tuple[float, float, float]:
    """Squared cost, beta 10 (humpred.py), WPs 0.2 m apart as Table 1's: the hand comes down from S = (0, 0.5, 0)
    to (0, 0.1, 0) above g0 in four 0.1 m steps at 30 Hz, stays there four samples (0.13 s: no rest yet, S is
    kept), then one tracker sample lands above g1. Returns P(g0) before, at and after that sample."""
    wps = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    predictor = GoalPredictor(_raw(beta=10.0, cost="squared", filter_window=filter_window), wps)
    path = [[0.0, 0.5 - 0.1 * k, 0.0] for k in range(5)] + [[0.0, 0.1, 0.0]] * 4 + [[0.2, 0.1, 0.0], [0.0, 0.1, 0.0]]
    p0 = [float(predictor.update(k / 30.0, xyz).probabilities[0]) for k, xyz in enumerate(path)]
    return p0[-3], p0[-2], p0[-1]


def test_one_glitch_sample_decides_the_squared_belief_on_the_raw_hand_but_not_through_the_median():
    # Raw hand: at the glitch L = 0.4 + 0.2 = 0.6 m, d0 = sqrt(0.2^2 + 0.1^2), d1 = 0.1, D0 = 0.5, D1 = sqrt(0.29):
    #   log w0 = -(10 (0.6 + d0))^2 + 25, log w1 = -(10 (0.6 + 0.1))^2 + 29 = -20: P(g0) = 1 / (1 + e^(w1 - w0)).
    # Before it (Q = (0, 0.1, 0), L = 0.4): log w0 = -25 + 25 = 0, log w1 = -(10 (0.4 + d0))^2 + 29.
    d0 = np.hypot(0.2, 0.1)
    before, at, _after = _glitch_run(1)
    assert before == pytest.approx(1.0 / (1.0 + np.exp(-(10.0 * (0.4 + d0)) ** 2 + 29.0)), rel=1e-12)
    assert at == pytest.approx(1.0 / (1.0 + np.exp(-20.0 + (10.0 * (0.6 + d0)) ** 2 - 25.0)), rel=1e-9)
    assert before > 0.9999 and at < 1e-9    # Algorithm I's continuous timer restarts on this one sample
    # Median of the last 5 (the paper profile's filter): four of the five samples are (0, 0.1, 0), so the filtered
    # hand does not move at the glitch (nor at the next sample), and the belief is exactly the one before it.
    before, at, after = _glitch_run(5)
    assert before > 0.9 and at == before and after == before


def _reach_then_rest_away(rest_away_is_start: bool) -> tuple[list[np.ndarray], np.ndarray]:
    """Squared cost, beta 10: the hand goes from S = (0, 0.5, 0) to H = (0.5, 0.5, 0), 0.5 m from g0 = (0, 0, 0) and
    0.58 m from g1 = (0.2, 0, 0) (outside goal_radius_m 0.15 of both), in five 0.1 m steps at 30 Hz, rests there
    1 s, then sets off 0.1 m towards g1. Returns the beliefs of the resting samples and the one after setting off."""
    wps = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]])
    predictor = GoalPredictor(_raw(beta=10.0, cost="squared", rest_away_is_start=rest_away_is_start), wps)
    path = [[0.1 * k, 0.5, 0.0] for k in range(6)] + [[0.5, 0.5, 0.0]] * 30
    beliefs = [predictor.update(k / 30.0, xyz).probabilities for k, xyz in enumerate(path)]
    off = predictor.update(len(path) / 30.0, [0.5, 0.4, 0.0]).probabilities
    return beliefs[-10:], off


def test_a_hand_resting_away_from_every_wp_restarts_eq1_where_it_rests():
    # Without the rule the resting hand keeps S and the 0.5 m walked: d0 = sqrt(0.5), d1 = sqrt(0.34), D0 = 0.5,
    # D1 = sqrt(0.29): log P0/P1 = -100 ((0.5 + d0)^2 - (0.5 + d1)^2) + 100 (0.25 - 0.29) = -32.4: P(g1) = 1 for
    # a hand on no reach (the stop rule would hold the robot off g1).
    d0, d1 = np.sqrt(0.5), np.sqrt(0.34)
    rest, _ = _reach_then_rest_away(False)
    log_odds = -100.0 * ((0.5 + d0) ** 2 - (0.5 + d1) ** 2) + 100.0 * (0.25 - 0.29)
    assert rest[-1][0] == pytest.approx(1.0 / (1.0 + np.exp(-log_odds)), rel=1e-9)
    # With it, S = Q and L = 0 at rest: -(10 d)^2 + (10 d)^2 = 0 for both, the prior. Setting off 0.1 m towards g1
    # re-anchors at the rest point H: L = 0.1, Q = (0.5, 0.4, 0): e0 = sqrt(0.41), e1 = 0.5, and
    # log P0/P1 = -100 ((0.1 + e0)^2 - (0.1 + 0.5)^2) + 100 (d0^2 - d1^2).
    rest, off = _reach_then_rest_away(True)
    for belief in rest:
        np.testing.assert_array_equal(belief, [0.5, 0.5])
    e0 = np.sqrt(0.41)
    log_odds = -100.0 * ((0.1 + e0) ** 2 - 0.6**2) + 100.0 * (0.5 - 0.34)
    assert off[0] == pytest.approx(1.0 / (1.0 + np.exp(-log_odds)), rel=1e-9)
