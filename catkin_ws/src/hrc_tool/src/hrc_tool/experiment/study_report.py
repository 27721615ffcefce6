"""The study report: a Markdown file with PNG figures from the trial records of
``scripts/run_experiment`` (hrc_tool.experiment.study). Figures: a Gantt of who works on which WP when for a
sample of participants (every arm), idle-time bars with error bars, hand-EE distance distributions, the sweep.
Tables: per arm, the paper's ANOVA next to ours with the paired tests, effect sizes and the normality and
variance checks (hrc_tool.experiment.stats), the camera-rate check, the speed of the runs.

Only the numbers come from the records; the prose that explains them is written against the measured
figures and says where it is fixed text.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from hrc_tool.experiment.stats import PAPER, STUDY_MEASURES, MeasureStats, paper_table  # noqa: E402
from hrc_tool.experiment.study import ARMS, SWEEP_KEYS, Comparison, compare_arms, load_trials  # noqa: E402

ARM_COLOURS = {"alg1": "#1f77b4", "alg2": "#ff7f0e", "paper": "#7f7f7f"}
KEY_MEASURES = (("total_s", "total time", "s", 1), ("robot_idle_pct", "robot idle", "%", 1),
                ("human_idle_pct", "human idle", "%", 1), ("hand_ee_true_mean_m", "hand-EE average (true)", "m", 3),
                ("hand_ee_true_min_m", "hand-EE minimum (true)", "m", 3))


@dataclass
class StudyResults:
    root: Path
    manifest: dict[str, Any]
    trials: list[dict[str, Any]]
    sweeps: dict[str, dict[float, list[dict[str, Any]]]] = field(default_factory=dict)
    camera: dict[float, list[dict[str, Any]]] = field(default_factory=dict)
    runs: list[dict[str, Any]] = field(default_factory=list)


def load_study(root: Path) -> StudyResults:
    """The main study under ``root`` and, if there, its sweeps (sweep/KEY=VALUE/) and camera check (camera/hz=R/)."""
    manifest = json.loads((root / "study.json").read_text()) if (root / "study.json").exists() else {}
    res = StudyResults(root, manifest, load_trials(root) if (root / "trials").exists() else [])
    for d in sorted((root / "sweep").glob("*=*")) if (root / "sweep").exists() else []:
        key, _, value = d.name.partition("=")
        if key in SWEEP_KEYS:
            res.sweeps.setdefault(key, {})[float(value)] = load_trials(d)
    for d in sorted((root / "camera").glob("hz=*")) if (root / "camera").exists() else []:
        res.camera[float(d.name.partition("=")[2])] = load_trials(d)
    if (root / "runs.jsonl").exists():
        res.runs = [json.loads(line) for line in (root / "runs.jsonl").read_text().splitlines() if line.strip()]
    return res


def _m(doc: Mapping[str, Any], key: str) -> float:
    v = doc["summary"].get(key) if doc.get("summary") else None
    if key == "simultaneous_work" and doc.get("summary"):
        v = len(doc["summary"]["simultaneous_work_wps"])
    return math.nan if v is None else float(v)


def _by_arm(trials: Sequence[Mapping[str, Any]], completed_only: bool = True) -> dict[str, list[Mapping[str, Any]]]:
    out: dict[str, list[Mapping[str, Any]]] = {}
    for d in trials:
        if d.get("summary") and (d["completed"] or not completed_only):
            out.setdefault(d["arm"], []).append(d)
    return {a: out[a] for a in ARMS if a in out}


def _ms(values: Sequence[float], digits: int) -> str:
    v = np.array([x for x in values if math.isfinite(x)])
    if v.size == 0:
        return "-"
    sd = f" ± {np.std(v, ddof=1):.{digits}f}" if v.size > 1 else ""
    return f"{np.mean(v):.{digits}f}{sd}"


def _p(p: float) -> str:
    return "-" if math.isnan(p) else ("< 0.001" if p < 0.001 else f"{p:.3f}")


# --- figures ---------------------------------------------------------------------------------------------


def gantt(docs: Sequence[Mapping[str, Any]], path: Path, n_wp: int) -> None:
    """One participant's trials, one panel per arm: per WP the human task (upper half) and the robot's
    approach (light) and photo (dark) (lower half); then the human's and the robot's idle time."""
    fig, axes = plt.subplots(len(docs), 1, figsize=(10, 1.1 + 1.9 * len(docs)), sharex=True, squeeze=False)
    end = max(d["summary"]["total_s"] for d in docs)
    for ax, d in zip(axes[:, 0], docs, strict=True):
        ivs = d["summary"]["intervals"]
        names = [w["name"] for w in d["summary"]["workpieces"]]
        rows: dict[int | str, int] = {**{i: n_wp + 1 - i for i in range(n_wp)}, "human idle": 1, "robot idle": 0}
        tasks = sorted((iv for iv in ivs if iv["agent"] == "robot" and iv["kind"] == "task"), key=lambda iv: iv["start_s"])
        for iv in ivs:
            a, b = iv["start_s"], iv["end_s"]
            if iv["agent"] == "human" and iv["kind"] == "task":
                ax.broken_barh([(a, b - a)], (rows[iv["wp"]] + 0.02, 0.43), color="#2ca02c")
            elif iv["agent"] == "human":
                ax.broken_barh([(a, max(b - a, 0.05))], (rows["human idle"] + 0.1, 0.8), color="#2ca02c", alpha=0.35)
            elif iv["kind"] == "task":
                ax.broken_barh([(a, b - a)], (rows[iv["wp"]] - 0.45, 0.43), color="#d62728")
            elif iv["kind"] == "moving":
                nxt = next((t for t in tasks if t["start_s"] >= b - 1e-6), None)
                if nxt is not None:
                    ax.broken_barh([(a, b - a)], (rows[nxt["wp"]] - 0.45, 0.43), color="#d62728", alpha=0.3)
            elif iv["kind"] in ("idle", "finished_early"):
                ax.broken_barh([(a, max(b - a, 0.05))], (rows["robot idle"] + 0.1, 0.8), color="#d62728", alpha=0.35)
        ax.set_yticks([n_wp + 1 - i for i in range(n_wp)] + [1, 0], [*names, "human idle", "robot idle"])
        for i in range(n_wp):
            ax.axhline(n_wp + 1 - i - 0.5, color="0.85", lw=0.5)
        m = d["summary"]
        status = "" if d["completed"] else " - INCOMPLETE (timed out)"
        ax.set_title(f"participant {d['participant']}, {ARMS[d['arm']].label} (trial {d['position']}){status}: "
                     f"total {m['total_s']:.1f} s, robot idle {m['robot_idle_pct']:.0f} %, human idle {m['human_idle_pct']:.0f} %",
                     fontsize=9, loc="left")
        ax.set_ylim(-0.6, n_wp + 1.6)
    axes[-1, 0].set_xlabel("time from the operator's go (s)")
    axes[-1, 0].set_xlim(0, end * 1.02)
    handles = [Rectangle((0, 0), 1, 1, color=c, alpha=al) for c, al in
               (("#2ca02c", 1.0), ("#d62728", 0.3), ("#d62728", 1.0), ("#2ca02c", 0.35), ("#d62728", 0.35))]
    fig.legend(handles, ["human task (upper half)", "robot approach to the WP", "robot photo (lower half)", "human idle",
                         "robot idle"], loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def idle_bars(by_arm: Mapping[str, Sequence[Mapping[str, Any]]], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 3.8))
    keys = (("robot_idle_pct", "robot idle"), ("human_idle_pct", "human idle"))
    arms = list(by_arm)
    width = 0.8 / max(len(arms), 1)
    rng = np.random.default_rng(0)
    for j, arm in enumerate(arms):
        for i, (k, _) in enumerate(keys):
            v = np.array([_m(d, k) for d in by_arm[arm]])
            x = i + (j - (len(arms) - 1) / 2) * width
            ax.bar(x, v.mean(), width * 0.9, yerr=v.std(ddof=1) if v.size > 1 else 0, capsize=4, color=ARM_COLOURS[arm],
                   label=f"{arm}: {ARMS[arm].label} (n = {v.size})" if i == 0 else None, alpha=0.85)
            ax.scatter(x + rng.uniform(-width / 4, width / 4, v.size), v, s=8, color="k", zorder=3)
    ax.set_xticks(range(len(keys)), [lab for _, lab in keys])
    ax.set_ylabel("% of the total task time (mean ± SD; dots: trials)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def distance_figure(by_arm: Mapping[str, Sequence[Mapping[str, Any]]], path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    arms = list(by_arm)
    for ax, (k, title) in zip(axes[:2], (("hand_ee_true_mean_m", "average per trial"), ("hand_ee_true_min_m", "minimum per trial")),
                              strict=True):
        data = [[_m(d, k) for d in by_arm[a]] for a in arms]
        ax.boxplot(data, tick_labels=arms, widths=0.5)
        for i, v in enumerate(data):
            ax.scatter(np.full(len(v), i + 1) + np.linspace(-0.12, 0.12, len(v)), v, s=9, color=ARM_COLOURS[arms[i]], zorder=3)
        ax.set_title(f"hand-EE distance, {title} (true hand)", fontsize=9)
        ax.set_ylabel("m")
    ax = axes[2]
    for a in arms:
        hists: list[Mapping[str, Any]] = [d["hand_ee_histogram"] for d in by_arm[a] if d.get("hand_ee_histogram")]
        if not hists:
            continue
        n = max(len(h["true"]) for h in hists)
        counts = np.zeros(n)
        for h in hists:
            counts[: len(h["true"])] += h["true"]
        b = hists[0]["bin_m"]
        edges = np.arange(n + 1) * b
        ax.stairs(counts / counts.sum() / b, edges, label=a, color=ARM_COLOURS[a], lw=1.5)
    ax.set_title("all samples, pooled over trials (true hand, 30 Hz)", fontsize=9)
    ax.set_xlabel("hand-EE distance (m)")
    ax.set_ylabel("density (1/m)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sweep_figure(key: str, points: Mapping[float, Sequence[Mapping[str, Any]]], path: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    values = sorted(points)
    for ax, (k, lab) in zip(axes, (("robot_idle_pct", "robot idle (%)"), ("human_idle_pct", "human idle (%)"),
                                   ("total_s", "total time (s)")), strict=True):
        for arm in ("alg1", "alg2"):
            mean, sd = [], []
            for v in values:
                x = np.array([_m(d, k) for d in points[v] if d["arm"] == arm and d["completed"]])
                mean.append(x.mean() if x.size else math.nan)
                sd.append(x.std(ddof=1) if x.size > 1 else 0.0)
            ax.errorbar(values, mean, yerr=sd, marker="o", capsize=3, color=ARM_COLOURS[arm], label=ARMS[arm].label)
        ax.set_xlabel(key)
        ax.set_ylabel(lab)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- tables ----------------------------------------------------------------------------------------------


def arm_table(trials: Sequence[Mapping[str, Any]]) -> str:
    rows = ["| arm | trials | completed | precedence violations | same-WP work | stalled constraints reported | "
            + " | ".join(f"{lab} ({u})" for _, lab, u, _ in KEY_MEASURES) + " |",
            "|---|---|---|---|---|---|" + "---|" * len(KEY_MEASURES)]
    for arm, docs in _by_arm(trials, completed_only=False).items():
        done = [d for d in docs if d["completed"]]
        rows.append(
            f"| {arm}: {ARMS[arm].label} | {len(docs)} | {len(done)} | {int(sum(_m(d, 'precedence_violations') for d in docs))} | "
            f"{int(sum(_m(d, 'simultaneous_work') for d in docs))} | {sum(1 for d in docs if d.get('stalls'))} trials | "
            + " | ".join(_ms([_m(d, k) for d in done], nd) for k, _, _, nd in KEY_MEASURES) + " |")
    return "\n".join(rows)


def per_trial_table(trials: Sequence[Mapping[str, Any]]) -> str:
    rows = ["| participant | order | arm | completed | total s | robot idle % | human idle % | hand-EE avg / min m | "
            "violations | same-WP | wall s | × real time |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for d in trials:
        s = d["summary"]
        rows.append(f"| {d['participant']} | {' → '.join(d['order'])} | {d['arm']} | {'yes' if d['completed'] else 'NO'} | "
                    f"{s['total_s']:.1f} | {s['robot_idle_pct']:.1f} | {s['human_idle_pct']:.1f} | "
                    f"{_m(d, 'hand_ee_true_mean_m'):.3f} / {_m(d, 'hand_ee_true_min_m'):.3f} | {s['precedence_violations']} | "
                    f"{len(s['simultaneous_work_wps'])} | {d['wall_s']:.1f} | {d['rtf']:.2f} |")
    return "\n".join(rows)


def sweep_table(key: str, points: Mapping[float, Sequence[Mapping[str, Any]]]) -> str:
    rows = [f"| {key} | pairs | robot idle Alg. 1 / Alg. 2 (%) | Alg. 1 − Alg. 2 | F(1, 2n−2), p | paired t p | d_z | "
            "human idle Alg. 1 / Alg. 2 (%) | F, p | total Alg. 1 / Alg. 2 (s) | robot busy Alg. 2 (s) vs human busy (s) | "
            "violations / same-WP |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in sorted(points):
        docs = points[v]
        c = compare_arms(docs)
        r, h, t = (c.stats.get(k) for k in ("robot_idle_pct", "human_idle_pct", "total_s"))
        alg2 = [d for d in docs if d["arm"] == "alg2" and d["completed"]]
        robot_busy = [_m(d, "total_s") - _m(d, "robot_idle_s") for d in alg2]
        human_busy = [_m(d, "total_s") - _m(d, "human_idle_s") for d in alg2]
        viol = int(sum(_m(d, "precedence_violations") for d in docs))
        same = int(sum(_m(d, "simultaneous_work") for d in docs))
        if r is None or h is None or t is None:
            rows.append(f"| {v:g} | {len(c.participants)} | - | - | - | - | - | - | - | - | - | {viol} / {same} |")
            continue
        rows.append(f"| {v:g} | {r.n} | {r.mean_1:.1f} / {r.mean_2:.1f} | {r.diff_mean:+.1f} ({r.rel_change_pct:+.0f} %) | "
                    f"F = {r.anova_f:.2f}, p {_p(r.anova_p)} | {_p(r.paired_p)} | {r.cohen_dz:.2f} | "
                    f"{h.mean_1:.1f} / {h.mean_2:.1f} | F = {h.anova_f:.2f}, p {_p(h.anova_p)} | {t.mean_1:.1f} / {t.mean_2:.1f} | "
                    f"{np.mean(robot_busy):.1f} vs {np.mean(human_busy):.1f} | {viol} / {same} |")
    return "\n".join(rows)


def sweep_reading(key: str, points: Mapping[float, Sequence[Mapping[str, Any]]]) -> str:
    """What the sweep shows, from its numbers: the first value at which the robot's work (Alg. 2) reaches half
    the human's, and the sign of the robot-idle difference there and at the largest value."""
    rows = []
    for v in sorted(points):
        c = compare_arms(points[v])
        r, h, t = (c.stats.get(k) for k in ("robot_idle_pct", "human_idle_pct", "total_s"))
        alg2 = [d for d in points[v] if d["arm"] == "alg2" and d["completed"]]
        if r is None or h is None or t is None or not alg2:
            continue
        share = np.mean([(_m(d, "total_s") - _m(d, "robot_idle_s")) / (_m(d, "total_s") - _m(d, "human_idle_s")) for d in alg2])
        rows.append((v, share, r, h, t))
    if len(rows) < 2:
        return "Too few completed pairs for a reading of the sweep."
    v, share, r, h, t = rows[-1]
    text = (f"Reading (generated from the table): from `{key}` = {rows[0][0]:g} to {v:g} the robot's busy time under "
            f"Algorithm 2 goes from {100 * rows[0][1]:.0f} % to {100 * share:.0f} % of the human's, and its idle time from "
            f"{rows[0][2].mean_2:.0f} % to {r.mean_2:.0f} %. The robot-idle difference Algorithm 1 − Algorithm 2 goes from "
            f"{rows[0][2].diff_mean:+.1f} to {r.diff_mean:+.1f} points (paired p {_p(r.paired_p)}, d_z {r.cohen_dz:.2f}). ")
    worse = [f"{vv:g}" for vv, _, rr, _, _ in rows if rr.diff_mean > 0 and rr.paired_p < 0.05]
    better = [f"{vv:g}" for vv, _, rr, _, _ in rows if rr.diff_mean < 0 and rr.paired_p < 0.05]
    text += (f"Paired p < 0.05 with Algorithm 1 idling less at: {', '.join(better) or 'none'}; idling more at: "
             f"{', '.join(worse) or 'none'}. ")
    if not better:
        text += ("So making the robot's work comparable to the human's does **not** bring out the paper's −40 % here. ")
    if t.mean_1 > t.mean_2 and h.mean_1 > h.mean_2:
        text += (f"At {v:g} the trials are longer with Algorithm 1 ({t.mean_1:.1f} against {t.mean_2:.1f} s) and the human "
                 f"idles more ({h.mean_1:.1f} against {h.mean_2:.1f} %): the tool sends the robot to the free and "
                 f"human-constraint WPs as soon as they are possible, the simulated participant then waits for (or gives "
                 f"way to) a robot holding still over the WP it wants next, and robot idle is a share of that longer trial. ")
    text += ("Algorithm 2 as built here (human-constraint WPs first, a free WP only after the human's announced "
             "completion; docs/design.md, \"Algorithm 2\") never makes the human wait on a free WP. The paper does not say which fixed order or which rule on free WPs its "
             "Algorithm 2 used; a baseline that visits the WPs in scene order and waits at each would idle more - not "
             "measured here.")
    return text


