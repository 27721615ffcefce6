"""Robot twist policy: direction for a concentrated belief, blend for a split one, limits."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import event, given, settings
from hypothesis import strategies as st

from hrc_common.errors import InputError
from hrc_common.geometry import limit_twist, quat_from_rpy
from hrc_tool.tool.policy import PolicyParams, Retreat, TwistPolicy, huber
from tests.property_budget import examples

DOWN = quat_from_rpy(np.pi, 0.0, 0.0)  # EE z axis pointing down
CONFIG = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config"


def _goals(points, quat=DOWN):
    return [(np.array([p]), np.array([quat])) for p in points]


GOAL_POINTS = [[0.45, -0.3, 0.2], [0.45, -0.1, 0.2], [0.45, 0.1, 0.2], [0.45, 0.3, 0.2]]


def test_huber_is_quadratic_then_linear():
    assert huber(0.05, 0.1) == pytest.approx(0.05**2 / 0.2)
    assert huber(0.3, 0.1) == pytest.approx(0.3 - 0.05)


def test_concentrated_belief_heads_for_best_goal_not_on_the_humans_wp():
    policy = TwistPolicy(PolicyParams())
    ee = np.array([0.45, -0.3, 0.45])  # right above WP 0's goal, 0.25 m up
    # Human surely on WP 0: the nearest target WP 0 is excluded, WP 1 is next best.
    result = policy.compute(ee, DOWN, [1.0, 0.0, 0.0, 0.0], [0, 1, 2, 3], _goals(GOAL_POINTS))
    direction = np.array(GOAL_POINTS[1]) - ee
    np.testing.assert_allclose(result.twist[:3], 0.2 * direction / np.linalg.norm(direction), atol=1e-12)
    np.testing.assert_allclose(result.twist[3:], 0.0, atol=1e-12)
    assert result.target_wp == 1


def test_split_belief_blends_the_two_hypotheses():
    policy = TwistPolicy(PolicyParams(max_linear_mps=1.0))
    ee = np.array([0.45, -0.3, 0.45])
    # b = (0.5, 0.5, 0, 0): hypothesis 0 -> target WP 1; hypotheses 1..3 -> target WP 0.
    result = policy.compute(ee, DOWN, [0.5, 0.5, 0.0, 0.0], [0, 1, 2, 3], _goals(GOAL_POINTS))
    d0 = np.array(GOAL_POINTS[0]) - ee
    d1 = np.array(GOAL_POINTS[1]) - ee
    expected = 0.5 * 0.2 * d0 / np.linalg.norm(d0) + 0.5 * 0.2 * d1 / np.linalg.norm(d1)
    np.testing.assert_allclose(result.twist[:3], expected, atol=1e-12)


def test_quadratic_region_slows_down_near_the_target():
    policy = TwistPolicy(PolicyParams())
    ee = np.array(GOAL_POINTS[3]) + [0.0, 0.0, 0.03]  # 3 cm above, inside the 7.5 cm switch
    result = policy.compute(ee, DOWN, [0.0, 0.0, 1.0, 0.0], [3], _goals(GOAL_POINTS))
    np.testing.assert_allclose(result.twist[:3], [0.0, 0.0, -0.2 * 0.03 / 0.075], atol=1e-12)


def test_hypothesis_without_a_target_weighs_as_standing_still():
    # b(3) = 0.25 on the only possible WP: that hypothesis leaves the robot nothing to do (the paper's
    # mixture; the default arrival commitment would descend at full quadratic-region speed here).
    ee = np.array(GOAL_POINTS[3]) + [0.0, 0.0, 0.03]
    result = TwistPolicy(PolicyParams(commit_radius_m=0.0)).compute(ee, DOWN, [0.25] * 4, [3], _goals(GOAL_POINTS))
    np.testing.assert_allclose(result.twist[:3], [0.0, 0.0, -0.75 * 0.2 * 0.03 / 0.075], atol=1e-12)


def test_rotation_turns_towards_the_goal_orientation():
    policy = TwistPolicy(PolicyParams())
    ee_quat = quat_from_rpy(np.pi, 0.0, 0.3)  # yawed 0.3 rad from the goal orientation
    ee = np.array(GOAL_POINTS[2])
    result = policy.compute(ee, ee_quat, [1.0, 0.0, 0.0, 0.0], [2], _goals(GOAL_POINTS))
    # Error rotation about world z by -0.3 rad; linear Huber region (0.3 > pi/72): 0.6 rad/s.
    np.testing.assert_allclose(result.twist[3:], [0.0, 0.0, -0.6], atol=1e-9)
    np.testing.assert_allclose(result.twist[:3], 0.0, atol=1e-12)


def test_no_possible_goal_gives_zero():
    result = TwistPolicy(PolicyParams()).compute(np.zeros(3), DOWN, [0.25] * 4, [], _goals(GOAL_POINTS))
    np.testing.assert_array_equal(result.twist, np.zeros(6))
    assert result.target_wp == -1


def test_only_goal_under_the_human_gives_zero_for_a_sure_belief():
    result = TwistPolicy(PolicyParams()).compute(np.zeros(3), DOWN, [0, 0, 1.0, 0], [2], _goals(GOAL_POINTS))
    np.testing.assert_allclose(result.twist, np.zeros(6), atol=1e-12)


def test_best_of_several_poses_per_wp():
    poses = [(np.array([[0.45, 0.1, 0.2], [0.45, 0.1, 0.6]]), np.array([DOWN, DOWN]))]
    ee = np.array([0.45, 0.1, 0.55])
    poses.append((np.array([[0.45, 0.3, 0.2]]), np.array([DOWN])))
    result = TwistPolicy(PolicyParams()).compute(ee, DOWN, [0.0, 1.0], [0, 1], poses)
    assert result.twist[2] > 0  # heads for the upper pose 5 cm away, not the lower one


@pytest.mark.parametrize(
    ("belief", "possible", "match"),
    [([0.5, 0.5], [0], "2 values for 4"), ([np.nan, 1, 0, 0], [0], "NaN"), ([0.25] * 4, [7], "out of range")],
)
def test_bad_input_raises(belief, possible, match):
    with pytest.raises(InputError, match=match):
        TwistPolicy(PolicyParams()).compute(np.zeros(3), DOWN, belief, possible, _goals(GOAL_POINTS))


def test_non_unit_quaternion_is_refused():
    with pytest.raises(InputError, match="norm"):
        TwistPolicy(PolicyParams()).compute(np.zeros(3), DOWN * 2, [0.25] * 4, [0], _goals(GOAL_POINTS))


def test_limiter_scales_to_the_exact_limit_in_the_same_direction():
    # Linear (0.3, 0.4, 0) is 0.5 m/s: scaled by 0.2 / 0.5 to (0.12, 0.16, 0); angular (0, 2, 0) rad/s
    # to (0, 1.07, 0); each part alone (not jointly), so the other part is kept as it is.
    assert limit_twist([0.3, 0.4, 0.0, 0.0, 2.0, 0.0], 0.2, 1.07, jointly=False) == pytest.approx(
        [0.12, 0.16, 0.0, 0.0, 1.07, 0.0], abs=1e-12)
    assert limit_twist([0.3, 0.4, 0.0, 0.0, 0.5, 0.0], 0.2, 1.07, jointly=False) == pytest.approx(
        [0.12, 0.16, 0.0, 0.0, 0.5, 0.0], abs=1e-12)
    assert limit_twist([0.1, 0.0, 0.0, 0.0, 2.0, 0.0], 0.2, 1.07, jointly=False) == pytest.approx(
        [0.1, 0.0, 0.0, 0.0, 1.07, 0.0], abs=1e-12)
    # Jointly: one scale, the smaller one (0.2 / 0.5 = 0.4 against 1.07 / 2 = 0.535).
    assert limit_twist([0.3, 0.4, 0.0, 0.0, 2.0, 0.0], 0.2, 1.07, jointly=True) == pytest.approx(
        [0.12, 0.16, 0.0, 0.0, 0.8, 0.0], abs=1e-12)


def test_far_target_twist_is_limited_to_exactly_the_linear_limit():
    # EE 0.5 m straight above WP 0's goal, same orientation; the human surely on WP 1, WP 0 the only
    # possible goal: the descent is 0.5 m/s straight down (linear Huber region, cruise 0.5 m/s), limited
    # to exactly 0.2 m/s, still straight down, no rotation.
    params = PolicyParams(cruise_linear_mps=0.5, max_linear_mps=0.2)
    ee = np.array([0.45, -0.3, 0.7])
    result = TwistPolicy(params).compute(ee, DOWN, np.array([0.0, 1.0, 0.0, 0.0]), [0], _goals(GOAL_POINTS))
    assert result.twist == pytest.approx([0.0, 0.0, -0.2, 0.0, 0.0, 0.0], abs=1e-12)
    assert result.target_wp == 0


def _toward(goal, ee, speed=0.2):
    delta = np.asarray(goal) - ee
    return speed * delta / np.linalg.norm(delta)


@pytest.mark.parametrize(("b", "w_first", "heading"), [([0.5, 0.5], 0.5, 1), ([0.2, 0.8], 0.2, 0), ([0.8, 0.2], 0.8, 1)])
def test_mixture_weights_and_heading_by_hand(b, w_first, heading):
    """EE at (0.45, -0.15, 0.6): WP 1's goal is nearest (0.403 m), WP 0's next (0.427 m), both in the linear Huber
    region: each descent is 0.2 m/s straight at its goal. Hypothesis "human on WP 1" (weight b[1]) sends the robot
    to WP 0, every other one to WP 1: u = (1 - b[1]) d1 + b[1] d0; it heads where the larger weight sends it."""
    ee = np.array([0.45, -0.15, 0.6])
    belief = np.array([*b, 0.0, 0.0])
    result = TwistPolicy(PolicyParams()).compute(ee, DOWN, belief, [0, 1], _goals(GOAL_POINTS))
    expected = w_first * _toward(GOAL_POINTS[1], ee) + (1.0 - w_first) * _toward(GOAL_POINTS[0], ee)
    np.testing.assert_allclose(result.twist[:3], expected, atol=1e-12)
    np.testing.assert_allclose(result.twist[3:], 0.0, atol=1e-12)
    assert result.heading_wp == heading
    assert result.target_wp == (0 if int(np.argmax(belief)) == 1 else 1)
    # V per hypothesis: the Huber cost (linear region: 15 (d - 0.0375)) to WP 1's goal, or to WP 0's under "WP 1".
    cost = [15.0 * (np.linalg.norm(np.subtract(GOAL_POINTS[j], ee)) - 0.0375) for j in (0, 1)]
    np.testing.assert_allclose(result.values, [cost[1], cost[0], cost[1], cost[1]], rtol=1e-12)


def test_a_single_target_leaves_its_own_hypothesis_without_value():
    ee = np.array([0.45, -0.15, 0.6])
    result = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.array([0.5, 0.5, 0.0, 0.0]), [1], _goals(GOAL_POINTS))
    cost = 15.0 * (np.linalg.norm(np.subtract(GOAL_POINTS[1], ee)) - 0.0375)
    assert result.values[1] == np.inf and result.values[[0, 2, 3]] == pytest.approx([cost] * 3, rel=1e-12)
    np.testing.assert_allclose(result.twist[:3], 0.5 * _toward(GOAL_POINTS[1], ee), atol=1e-12)
    assert result.heading_wp == 1


def test_later_wps_as_targets_values_and_heading():
    # EE above between WPs 2 and 3 (nearer 3): first = WP 3, second = WP 2. P(WP 3) = 0.8 -> heads for WP 2;
    # V under "human on WP 3" is the cost to WP 2. A single target WP 3 believed at 0.8 still heads for it.
    ee = np.array([0.45, 0.25, 0.6])
    cost = [15.0 * (np.linalg.norm(np.subtract(GOAL_POINTS[j], ee)) - 0.0375) for j in (2, 3)]
    result = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.array([0.0, 0.0, 0.2, 0.8]), [2, 3], _goals(GOAL_POINTS))
    assert result.heading_wp == 2 and result.values == pytest.approx([cost[1], cost[1], cost[1], cost[0]], rel=1e-12)
    single = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.array([0.0, 0.0, 0.2, 0.8]), [3], _goals(GOAL_POINTS))
    assert single.heading_wp == 3 and single.values[3] == np.inf
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'heading_wp'"):
        single.heading_wp = 0  # type: ignore[misc]


def test_commitment_radius_zero_is_the_pure_mixture_and_the_radius_is_inclusive():
    ee = np.array([0.45, -0.1, 0.23])
    b = np.array([0.6, 0.4, 0.0, 0.0])
    mixed = TwistPolicy(PolicyParams(commit_radius_m=0.0)).compute(ee, DOWN, b, [0, 1], _goals(GOAL_POINTS))
    expected = 0.6 * np.array([0.0, 0.0, -0.2 * 0.03 / 0.075]) + 0.4 * _toward(GOAL_POINTS[0], ee)
    np.testing.assert_allclose(mixed.twist[:3], expected, atol=1e-12)
    # Exactly commit_radius_m (0.125 m, exact in binary) above the target: committed (descends to it alone).
    goals = _goals([[0.45, -0.3, 0.25], [0.45, -0.1, 0.25], [0.45, 0.1, 0.25], [0.45, 0.3, 0.25]])
    at_radius = TwistPolicy(PolicyParams(commit_radius_m=0.125)).compute(np.array([0.45, -0.1, 0.375]), DOWN, b, [0, 1], goals)
    np.testing.assert_allclose(at_radius.twist[:3], [0.0, 0.0, -0.2], atol=1e-12)


def test_commitment_only_while_the_human_is_not_the_more_likely_one_there():
    # EE 3 cm above WP 1's goal (inside commit_radius_m): P(WP 1) = 0.4 -> descend to WP 1 alone;
    # P(WP 1) = 0.8 (>= commit_max_probability) -> the mixture, heading for WP 0.
    ee = np.array([0.45, -0.1, 0.23])
    committed = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.array([0.6, 0.4, 0.0, 0.0]), [0, 1], _goals(GOAL_POINTS))
    np.testing.assert_allclose(committed.twist[:3], [0.0, 0.0, -0.2 * 0.03 / 0.075], atol=1e-12)
    assert committed.heading_wp == 1
    mixed = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.array([0.2, 0.8, 0.0, 0.0]), [0, 1], _goals(GOAL_POINTS))
    expected = 0.2 * np.array([0.0, 0.0, -0.2 * 0.03 / 0.075]) + 0.8 * _toward(GOAL_POINTS[0], ee)
    np.testing.assert_allclose(mixed.twist[:3], expected, atol=1e-12)
    assert mixed.heading_wp == 0


def test_nothing_possible_heads_nowhere():
    result = TwistPolicy(PolicyParams()).compute(np.array([0.45, 0.0, 0.5]), DOWN, np.full(4, 0.25), [], _goals(GOAL_POINTS))
    assert (result.target_wp, result.heading_wp) == (-1, -1) and not np.any(result.twist)


# The retreat's code default is the paper's "off" (a core built without a profile is the bare formula); tool.yaml turns it on.
PAPER_CODE_DEFAULTS = {"retreat": (Retreat.OFF, "waiting"), "held_switch_s": (0.0, 1.0), "retreat_level_first": (False, True)}


def test_dataclass_defaults_are_the_default_profile():
    """PolicyParams() is the default profile's robot_twist block (config/tool.yaml), key by key, except the
    retreat, whose code default is the paper's."""
    block = yaml.safe_load((CONFIG / "tool.yaml").read_text())["robot_twist"]
    defaults = PolicyParams()
    for name, value in dataclasses.asdict(defaults).items():
        if name in PAPER_CODE_DEFAULTS:
            assert (value, block[name]) == PAPER_CODE_DEFAULTS[name], name
        elif name == "home_pose":
            assert block[name] == pytest.approx(list(value), rel=1e-6)
        else:
            assert block[name] == pytest.approx(value, rel=1e-6), name


