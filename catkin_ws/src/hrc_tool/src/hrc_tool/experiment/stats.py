"""Statistics of the study (seed paper Section 6), per measure, from paired trials: each participant did the
task once with Algorithm 1 (the tool) and once with Algorithm 2 (the baseline).

* means and sample SDs (ddof 1) per algorithm;
* the paper's test: one-way ANOVA of the two groups, F(1, 2n - 2) and p (the paper reports F(1, 24) for 13
  participants per group; it treats the two trials as independent groups);
* since the trials are paired, the paired t test and the Wilcoxon signed-rank test on the differences, and the
  effect size Cohen's d_z = mean(d) / sd(d) (d = Alg. 1 - Alg. 2; equal to t / sqrt(n));
* the assumptions: Shapiro-Wilk normality per group and of the differences, Levene's test (median centred,
  Brown-Forsythe) for equal variances.

Every test is scipy.stats's; nothing here re-derives a distribution. ``paper_table`` prints our figures next
to the paper's.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from hrc_tool.experiment.measures import TrialMeasures

# The measures compared, in table order, with how they are printed.
STUDY_MEASURES: tuple[tuple[str, str, str], ...] = (
    ("robot_idle_pct", "robot idle", "%"),
    ("human_idle_pct", "human idle", "%"),
    ("hand_ee_true_mean_m", "hand-EE average (true hand)", "m"),
    ("hand_ee_true_min_m", "hand-EE minimum (true hand)", "m"),
    ("hand_ee_tracked_mean_m", "hand-EE average (tracked hand)", "m"),
    ("hand_ee_tracked_min_m", "hand-EE minimum (tracked hand)", "m"),
    ("total_s", "total time", "s"),
    ("precedence_violations", "precedence violations", ""),
    ("simultaneous_work", "simultaneous work on one WP", ""),
)


@dataclass(frozen=True)
class PaperResult:
    change: str     # Alg. 1 against Alg. 2, as the paper says it
    f: float        # F(1, 24)
    p: str


# Seed paper Section 6 (13 participants per group).
PAPER: dict[str, PaperResult] = {
    "robot_idle_pct": PaperResult("-40 % with Alg. 1", 79.52, "< 0.001"),
    "human_idle_pct": PaperResult("+12 % with Alg. 1", 8.18, "0.009"),
    "hand_ee_true_mean_m": PaperResult("n.s.", 1.98, "0.173"),
    "hand_ee_true_min_m": PaperResult("n.s.", 1.2, "0.284"),
}
PAPER_N_PER_GROUP = 13


@dataclass(frozen=True)
class MeasureStats:
    name: str
    n: int                  # participants (pairs)
    mean_1: float           # Algorithm 1 (the tool)
    sd_1: float
    mean_2: float           # Algorithm 2 (the baseline)
    sd_2: float
    diff_mean: float        # mean of Alg. 1 - Alg. 2
    rel_change_pct: float   # 100 (mean_1 - mean_2) / mean_2 (nan if mean_2 is 0)
    anova_f: float          # one-way ANOVA, F(1, anova_df_within)
    anova_df_within: int    # 2n - 2
    anova_p: float
    paired_t: float
    paired_p: float
    wilcoxon_w: float       # scipy's statistic: the smaller signed-rank sum
    wilcoxon_p: float
    cohen_dz: float
    shapiro_p_1: float
    shapiro_p_2: float
    shapiro_p_diff: float
    levene_w: float
    levene_p: float


def _quiet(fn: object, *args: ArrayLike) -> tuple[float, float]:
    """(statistic, p) of a scipy test, (nan, nan) where it is undefined (constant data, too few values)."""
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")   # constant input: the nan result says it
            res = fn(*args)  # type: ignore[operator]
        return float(res.statistic), float(res.pvalue)
    except ValueError:
        return math.nan, math.nan


def compare(values_1: ArrayLike, values_2: ArrayLike, name: str = "") -> MeasureStats:
    """Statistics of one measure; values_1[i] and values_2[i] are participant i's trials with Alg. 1 and 2."""
    a, b = np.asarray(values_1, dtype=float), np.asarray(values_2, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size < 2:
        raise ValueError(f"{name or 'measure'}: need two equally long 1-D samples of >= 2 pairs, got {a.shape}, {b.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"{name or 'measure'}: non-finite values")
    n = int(a.size)
    d = a - b
    f, p_f = _quiet(stats.f_oneway, a, b)
    t, p_t = _quiet(stats.ttest_rel, a, b)
    w, p_w = (math.nan, math.nan) if not np.any(d) else _quiet(stats.wilcoxon, a, b)
    sd_d = float(np.std(d, ddof=1))
    dz = float(np.mean(d)) / sd_d if sd_d > 0 else math.nan
    shapiro = [(_quiet(stats.shapiro, x)[1] if x.size >= 3 and np.ptp(x) > 0 else math.nan) for x in (a, b, d)]
    lev_w, lev_p = _quiet(stats.levene, a, b)
    mean_2 = float(np.mean(b))
    return MeasureStats(
        name=name, n=n, mean_1=float(np.mean(a)), sd_1=float(np.std(a, ddof=1)), mean_2=mean_2, sd_2=float(np.std(b, ddof=1)),
        diff_mean=float(np.mean(d)), rel_change_pct=100.0 * float(np.mean(d)) / mean_2 if mean_2 != 0 else math.nan,
        anova_f=f, anova_df_within=2 * n - 2, anova_p=p_f, paired_t=t, paired_p=p_t, wilcoxon_w=w, wilcoxon_p=p_w,
        cohen_dz=dz, shapiro_p_1=shapiro[0], shapiro_p_2=shapiro[1], shapiro_p_diff=shapiro[2], levene_w=lev_w, levene_p=lev_p,
    )


def measure_values(trials: Sequence[TrialMeasures], name: str) -> list[float]:
    """One measure over trials (``simultaneous_work`` is the count of WPs); None (no samples) -> nan."""
    values = []
    for m in trials:
        v = getattr(m, name)
        values.append(math.nan if v is None else float(v))
    return values


def compare_algorithms(pairs: Sequence[tuple[TrialMeasures, TrialMeasures]],
                       names: Sequence[str] | None = None) -> dict[str, MeasureStats]:
    """Per measure (STUDY_MEASURES by default), the statistics over participants' (Alg. 1, Alg. 2) trials.
    A measure that is not finite in some trial (e.g. no tracked samples) leaves those pairs out."""
    names = list(names) if names is not None else [k for k, _, _ in STUDY_MEASURES]
    out = {}
    for name in names:
        a = np.array(measure_values([p[0] for p in pairs], name))
        b = np.array(measure_values([p[1] for p in pairs], name))
        keep = np.isfinite(a) & np.isfinite(b)
        if keep.sum() >= 2:
            out[name] = compare(a[keep], b[keep], name)
    return out


def _num(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.2f}"


def _p(p: float) -> str:
    if math.isnan(p):
        return "-"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def paper_table(results: Mapping[str, MeasureStats]) -> str:
    """A Markdown table of our figures next to the paper's (Section 6)."""
    labels = {k: (label, unit) for k, label, unit in STUDY_MEASURES}
    rows = ["| measure | Alg. 1 mean ± SD | Alg. 2 mean ± SD | Alg. 1 - Alg. 2 (relative) | ANOVA F(1, 2n-2), p | "
            "paired t, p | Wilcoxon p | d_z | Shapiro p (1 / 2 / diff) | Levene p | paper |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for key, s in results.items():
        label, unit = labels.get(key, (key, ""))
        digits = 3 if unit == "m" else 1 if unit in ("%", "s") else 2
        unit_s = f" {unit}" if unit else ""
        paper = PAPER.get(key)
        paper_s = f"{paper.change}; F(1, {2 * PAPER_N_PER_GROUP - 2}) = {paper.f:g}, p {paper.p}" if paper else "-"
        rel = "-" if math.isnan(s.rel_change_pct) else f"{s.rel_change_pct:+.0f} %"
        rows.append(
            f"| {label} | {s.mean_1:.{digits}f} ± {s.sd_1:.{digits}f}{unit_s} | {s.mean_2:.{digits}f} ± {s.sd_2:.{digits}f}{unit_s} | "
            f"{s.diff_mean:+.{digits}f}{unit_s} ({rel}) | F(1, {s.anova_df_within}) = {_num(s.anova_f)}, p {_p(s.anova_p)} | "
            f"{_num(s.paired_t)}, {_p(s.paired_p)} | {_p(s.wilcoxon_p)} | {_num(s.cohen_dz)} | "
            f"{_p(s.shapiro_p_1)} / {_p(s.shapiro_p_2)} / {_p(s.shapiro_p_diff)} | {_p(s.levene_p)} | {paper_s} |")
    return "\n".join(rows)