def camera_table(main: Sequence[Mapping[str, Any]], camera: Mapping[float, Sequence[Mapping[str, Any]]],
                 main_hz: float) -> tuple[str, dict[str, float]]:
    """Per camera rate, every (participant, arm) trial's measures; and the largest difference from the main run."""
    by_key = {d["key"]: d for d in main}
    runs = {main_hz: [d for d in main if any(d["key"] == e["key"] for docs in camera.values() for e in docs)], **camera}
    rows = ["| camera Hz | trial | frames | tool got the poses at s | total s | robot idle % | human idle % | hand-EE avg / min m | wall s |",
            "|---|---|---|---|---|---|---|---|---|"]
    worst: dict[str, float] = {k: 0.0 for k, _, _, _ in KEY_MEASURES}
    for hz in sorted(runs):
        for d in runs[hz]:
            s = d["summary"]
            cam = d.get("camera") or {}
            first = cam.get("first_publication_s")
            rows.append(f"| {hz:g}{' (study)' if hz == main_hz else ''} | {d['key']} | {cam.get('frames', '-')} | "
                        f"{'-' if first is None else f'{first:.2f}'} | {s['total_s']:.2f} | {s['robot_idle_pct']:.2f} | "
                        f"{s['human_idle_pct']:.2f} | {_m(d, 'hand_ee_true_mean_m'):.4f} / {_m(d, 'hand_ee_true_min_m'):.4f} | "
                        f"{d['wall_s']:.1f} |")
            ref = by_key.get(d["key"])
            if ref is not None:
                for k in worst:
                    worst[k] = max(worst[k], abs(_m(d, k) - _m(ref, k)))
    return "\n".join(rows), worst