@pytest.mark.parametrize(("change", "ok"), [({"commit_max_probability": 1.5}, False), ({"commit_max_probability": 1.0}, True),
                                            ({"commit_max_probability": 0.0}, False), ({"commit_max_probability": -0.5}, False), ({"commit_radius_m": 0.0}, True),
                                            ({"commit_radius_m": -0.1}, False), ({"cruise_linear_mps": 0.0}, False),
                                            ({"max_linear_mps": -0.5}, False), ({"hold_without_target": 1}, False)])
def test_parameter_validation_at_its_bounds(change, ok):
    if ok:
        assert getattr(PolicyParams(**change), next(iter(change))) == next(iter(change.values()))
    else:
        with pytest.raises(ValueError, match=f"{next(iter(change))} must be a positive number"):
            PolicyParams(**change)


def test_parameters_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError, match="cannot assign to field 'max_linear_mps'"):
        PolicyParams().max_linear_mps = 1.0  # type: ignore[misc]


unit = st.floats(-1.0, 1.0)


def _check_part(limited, raw, limit, name):
    """One part (linear or angular) of a limited twist against the unlimited one: untouched within the
    limit; otherwise exactly at the limit, in the same direction. Returns whether the limiter was active."""
    raw_norm = float(np.linalg.norm(raw))
    if raw_norm <= limit:
        np.testing.assert_allclose(limited, raw, atol=1e-12, err_msg=name)
        return False
    assert float(np.linalg.norm(limited)) == pytest.approx(limit, rel=1e-12), name
    assert float(np.dot(limited, raw)) == pytest.approx(limit * raw_norm, rel=1e-9), name   # cos = 1
    return True


