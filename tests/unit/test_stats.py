"""Study statistics against values computed by hand (closed forms, not scipy)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hrc_tool.experiment.measures import TrialMeasures
from hrc_tool.experiment.stats import compare, compare_algorithms, paper_table


def t4_two_sided_p(t: float) -> float:
    """Two-sided p of Student's t with 4 degrees of freedom, from its closed-form CDF
    F(t) = 1/2 + (3/8) u (1 - t^2 / (12 (1 + t^2/4))), u = t / sqrt(1 + t^2/4)."""
    u = t / math.sqrt(1.0 + t * t / 4.0)
    return 2.0 * (1.0 - (0.5 + 3.0 / 8.0 * u * (1.0 - t * t / (12.0 * (1.0 + t * t / 4.0)))))


def test_one_way_anova_and_levene_hand_computed() -> None:
    # Groups [1, 2, 3] and [2, 4, 6]: means 2 and 4, grand mean 3; SS_between = 3*1 + 3*1 = 6 (df 1),
    # SS_within = 2 + 8 = 10 (df 4); F = 6 / (10 / 4) = 2.4, and F(1, 4) = t^2 with 4 df.
    s = compare([1.0, 2.0, 3.0], [2.0, 4.0, 6.0], "x")
    assert (s.anova_f, s.anova_df_within) == (pytest.approx(2.4), 4)
    assert s.anova_p == pytest.approx(t4_two_sided_p(math.sqrt(2.4)), rel=1e-9)
    # Levene (median centred): |x - median| = [1, 0, 1] and [2, 0, 2]: means 2/3, 4/3, grand 1;
    # SS_between = 6 * (1/3)^2 = 2/3, SS_within = 2/3 + 8/3 = 10/3; W = (2/3) / ((10/3) / 4) = 0.8.
    assert s.levene_w == pytest.approx(0.8)
    assert s.levene_p == pytest.approx(t4_two_sided_p(math.sqrt(0.8)), rel=1e-9)
    assert (s.mean_1, s.sd_1, s.mean_2, s.sd_2) == pytest.approx((2.0, 1.0, 4.0, 2.0))
    assert s.rel_change_pct == pytest.approx(-50.0)


def test_paired_t_wilcoxon_and_effect_size_hand_computed() -> None:
    # d = Alg. 1 - Alg. 2 = [1, 2, 3, 4, 5]: mean 3, sd sqrt(10/4); t = 3 / (sd / sqrt 5) = 3 sqrt 2 (4 df);
    # d_z = 3 / sd; every difference positive: signed-rank W = min(15, 0) = 0, exact p = 2 / 2^5.
    s = compare([2.0, 4.0, 6.0, 8.0, 10.0], [1.0, 2.0, 3.0, 4.0, 5.0])
    assert s.paired_t == pytest.approx(3.0 * math.sqrt(2.0))
    assert s.paired_p == pytest.approx(t4_two_sided_p(3.0 * math.sqrt(2.0)), rel=1e-9)
    assert s.cohen_dz == pytest.approx(3.0 / math.sqrt(2.5))
    assert s.cohen_dz == pytest.approx(s.paired_t / math.sqrt(s.n))
    assert (s.wilcoxon_w, s.wilcoxon_p) == (0.0, pytest.approx(2.0 / 32.0))
    assert s.diff_mean == pytest.approx(3.0) and s.anova_df_within == 8
    assert 0.0 <= s.shapiro_p_1 <= 1.0 and 0.0 <= s.shapiro_p_diff <= 1.0


def test_shapiro_flags_a_clearly_non_normal_sample() -> None:
    skewed = [0.0] * 9 + [10.0, 0.1, 0.2]
    s = compare(skewed, list(range(12)))
    assert s.shapiro_p_1 < 0.01 and s.shapiro_p_2 > 0.5   # evenly spaced values look normal enough


def test_constant_measures_give_nan_not_an_error() -> None:
    s = compare([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], "simultaneous_work")
    assert math.isnan(s.paired_t) and math.isnan(s.wilcoxon_p) and math.isnan(s.cohen_dz) and math.isnan(s.rel_change_pct)
    with pytest.raises(ValueError, match=r"measure: need two equally long 1-D samples of >= 2 pairs, got \(2,\), \(1,\)"):
        compare([1.0, 2.0], [1.0])


def _trial(robot_idle: float, human_idle: float, true_mean: float | None) -> TrialMeasures:
    return TrialMeasures(True, 60.0, 0.6 * robot_idle, robot_idle, 0.6 * human_idle, human_idle, 10.0, 4.0, true_mean, 0.1, 100,
                         None, None, 0, 0, (), (), 0.0)


def test_compare_algorithms_and_the_table_next_to_the_paper() -> None:
    pairs = [(_trial(50.0 + i, 10.0 + i, 0.4), _trial(80.0 + 2 * i, 5.0, 0.3 + 0.01 * i)) for i in range(4)]
    pairs.append((_trial(52.0, 11.0, None), dataclasses.replace(_trial(83.0, 5.0, 0.33), hand_ee_true_mean_m=None)))
    res = compare_algorithms(pairs)
    assert res["robot_idle_pct"].n == 5 and res["hand_ee_true_mean_m"].n == 4   # a trial without samples is left out
    assert "hand_ee_tracked_mean_m" not in res                                   # no tracked samples at all
    table = paper_table(res)
    assert "| robot idle | 51.6 ± 1.1 % |" in table   # 50, 51, 52, 53, 52: sd sqrt(5.2 / 4)
    assert "F(1, 24) = 79.52, p < 0.001" in table and "F(1, 8) =" in table