def comparison_section(c: Comparison, title: str) -> str:
    if not c.stats:
        return (f"{title}: fewer than two participants completed both trials ({len(c.participants)}); "
                f"no statistics (participants with an incomplete trial: {list(c.excluded)}).\n")
    ex = f"; excluded (an incomplete trial): {list(c.excluded)}" if c.excluded else ""
    return f"{title}: {len(c.participants)} participants with both trials complete{ex}.\n\n{paper_table(c.stats)}\n"


def _stat(s: MeasureStats | None, unit: str, digits: int) -> str:
    if s is None:
        return "-"
    return (f"{s.mean_1:.{digits}f} ± {s.sd_1:.{digits}f} {unit} (Alg. 1) vs {s.mean_2:.{digits}f} ± {s.sd_2:.{digits}f} {unit} "
            f"(Alg. 2), F(1, {s.anova_df_within}) = {s.anova_f:.2f}, p {_p(s.anova_p)}; paired t = {s.paired_t:.2f}, "
            f"p {_p(s.paired_p)}; Wilcoxon p {_p(s.wilcoxon_p)}; d_z = {s.cohen_dz:.2f}")


def speed_section(res: StudyResults, live: StudyResults | None) -> str:
    lines = ["| run | mode | jobs | trials | wall | sim time | × real time (sim / wall) | trial wall per arm |",
             "|---|---|---|---|---|---|---|---|"]
    for r in [*res.runs, *(live.runs if live else [])]:
        per = ", ".join(f"{a} {v['trials']} trials {v['trial_wall_s'] / 60:.1f} min" for a, v in r["per_arm"].items() if v["trials"])
        extra = f", camera {r['camera_hz']:g} Hz" if r.get("camera_hz") else (f", rtf {r['rtf_setting']:g}" if r.get("rtf_setting") is not None else "")
        lines.append(f"| {r['t']} | {r['mode']}{extra} | {r['jobs']} | {r['trials']} | {r['wall_s'] / 60:.1f} min | "
                     f"{r['sim_s'] / 60:.1f} min | {r['rtf']:.2f} | {per} |")
    return "\n".join(lines)