def test_twist_never_exceeds_its_limits_and_keeps_its_direction():
    """The policy's twist against the same policy with the limits lifted (the unlimited twist): each part is
    untouched within its limit, else scaled to exactly the limit in its own direction. The strategy puts the
    EE 0-0.6 m from the goals and draws the cruise speeds across the limits, so that the linear and the
    angular limiter are each active in a good share of the examples (counted)."""
    seen = {"examples": 0, "linear": 0, "angular": 0, "both": 0, "neither": 0}
    coord = st.floats(-0.6, 0.6)

    @settings(max_examples=examples(300), deadline=None)
    @given(
        st.tuples(coord, coord, st.floats(0.0, 0.8)),
        st.tuples(unit, unit, unit, unit).filter(lambda q: np.linalg.norm(q) > 0.1),
        st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4).filter(lambda b: sum(b) > 0.01),
        st.sets(st.integers(0, 3), min_size=1),
        st.floats(0.04, 0.2), st.floats(0.16, 1.07),      # the JACO2's settable limits
        st.floats(0.01, 0.6), st.floats(0.05, 3.0),       # cruise speeds, below and above them
    )
    def check(ee, q, b, possible, vmax, wmax, cruise_v, cruise_w):
        q = np.array(q) / np.linalg.norm(q)
        b = np.array(b) / np.sum(b)
        common = dict(cruise_linear_mps=cruise_v, cruise_angular_radps=cruise_w)
        limited = TwistPolicy(PolicyParams(max_linear_mps=vmax, max_angular_radps=wmax, **common))
        unlimited = TwistPolicy(PolicyParams(max_linear_mps=1e6, max_angular_radps=1e6, **common))
        args = (np.array(ee), q, b, sorted(possible), _goals(GOAL_POINTS))
        twist, raw = limited.compute(*args).twist, unlimited.compute(*args).twist
        assert np.all(np.isfinite(twist))
        lin = _check_part(twist[:3], raw[:3], vmax, "linear")
        ang = _check_part(twist[3:], raw[3:], wmax, "angular")
        seen["examples"] += 1
        seen["linear"] += lin
        seen["angular"] += ang
        seen["both"] += lin and ang
        seen["neither"] += not (lin or ang)
        event(f"limiter active: linear {lin}, angular {ang}")

    check()
    n = seen["examples"]
    assert min(seen["linear"], seen["angular"]) >= 0.25 * n and seen["both"] >= 0.1 * n and seen["neither"] >= 0.05 * n, seen


def test_near_its_target_the_robot_commits_instead_of_stalling_between_hypotheses():
    """Uniform belief over 4 WPs, WPs 1 and 3 possible, EE 3 cm above WP 1's goal. Hypothesis "human -> WP 1"
    (weight 1/4) pulls to WP 3; the rest to WP 1. The paper's mixture (commit_radius_m = 0) has its rest point
    translation_switch_m * w / (1 - w) = 2.5 cm short of WP 1, so here (3 cm, quadratic region) it moves at
    0.75 * 0.2 * 0.03 / 0.075 = 0.06 m/s down minus 0.25 * 0.2 m/s towards WP 3; committed, it descends to WP 1 alone."""
    goals = _goals(GOAL_POINTS)
    ee = np.array(GOAL_POINTS[1]) + [0.0, 0.0, 0.03]
    belief = [0.25, 0.25, 0.25, 0.25]
    committed = TwistPolicy(PolicyParams()).compute(ee, DOWN, belief, [1, 3], goals)
    np.testing.assert_allclose(committed.twist[:3], [0.0, 0.0, -0.2 * 0.03 / 0.075], atol=1e-12)
    paper = TwistPolicy(PolicyParams(commit_radius_m=0.0)).compute(ee, DOWN, belief, [1, 3], goals)
    to_wp3 = np.array(GOAL_POINTS[3]) - ee
    expected = 0.75 * np.array([0.0, 0.0, -0.2 * 0.03 / 0.075]) + 0.25 * 0.2 * to_wp3 / np.linalg.norm(to_wp3)
    np.testing.assert_allclose(paper.twist[:3], expected, atol=1e-12)
    # No commitment to a WP the human is at least as likely as not to be on: the mixture again.
    likely_human = TwistPolicy(PolicyParams()).compute(ee, DOWN, [0.0, 0.5, 0.0, 0.5], [1, 3], goals)
    assert not np.allclose(likely_human.twist[:3], committed.twist[:3])


def test_commitment_parameters_are_validated():
    with pytest.raises(ValueError, match="commit_radius_m"):
        PolicyParams(commit_radius_m=-0.1)
    with pytest.raises(ValueError, match="commit_max_probability"):
        PolicyParams(commit_max_probability=0.0)


@pytest.mark.parametrize(
    ("xyz", "quat", "match"),
    [([0.0, 0.0], DOWN, "2 position values and 4 orientation"), ([0.0, np.inf, 0.0], DOWN, "positions: contains NaN"),
     ([0.0, 0.0, 0.0], [np.nan, 0, 0, 1], "orientations: contains NaN"), ([0.0, 0.0, 0.0], [0, 0, 0.9, 0], "norm 0.9000")],
)
def test_bad_ee_pose_is_refused_with_what_is_wrong(xyz, quat, match):
    with pytest.raises(InputError, match=match):
        TwistPolicy(PolicyParams()).compute(np.array(xyz), np.array(quat), [0.25] * 4, [0], _goals(GOAL_POINTS))