def pair_wall(trials: Sequence[Mapping[str, Any]], arms: Sequence[str]) -> tuple[int, float, float]:
    """(trials, summed trial wall s, summed sim s) of the given arms."""
    docs = [d for d in trials if d["arm"] in arms]
    return len(docs), sum(d["wall_s"] for d in docs), sum(d["sim_end_s"] for d in docs)


def live_section(live: StudyResults, main: Sequence[Mapping[str, Any]]) -> str:
    by_key = {d["key"]: d for d in main}
    rows = ["| trial | live total s | lockstep total s | live / lockstep robot idle % | live / lockstep human idle % | "
            "live / lockstep hand-EE avg m | live wall s | live × real time | bag |", "|---|---|---|---|---|---|---|---|---|"]
    for d in live.trials:
        ref = by_key.get(d["key"])
        s = d["summary"]
        rs = ref["summary"] if ref else None

        def pair(k: str, nd: int, s: Mapping[str, Any] = s, rs: Mapping[str, Any] | None = rs) -> str:
            a = s.get(k)
            b = None if rs is None else rs.get(k)
            return f"{'-' if a is None else f'{a:.{nd}f}'} / {'-' if b is None else f'{b:.{nd}f}'}"

        ref_total = "-" if rs is None else f"{rs['total_s']:.1f}"
        rows.append(f"| {d['key']} | {s['total_s']:.1f} | {ref_total} | "
                    f"{pair('robot_idle_pct', 1)} | {pair('human_idle_pct', 1)} | {pair('hand_ee_true_mean_m', 3)} | "
                    f"{d['wall_s']:.0f} | {d['rtf']:.2f} | {d['files']['bag']} |")
    return "\n".join(rows)