def test_a_nearly_unit_ee_quaternion_is_normalised_first():
    # 1 % off unit (the tolerance) is accepted and normalised: the same twist as the unit quaternion.
    policy = TwistPolicy(PolicyParams())
    ee = np.array([0.45, 0.0, 0.5])
    exact = policy.compute(ee, DOWN, [0.25] * 4, [0, 2], _goals(GOAL_POINTS)).twist
    scaled = policy.compute(ee, DOWN * 1.009, [0.25] * 4, [0, 2], _goals(GOAL_POINTS)).twist
    np.testing.assert_allclose(scaled, exact, atol=1e-12)


def test_the_stacked_goal_poses_follow_new_arrays_and_other_possible_goals():
    # The policy keeps the last stacking of the goal poses; new pose arrays (perception re-published them) or
    # another set of possible goals must be used at once. Hand-checked: the EE at wp1's goal but 0.1 m higher
    # descends straight down (-z) to it while wp1 is the only possible goal; with wp1 moved 0.1 m in +y (new
    # arrays) the twist turns to +y; with wp3 possible instead, it heads for wp3 (+y, 0.2 m away).
    policy = TwistPolicy(PolicyParams())
    ee = np.array([0.45, -0.1, 0.3])
    goals = _goals(GOAL_POINTS)
    down = policy.compute(ee, DOWN, [1.0, 0, 0, 0], [1], goals).twist
    assert down[2] < 0 and abs(down[0]) < 1e-12 and abs(down[1]) < 1e-12
    moved = list(goals)
    moved[1] = (np.array([[0.45, 0.0, 0.3]]), np.array([DOWN]))
    towards_y = policy.compute(ee, DOWN, [1.0, 0, 0, 0], [1], moved).twist
    assert towards_y[1] > 0 and abs(towards_y[2]) < 1e-12
    other = policy.compute(ee, DOWN, [1.0, 0, 0, 0], [3], goals).twist
    np.testing.assert_allclose(other[:3] / np.linalg.norm(other[:3]), np.array([0, 0.4, -0.1]) / np.linalg.norm([0, 0.4, -0.1]))
    again = policy.compute(ee, DOWN, [1.0, 0, 0, 0], [1], goals).twist
    np.testing.assert_array_equal(again, down)


# --- the human-aware goal choice (human_aware) ----------------------------------------------------------------------

AWARE = PolicyParams(human_aware=True)


def test_a_goal_next_to_the_hand_gives_way_to_a_farther_one():
    """EE at (0.45, -0.15, 0.6): WP 1's goal (0.45, -0.1, 0.2) is the cheapest (0.403 m against 0.427 m to WP 0's, 0.473 m
    to WP 2's). The hand at (0.45, -0.1, 0.0), 0.2 m under WP 1's goal (< 0.35 m): WP 1 is no target; WP 0's goal is
    0.283 m from the hand (no target either), WP 2's 0.283 m too, WP 3's (0.45, 0.3, 0.2) 0.447 m: WP 3 is the only
    target. The paper's choice (human_aware false, or no hand) keeps WP 1."""
    ee = np.array([0.45, -0.15, 0.6])
    belief = np.array([0.0, 0.0, 0.0, 1.0])   # the human believed on WP 3: its own hypothesis has no other target
    hand = np.array([0.45, -0.1, 0.0])
    aware = TwistPolicy(AWARE).compute(ee, DOWN, np.full(4, 0.25), [0, 1, 2, 3], _goals(GOAL_POINTS), hand)
    assert (aware.target_wp, aware.heading_wp, aware.wait) == (3, 3, "")
    # One target: hypotheses 0-2 (weight 0.75) descend to WP 3 at 0.2 m/s, hypothesis 3 has none.
    np.testing.assert_allclose(aware.twist[:3], 0.75 * _toward(GOAL_POINTS[3], ee), atol=1e-12)
    paper = TwistPolicy(PolicyParams()).compute(ee, DOWN, np.full(4, 0.25), [0, 1, 2, 3], _goals(GOAL_POINTS), hand)
    assert paper.target_wp == 1
    no_hand = TwistPolicy(AWARE).compute(ee, DOWN, np.full(4, 0.25), [0, 1, 2, 3], _goals(GOAL_POINTS), None)
    np.testing.assert_array_equal(no_hand.twist, paper.twist)
    assert no_hand.target_wp == paper.target_wp == 1
    # Under "human on WP 3" (believed) the aware robot has no target at all and waits.
    alone = TwistPolicy(AWARE).compute(ee, DOWN, belief, [0, 1, 2, 3], _goals(GOAL_POINTS), hand)
    assert alone.target_wp == -1 and alone.heading_wp == 3


def test_the_clearance_is_inclusive_and_its_radius_decides():
    """Hand 0.25 m straight under WP 1's goal (0.2 + 0.05 is 0.25 exactly in binary): a clearance of 0.249 m lets WP 1
    be a target; 0.25 m (within it, inclusive) does not, and WP 0's goal (0.32 m from the hand) is the target. The
    human most likely on WP 3 (0.4): every other hypothesis (0.6) descends to the target, WP 3's to the next one."""
    ee = np.array([0.45, -0.15, 0.6])
    hand = np.array([0.45, -0.1, -0.05])
    b = np.array([0.2, 0.2, 0.2, 0.4])
    under = TwistPolicy(PolicyParams(human_aware=True, hand_clearance_m=0.249)).compute(ee, DOWN, b, [0, 1], _goals(GOAL_POINTS), hand)
    assert under.target_wp == 1
    at = TwistPolicy(PolicyParams(human_aware=True, hand_clearance_m=0.25)).compute(ee, DOWN, b, [0, 1], _goals(GOAL_POINTS), hand)
    assert at.target_wp == 0 and at.heading_wp == 0
    np.testing.assert_allclose(at.twist[:3], 0.8 * _toward(GOAL_POINTS[0], ee), atol=1e-12)   # WP 0's own hypothesis: none


def test_an_open_human_constraint_ranks_before_a_cheaper_goal():
    """Hand far away at the human's rest (1.0, 0, 0.15). WPs 1 and 3 possible, WP 1 cheaper from the EE; WP 3 under an
    open human constraint ranks first: every hypothesis but "human on WP 3" sends the robot to WP 3."""
    ee = np.array([0.45, -0.15, 0.6])
    hand = np.array([1.0, 0.0, 0.15])
    b = np.array([0.1, 0.2, 0.3, 0.4])
    out = TwistPolicy(AWARE).compute(ee, DOWN, b, [1, 3], _goals(GOAL_POINTS), hand, human_constraint=(3,))
    expected = 0.6 * _toward(GOAL_POINTS[3], ee) + 0.4 * _toward(GOAL_POINTS[1], ee)
    np.testing.assert_allclose(out.twist[:3], expected, atol=1e-12)
    assert out.target_wp == 1 and out.heading_wp == 3   # most likely "human on WP 3" -> its target is WP 1
    cost = {j: 15.0 * (np.linalg.norm(np.subtract(GOAL_POINTS[j], ee)) - 0.0375) for j in (1, 3)}
    assert out.values == pytest.approx([cost[3], cost[3], cost[3], cost[1]], rel=1e-12)
    plain = TwistPolicy(AWARE).compute(ee, DOWN, b, [1, 3], _goals(GOAL_POINTS), hand)
    assert plain.heading_wp == 1   # without the constraint, the cheaper WP 1 first


def test_every_possible_goal_next_to_the_hand_means_wait():
    hand = np.array([0.45, -0.2, 0.1])   # 0.14 m from WP 0's goal, 0.14 m from WP 1's
    out = TwistPolicy(AWARE).compute(np.array([0.3, 0.0, 0.35]), DOWN, np.full(4, 0.25), [0, 1], _goals(GOAL_POINTS), hand)
    assert out.target_wp == -1 and out.heading_wp == -1 and not np.any(out.twist)
    assert out.wait == "every possible goal is within 0.35 m of the hand"


def test_the_paper_profile_ignores_the_hand_and_keeps_the_bare_formula():
    """config/tool_paper.yaml's robot_twist block: human_aware false; the hand and the constraints change nothing."""
    block = yaml.safe_load((CONFIG / "tool_paper.yaml").read_text())["robot_twist"]
    params = PolicyParams(**{k: v for k, v in block.items() if k in PolicyParams.__dataclass_fields__})
    assert params.human_aware is False and params.retreat is Retreat.DONE
    ee = np.array([0.45, -0.15, 0.6])
    b = np.array([0.1, 0.2, 0.3, 0.4])
    bare = TwistPolicy(params).compute(ee, DOWN, b, [0, 1, 2, 3], _goals(GOAL_POINTS))
    with_hand = TwistPolicy(params).compute(ee, DOWN, b, [0, 1, 2, 3], _goals(GOAL_POINTS), np.array([0.45, -0.1, 0.0]), (2, 3))
    np.testing.assert_array_equal(bare.twist, with_hand.twist)
    assert (bare.target_wp, bare.heading_wp, bare.wait) == (with_hand.target_wp, with_hand.heading_wp, with_hand.wait) == (1, 1, "")
    # the bare mixture by hand: "human on WP 1" (0.2) sends the robot to WP 0, the rest (0.8) to WP 1
    np.testing.assert_allclose(bare.twist[:3], 0.8 * _toward(GOAL_POINTS[1], ee) + 0.2 * _toward(GOAL_POINTS[0], ee), atol=1e-12)


@pytest.mark.parametrize(("change", "match"), [({"retreat": "sometimes"}, "retreat must be one of"),
                                               ({"home_pose": (0.3, 0.0, 0.35)}, "home_pose must be"),
                                               ({"home_pose": (0.3, 0.0, 0.35, 0.0, 0.0, 0.0, 2.0)}, "home_pose must be"),
                                               ({"hand_clearance_m": 0.0}, "hand_clearance_m must be a positive number"),
                                               ({"human_aware": 1}, "human_aware must be a positive number")])
def test_new_parameters_are_validated(change, match):
    with pytest.raises(ValueError, match=match):
        PolicyParams(**change)
    assert PolicyParams(home_pose=()).home_pose == () and PolicyParams(retreat="done").retreat is Retreat.DONE


# --- the waiting pose (retreat) in the twist step --------------------------------------------------------------------

HOME_XYZ = np.array([0.30, 0.0, 0.35])
HOME_Q = np.array([0.7071068, -0.7071068, 0.0, 0.0]) / np.linalg.norm([0.7071068, -0.7071068, 0.0, 0.0])


def _twist_step(retreat="waiting", ee=(0.30, 0.0, 0.25), possible=(), all_done=False, belief=(0.25, 0.25, 0.25, 0.25),
                **policy):
    from hrc_tool.tool.core import TwistStep, TwistStepParams

    step = TwistStep(TwistStepParams(PolicyParams(retreat=retreat, **policy)))
    step.ee_pose(0.0, list(ee), HOME_Q)
    step.goal_poses_in(0.0, _goals(GOAL_POINTS, HOME_Q))
    step.goals_in(0.0, possible, [3, 3, 3, 3], all_done)
    step.stop_in(0.0, False)
    step.belief_in(0.0, list(belief))
    return step