# --- the report ------------------------------------------------------------------------------------------


def write_report(res: StudyResults, out: Path, command: str, live: StudyResults | None = None, n_gantt: int = 3,
                 notes: str = "") -> Path:
    """README.md and PNGs into ``out``; returns the README's path."""
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.png"):
        old.unlink()
    trials = [d for d in res.trials if d.get("summary")]
    by_arm = _by_arm(trials)
    n_wp = len(trials[0]["summary"]["workpieces"]) if trials else 4
    cond = res.manifest.get("condition", {})
    main_cmp = compare_arms(trials)
    paper_cmp = compare_arms(trials, "paper", "alg2")
    people = sorted({d["participant"] for d in trials})
    figs: list[str] = []

    sample = [k for k in people if all(any(d["participant"] == k and d["arm"] == a for d in trials) for a in ("alg1", "alg2"))]
    for k in sample[:n_gantt]:
        docs = sorted((d for d in trials if d["participant"] == k), key=lambda d: list(ARMS).index(d["arm"]))
        name = f"gantt_p{k:02d}.png"
        gantt(docs, out / name, n_wp)
        figs.append(name)
    if by_arm:
        idle_bars(by_arm, out / "idle_bars.png")
        distance_figure(by_arm, out / "hand_ee_distance.png")
    for key, points in res.sweeps.items():
        sweep_figure(key, points, out / f"sweep_{key}.png")

    s = main_cmp.stats
    r_idle, h_idle = s.get("robot_idle_pct"), s.get("human_idle_pct")
    ee_mean, ee_min = s.get("hand_ee_true_mean_m"), s.get("hand_ee_true_min_m")
    alg2_docs = [d for d in trials if d["arm"] == "alg2" and d["completed"]]
    robot_busy = np.mean([_m(d, "total_s") - _m(d, "robot_idle_s") for d in alg2_docs]) if alg2_docs else math.nan
    human_busy = np.mean([_m(d, "total_s") - _m(d, "human_idle_s") for d in alg2_docs]) if alg2_docs else math.nan
    n_pairs_main = sum(1 for d in trials if d["arm"] in ("alg1", "alg2"))
    _, wall_pairs, sim_pairs = pair_wall(trials, ("alg1", "alg2"))
    main_jobs = next((r["jobs"] for r in res.runs if r["mode"] == "lockstep"), 1)

    md: list[str] = []
    md.append("# The simulated user study (seed paper Sections 5–6)\n")
    md.append(f"Regenerate (a few tens of minutes on 2 cores; see the speed section):\n\n```\n{command}\n```\n")
    md.append(
        f"Mode **{res.manifest.get('mode', '?')}**, scene `{res.manifest.get('scene', '?')}`, {len(people)} participants "
        f"(participant k = participant seed k = layout seed k: each on its own randomised WP layout, the same for all its "
        f"trials), order seed {res.manifest.get('seed', '?')} (which of Algorithm 1 and 2 first, a fair coin per "
        f"participant; the paper profile third), full stack: the world camera rendered at "
        f"**{cond.get('camera_hz', '?')} frames per second of sim time** (1280×720, the station's default renderer: the raster) → AprilTag detection → "
        f"perception's own per-frame rules → WP and photo goal poses 0.1 s later, the simulated participant (clean, 30 Hz "
        f"tracker; it starts at the controller's `tool/ready`), the tool (`config/tool.yaml`) or the Algorithm 2 baseline "
        f"(`config/baseline.yaml`), the pybullet JACO2 and its photo task (hold {cond.get('photo_hold_s', '?')} s). "
        f"Timeout {res.manifest.get('max_s', '?')} s of sim time. Records: one JSON per trial (timeline, intervals, "
        f"measures), `scripts/run_experiment` (hrc_tool/experiment/study.py); this page: `scripts/study_report`.\n")
    if notes:
        md.append(notes + "\n")

    md.append("## What is not simulated\n")
    md.append("**The survey (Table 2) is not simulated**: it is what people felt (safety, partnership, trust), and a "
              "simulated participant has no such answers; we report none. Nor are the paper's verbal feedback and its "
              "two exclusions for technical issues: here a participant is left out of the paired statistics only if one "
              "of its trials did not complete, and the table says which. The simulated participant does not learn or "
              "tire, so the random order of the two trials (kept in every record) cannot change a measure; it is drawn "
              "because the protocol draws it.\n")

    md.append("## Per arm\n")
    md.append("Means ± SD over the completed trials. Robot idle = the robot neither moves towards a goal nor takes a "
              "photo, from its own motion and task record (not `/robot/stop`, which Algorithm 2 has not); human idle = "
              "not yet started, waiting, giving way, or done while the robot still works (definitions: README, "
              "\"Measures\").\n")
    md.append(arm_table(trials) + "\n")

    notes_md = []
    for d in trials:
        sw = d["summary"]["simultaneous_work_wps"]
        if sw:
            notes_md.append(f"- `{d['key']}`: same-WP work on {', '.join(f'wp{w + 1}' for w in sw)} for "
                            f"{d['summary']['simultaneous_work_s']:.1f} s (the robot's photo while the human worked there).")
        if not d["completed"] and d["arm"] != "paper":
            why = "; ".join(sorted({x["report"].split(";")[0] for x in d.get("stalls", [])})) or "timed out"
            notes_md.append(f"- `{d['key']}` did not complete ({why}); the participant is left out of the paired "
                            f"statistics, as the paper left out two.")
    if notes_md:
        md.append("Trials to look at:\n\n" + "\n".join(notes_md) + "\n")

    md.append("## Algorithm 1 against Algorithm 2 (the paper's analysis)\n")
    md.append(comparison_section(main_cmp, "Algorithm 1 (tool, default profile) against Algorithm 2"))
    md.append("The paper's test is a one-way ANOVA of the two groups (F(1, 2n−2); 13 usable participants gave F(1, 24)). "
              "Each participant did both trials, so the paired t test, the Wilcoxon signed-rank test and the effect size "
              "d_z (mean / SD of the paired differences) are the fitting ones; Shapiro–Wilk (per group and of the "
              "differences) and Levene (median-centred) say how far the ANOVA's assumptions hold.\n")
    md.append(f"- **Robot idle**: {_stat(r_idle, '%', 1)}. Paper: −40 % with Algorithm 1, F(1, 24) = {PAPER['robot_idle_pct'].f}, p {PAPER['robot_idle_pct'].p}.")
    md.append(f"- **Human idle**: {_stat(h_idle, '%', 1)}. Paper: about +12 % with Algorithm 1, F(1, 24) = {PAPER['human_idle_pct'].f}, p {PAPER['human_idle_pct'].p}.")
    md.append(f"- **Hand–EE average (true hand)**: {_stat(ee_mean, 'm', 3)}. Paper: n.s., F(1, 24) = {PAPER['hand_ee_true_mean_m'].f}, p {PAPER['hand_ee_true_mean_m'].p}.")
    md.append(f"- **Hand–EE minimum (true hand)**: {_stat(ee_min, 'm', 3)}. Paper: n.s., F(1, 24) = {PAPER['hand_ee_true_min_m'].f}, p {PAPER['hand_ee_true_min_m'].p}.\n")

    md.append("### Why our robot idle differs from the paper's\n")
    md.append(
        f"In this simulation the robot's work is short against the human's: under Algorithm 2 the robot was busy "
        f"(moving to a WP or holding for a photo) {robot_busy:.1f} s of a trial on average, the human {human_busy:.1f} s "
        f"(four photos of a {cond.get('photo_hold_s', 1)} s hold plus ~0.5–2 s moves, against four human tasks of 12–18 s "
        f"mean). Whatever the algorithm, the robot then waits for the human most of the time: robot idle is high for "
        f"both, and the difference the tool can make is bounded by how much robot work there is to move earlier. The "
        f"paper's robot task (a real arm moving and taking a quality-check photo) took a much larger share of the "
        f"trial, so the robot's waiting under the fixed order was a large part of its time. We did **not** tune any "
        f"parameter to the paper's −40 %. The sweep below shows how the difference moves with the parameter that "
        f"sets the robot's share of the work.\n")

    if paper_cmp.stats or paper_cmp.excluded:
        md.append("## The paper profile (a third arm)\n")
        paper_docs = [d for d in res.trials if d["arm"] == "paper"]
        n_done = sum(1 for d in paper_docs if d["completed"])
        stalls = sum(1 for d in paper_docs if d.get("stalls"))
        robot_done = [sum(1 for w in d["summary"]["workpieces"] if w["robot_done_s"] is not None) for d in paper_docs]
        human_done = [sum(1 for w in d["summary"]["workpieces"] if w["human_end_s"] is not None) for d in paper_docs]
        md.append(
            f"Algorithm 1 with `config/tool_paper.yaml` (Eq. 1 as written, β 10, raw hand, point goals, the paper's "
            f"restarting timers): {n_done} of {len(paper_docs)} trials completed; {stalls} reported a stalled robot "
            f"constraint; robot tasks done per trial {min(robot_done, default=0)}–{max(robot_done, default=0)} of {n_wp}, "
            f"human tasks {min(human_done, default=0)}–{max(human_done, default=0)} of {n_wp}. As measured before "
            f"(README, \"Prediction\"): with Eq. 1 as written a hand resting on a WP never holds P > P^T for T_min, so "
            f"Algorithm I never frees the robot-constraint WPs and the robot waits there until the timeout (the Gantt "
            f"charts show it). Its measures at the timeout are not comparable, so the paired statistics below use only "
            f"completed pairs.\n")
        md.append(comparison_section(paper_cmp, "Paper profile against Algorithm 2"))

    md.append("## Figures\n")
    md.append("Idle time per arm (mean ± SD, dots = trials):\n\n![idle](idle_bars.png)\n")
    md.append("Hand–EE distance: per-trial average and minimum (what the ANOVA compares), and every 30 Hz sample pooled "
              "over the trials:\n\n![distance](hand_ee_distance.png)\n")
    md.append("Who works on which WP when, for a sample of participants (all arms of each; time from the operator's go). "
              "Per WP: the human's task in the upper half, the robot's approach (light) and photo (dark) in the lower "
              "half:\n")
    for name in figs:
        md.append(f"![{name}]({name})\n")

    for key, points in res.sweeps.items():
        md.append(f"## Sweep: {key}\n")
        n = len({d['participant'] for docs in points.values() for d in docs})
        cam_hz = next(iter(points.values()))[0]["condition"]["camera_hz"]
        md.append(f"Algorithm 1 and 2 in lockstep, {n} participants (the study's first {n}, same layouts and orders), at "
                  f"each value of `{key}`, the lockstep camera at {cam_hz:g} Hz (the measures do not depend on it, see "
                  f"\"Camera rate\"), everything else as in the study. The last columns put the robot's busy time "
                  f"under Algorithm 2 next to the human's: the tool can only save robot idle time when there is robot "
                  f"work to move into the human's working time.\n")
        md.append(sweep_table(key, points) + "\n")
        md.append(f"![sweep](sweep_{key}.png)\n")
        md.append(sweep_reading(key, points) + "\n")

    if res.camera:
        table, worst = camera_table(trials, res.camera, float(cond.get("camera_hz", 0)))
        md.append("## Camera rate\n")
        md.append("The same participants and arms at other lockstep world-camera rates. The WPs do not move during a "
                  "trial, so the rate changes how many frames are rendered (and the wall time), not what perception "
                  "publishes: the participant starts at the controller's go, so the poses' first arrival does not shift the "
                  "trial either. Largest difference from the study's rate over these trials: "
                  + ", ".join(f"{lab} {worst[k]:.{nd}f} {u}" for k, lab, u, nd in KEY_MEASURES) + ".\n")
        md.append(table + "\n")

    md.append("## Speed\n")
    n_main, wall_main, sim_main = pair_wall(trials, ("alg1", "alg2"))
    if n_main:
        md.append(f"The {n_pairs_main} trials of Algorithms 1 and 2: {wall_pairs / 60:.1f} min of trial wall time for "
                  f"{sim_pairs / 60:.1f} min of sim time ({sim_pairs / wall_pairs:.2f}× real time per trial), i.e. about "
                  f"{wall_pairs / main_jobs / 60:.1f} min with {main_jobs} jobs on this 2-core machine as the study ran (shared "
                  f"with the other runs below). "
                  + "".join(f"Alone (run of {r['t']}): {r['trials']} trials in {r['wall_s'] / 60:.1f} min wall with {r['jobs']} jobs, "
                            f"{r['rtf']:.1f}x real time (target: the 30 trials within 5 min). "
                            for r in res.runs if r["mode"].startswith("lockstep") and r["trials"] == n_pairs_main
                            and not r["per_arm"].get("paper", {}).get("trials"))
                  + "Each run below is one invocation of `scripts/run_experiment` (it prints the same figures); the "
                  "machine was shared with other jobs during these runs, so the figures are upper bounds.\n")
    md.append(speed_section(res, live) + "\n")
    if live is not None and live.trials:
        md.append("## Live ROS graph\n")
        md.append(f"The same trials through `station.launch` on its own master (`--mode live`, real_time_factor "
                  f"{live.manifest.get('rtf', '?')}, camera at the scene's 5 Hz), each with its summary JSON and bag:\n")
        md.append(live_section(live, trials) + "\n")

    md.append("## Every trial\n")
    md.append(per_trial_table(trials) + "\n")
    path = out / "README.md"
    path.write_text("\n".join(md))
    return path


__all__ = ["STUDY_MEASURES", "StudyResults", "load_study", "write_report"]