def test_nothing_possible_sends_the_arm_to_the_waiting_pose():
    """EE 0.1 m under the home pose, same orientation: 0.1 m > the 0.075 m switch, linear Huber region: 0.2 m/s up."""
    out, err = _twist_step().cycle(0.0)
    assert err == "" and out.reason == "retreat: no possible robot goal" and out.target_wp == -1 and not out.zero
    np.testing.assert_allclose(out.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)
    # 3 cm under it: the quadratic region, 0.2 * 0.03 / 0.075 = 0.08 m/s
    near, _ = _twist_step(ee=(0.30, 0.0, 0.32)).cycle(0.0)
    np.testing.assert_allclose(near.twist, [0.0, 0.0, 0.08, 0.0, 0.0, 0.0], atol=1e-9)


def test_every_goal_done_sends_the_arm_home_and_it_rests_there():
    out, _ = _twist_step(retreat="done", all_done=True).cycle(0.0)
    assert out.reason == "home: every robot goal done" and not out.zero
    np.testing.assert_allclose(out.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)
    # within 1 cm of home: zero twist, the status still says where it is
    there, _ = _twist_step(retreat="done", all_done=True, ee=(0.30, 0.0, 0.3405)).cycle(0.0)
    assert there.zero and not np.any(there.twist) and there.reason == "home: every robot goal done" and there.target_wp == -1


def test_retreat_done_leaves_a_wait_with_goals_still_to_come_to_the_paper():
    out, _ = _twist_step(retreat="done").cycle(0.0)   # nothing possible, not all done
    assert out.zero and out.reason == "no allowed target under the most likely hypothesis"
    off, _ = _twist_step(retreat="off", all_done=True).cycle(0.0)
    assert off.zero and off.reason == "no allowed target under the most likely hypothesis"


def test_only_the_humans_wp_possible_means_retreat():
    """WP 2 possible and the human believed on it (P = 0.7 >= 0.5): the default holds still; with retreat it goes home."""
    held, _ = _twist_step(retreat="off", possible=(2,), belief=(0.1, 0.1, 0.7, 0.1)).cycle(0.0)
    assert held.zero and held.reason == "no allowed target under the most likely hypothesis"
    out, _ = _twist_step(possible=(2,), belief=(0.1, 0.1, 0.7, 0.1)).cycle(0.0)
    assert out.reason == "retreat: no allowed target under the most likely hypothesis" and out.target_wp == -1
    np.testing.assert_allclose(out.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)


def test_with_retreat_a_believed_hypothesis_without_target_never_creeps_towards_the_humans_wp():
    """hold_without_target false (the paper's creep) but retreat waiting: the stop no longer holds the arm, so the twist
    step must not creep towards WP 2 while the human is believed on it (0.95 > P^T); at P = 0.4 it still may."""
    out, _ = _twist_step(possible=(2,), belief=(0.0, 0.05, 0.95, 0.0), hold_without_target=False).cycle(0.0)
    assert out.reason.startswith("retreat: ") and out.target_wp == -1
    np.testing.assert_allclose(out.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)
    creep, _ = _twist_step(possible=(2,), belief=(0.2, 0.2, 0.4, 0.2), hold_without_target=False).cycle(0.0)
    assert creep.target_wp == 2 and creep.reason == ""


def test_a_wait_for_the_hand_goes_to_the_waiting_pose_and_a_stale_hand_is_the_papers_choice_noted_once():
    step = _twist_step(possible=(0, 1), human_aware=True)
    step.hand_in(0.0, [0.45, -0.2, 0.1])
    out, _ = step.cycle(0.0)
    assert out.reason == "retreat: every possible goal is within 0.35 m of the hand" and out.target_wp == -1
    np.testing.assert_allclose(out.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)
    assert step.notice == ""
    step.ee_pose(0.6, [0.30, 0.0, 0.25], HOME_Q)
    step.goals_in(0.6, (0, 1), [3, 3, 3, 3])
    step.stop_in(0.6, False)
    step.belief_in(0.6, [0.25] * 4)
    stale, _ = step.cycle(0.6)   # the hand 0.6 s old (> hand_timeout_s 0.5 s): the paper's cheapest goal, WP 1
    assert stale.target_wp == 1 and not stale.zero
    assert step.notice.startswith("human-aware goal choice off until the hand is fresh (human/hand_pose")
    step.notice = ""
    step.cycle(0.6)
    assert step.notice == ""   # once, not every cycle
    step.hand_in(0.6, [1.0, 0.0, 0.15])
    step.cycle(0.6)
    assert step.notice == "human-aware goal choice on again: the hand is fresh"


def test_an_empty_home_pose_is_where_the_arm_started():
    step = _twist_step(home_pose=())
    out, _ = step.cycle(0.0)   # the first EE pose is the waiting pose: already there
    assert out.zero and out.reason == "retreat: no possible robot goal"
    step.ee_pose(0.1, [0.30, 0.0, 0.15], HOME_Q)
    step.belief_in(0.1, [0.25] * 4)
    step.goals_in(0.1, (), [3, 3, 3, 3])
    step.stop_in(0.1, False)
    back, _ = step.cycle(0.1)
    np.testing.assert_allclose(back.twist, [0.0, 0.0, 0.2, 0.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize(("release", "possible", "all_done", "stop"),
                         [("off", (), True, True), ("done", (), False, True), ("done", (), True, False),
                          ("waiting", (), False, False), ("waiting", (2,), False, False), ("off", (2,), False, True)])
def test_the_stop_releases_exactly_the_stops_after_which_the_twist_retreats(release, possible, all_done, stop):
    """The paper's rule (nothing possible; only WP 2 possible and the human on it with P = 0.95 > P^T) decides the stop;
    with retreat the matching stops are published false so that the arm can move to the waiting pose."""
    from hrc_tool.tool.core import StopStep, StopStepParams

    step = StopStep(StopStepParams(release=release))
    step.goals_in(0.0, possible, all_done)
    step.belief_in(0.0, [0.0, 0.05, 0.95, 0.0])
    assert step.cycle(0.0).stop is stop
    assert step.cycle(1.0).stop is True   # stale inputs always stop


def test_both_profiles_wire_retreat_into_the_stop():
    from hrc_tool.tool.core import ToolParams

    default = ToolParams.from_config(yaml.safe_load((CONFIG / "tool.yaml").read_text()))
    paper = ToolParams.from_config(yaml.safe_load((CONFIG / "tool_paper.yaml").read_text()))
    assert (default.twist.policy.retreat, default.stop.release, default.twist.policy.human_aware) == (
        Retreat.WAITING, Retreat.WAITING, False)
    assert (paper.twist.policy.retreat, paper.stop.release, paper.twist.policy.human_aware) == (Retreat.DONE, Retreat.DONE, False)
    assert (paper.twist.policy.held_switch_s, paper.twist.policy.retreat_level_first) == (0.0, False)
    assert (default.twist.policy.held_switch_s, default.twist.policy.retreat_level_first) == (1.0, True)
    assert ToolParams().stop.release is Retreat.OFF


# --- held-goal set-aside and the level-first retreat (ours; off in the paper profile) --------------------------------


def _held_step(**policy):
    """EE at home, WPs 1 and 2 possible (GOAL_POINTS: WP 1 at y -0.1 and WP 2 at y 0.1 are equally far; the belief
    makes WP 1 the cheaper target: the human most likely on WP 3)."""
    return _twist_step(retreat="waiting", ee=(0.30, 0.0, 0.35), possible=(1, 2), belief=(0.0, 0.0, 0.0, 1.0), **policy)


def _feed(step, t, held):
    step.ee_pose(t, [0.30, 0.0, 0.35], HOME_Q)
    step.goals_in(t, (1, 2), [3, 3, 3, 3])
    step.stop_in(t, False)
    step.belief_in(t, [0.0, 0.0, 0.0, 1.0])
    if held is not None:
        step.safety_in(t, held)
    return step.cycle(t)[0]


def test_a_goal_the_safety_layer_holds_the_arm_from_is_set_aside_for_a_while():
    step = _held_step(held_switch_s=1.0, held_avoid_s=5.0)
    first = _feed(step, 0.0, True).target_wp
    assert first in (1, 2)
    other = 3 - first
    for t in (0.5, 0.9):
        assert _feed(step, t, True).target_wp == first and step.info == ""
    assert _feed(step, 1.0, True).target_wp == first          # held 1.0 s on the way: set aside from now
    assert step.set_aside == {first: pytest.approx(6.0)} and f"WP {first} set aside for 5 s" in step.info
    assert _feed(step, 1.1, False).target_wp == other
    assert _feed(step, 5.9, False).target_wp == other
    assert _feed(step, 6.1, False).target_wp == first          # the 5 s are over


def test_no_set_aside_without_a_hold_another_goal_or_a_fresh_verdict_or_in_the_paper_profile():
    # Never held: no set-aside.
    step = _held_step(held_switch_s=1.0)
    first = _feed(step, 0.0, False).target_wp
    assert [_feed(step, t, False).target_wp for t in (1.0, 2.0)] == [first, first] and not step.set_aside
    # Held, but the verdict stops coming (older than 0.5 s): no set-aside.
    step = _held_step(held_switch_s=1.0)
    _feed(step, 0.0, True)
    assert _feed(step, 1.5, None).target_wp == first and not step.set_aside
    # Held with one possible goal: nothing else to do, it stays the target.
    step = _twist_step(retreat="waiting", ee=(0.30, 0.0, 0.35), possible=(1,), belief=(0.0, 0.0, 0.0, 1.0), held_switch_s=1.0)
    for t in (0.0, 0.5, 1.0, 1.5):
        step.ee_pose(t, [0.30, 0.0, 0.35], HOME_Q)
        step.goals_in(t, (1,), [3, 3, 3, 3])
        step.stop_in(t, False)
        step.belief_in(t, [0.0, 0.0, 0.0, 1.0])
        step.safety_in(t, True)
        assert step.cycle(t)[0].target_wp == 1
    assert not step.set_aside
    # held_switch_s 0 (the paper's, and the code default): held for ever, the target stays.
    step = _held_step()
    assert [_feed(step, t, True).target_wp for t in (0.0, 1.0, 3.0)] == [first] * 3


def test_holds_arm_counts_only_the_body_rules():
    from hrc_tool.safety.ssm import holds_arm

    assert holds_arm(0.0, "protective_stop") and holds_arm(0.0, "protective_stop:head") and holds_arm(0.0, "clamp_guard:hand")
    assert holds_arm(0.0, "pfl_limited:forearm")
    assert not holds_arm(0.3, "protective_stop:head") and not holds_arm(0.0, "no_human") and not holds_arm(0.0, "stale_joints")
    assert not holds_arm(0.0, "disabled") and not holds_arm(1.0, "free")


def test_level_first_retreat_leaves_sideways_before_it_rises():
    """EE 0.2 m beyond and 0.15 m below home: straight there the twist rises; level first it heads for (0.30, 0, 0.20),
    i.e. along -x only (0.2 m > the switch: linear Huber region, 0.2 m/s)."""
    straight, _ = _twist_step(ee=(0.50, 0.0, 0.20)).cycle(0.0)
    assert straight.twist[2] > 0.05
    level, _ = _twist_step(ee=(0.50, 0.0, 0.20), retreat_level_first=True).cycle(0.0)
    np.testing.assert_allclose(level.twist[:3], [-0.2, 0.0, 0.0], atol=1e-9)
    # Beside home within AT_HOME_M (1 cm), or less than 3 cm below it: straight to the pose.
    above, _ = _twist_step(ee=(0.305, 0.0, 0.20), retreat_level_first=True).cycle(0.0)
    assert above.twist[2] > 0.05
    near, _ = _twist_step(ee=(0.50, 0.0, 0.33), retreat_level_first=True).cycle(0.0)
    assert near.twist[2] > 0.0
