"""The safety layer's measured effect (scripts/ssm_effect): lockstep sessions with the monitor on and off, a
sweep of S_p's terms and the stop rule, and their tables (hrc_tool.experiment.safety_measures measures each
session). No camera: the scene's WP poses, as the oracle publishes them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_tool.baseline.fixed_order import BaselineParams
from hrc_tool.experiment.station_lockstep import run_station_lockstep
from hrc_tool.safety.ssm import SsmParams
from hrc_tool.sim.layout import load_station_scene
from hrc_tool.tool.core import ToolParams

CONFIG = Path(__file__).resolve().parents[3] / "config"   # the package's config/
# One session: (scene, participant seed = layout seed, algorithm 1 or 2, SSM overrides or None = off, timeout s, stop rule)
Job = tuple[str, int, int, dict[str, float] | None, float, str]


def safety_params(**override: Any) -> SsmParams:
    """config/safety.yaml's monitor with ``override``'s terms replaced."""
    base = SsmParams.from_config(yaml.safe_load((CONFIG / "safety.yaml").read_text())["safety"])
    return dataclasses.replace(base, **override)


def ssm_session(job: Job) -> dict[str, Any]:
    """One lockstep session (no camera) with the safety statistics: its row."""
    scene_name, seed, algorithm, ssm, max_s, stop_rule = job
    scene = load_station_scene(CONFIG / f"scenes/{scene_name}.yaml", seed)
    tracker = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    tool_cfg = yaml.safe_load((CONFIG / "tool.yaml").read_text())
    tool_cfg.setdefault("robot_stop", {})["rule"] = stop_rule
    tool = ToolParams.from_config(tool_cfg) if algorithm == 1 else None
    baseline = (BaselineParams.from_config(yaml.safe_load((CONFIG / "baseline.yaml").read_text())["baseline"])
                if algorithm == 2 else None)
    w0 = time.perf_counter()
    r = run_station_lockstep(scene, seed, tracker, tool, max_duration_s=max_s, algorithm=algorithm, baseline=baseline,
                             safety=None if ssm is None else safety_params(**ssm), safety_stats=True)
    m, s = r.measures, r.safety
    assert s is not None
    return {"scene": scene_name, "seed": seed, "algorithm": algorithm, "ssm": ssm, "stop_rule": stop_rule,
            "completed": r.completed,
            "wall_s": time.perf_counter() - w0, "total_s": m.total_s, "robot_idle_pct": m.robot_idle_pct,
            "hand_ee_min_m": m.hand_ee_true_min_m, "hand_ee_mean_m": m.hand_ee_true_mean_m,
            "hand_arm_min_m": s.min_hand_arm_m, "hand_arm_mean_m": s.mean_hand_arm_m,
            "violations": m.precedence_violations + m.simultaneous_work + r.violations,
            "inside": s.inside_steps, "inside_moving": s.inside_moving, "max_inside_mps": s.max_speed_inside_mps,
            "true_inside": s.true_inside_steps, "true_inside_moving": s.true_inside_moving,
            "max_true_inside_mps": s.max_speed_true_inside_mps, "photo_aborts": s.photo_aborts,
            "reasons": s.reasons}


def _mean(rows: list[dict[str, Any]], key: str) -> float:
    vals = [r[key] for r in rows if r[key] is not None and math.isfinite(r[key])]
    return sum(vals) / len(vals) if vals else math.nan


def _min(rows: list[dict[str, Any]], key: str) -> float:
    vals = [r[key] for r in rows if r[key] is not None and math.isfinite(r[key])]
    return min(vals) if vals else math.nan


def _pct(a: int, b: int) -> str:
    return f"{100.0 * a / b:.1f}" if b else "–"


def summarise(rows: list[dict[str, Any]]) -> list[str]:
    """The table cells of a group of sessions (HEAD): counts and sums, means, minima, the largest speeds."""
    inside, moving = sum(r["inside"] for r in rows), sum(r["inside_moving"] for r in rows)
    t_in, t_mov = sum(r["true_inside"] for r in rows), sum(r["true_inside_moving"] for r in rows)
    return [f"{sum(r['completed'] for r in rows)}/{len(rows)}", f"{_mean(rows, 'total_s'):.1f}",
            f"{_mean(rows, 'robot_idle_pct'):.1f}", f"{_min(rows, 'hand_ee_min_m'):.3f}", f"{_mean(rows, 'hand_ee_mean_m'):.3f}",
            f"{_min(rows, 'hand_arm_min_m'):.3f}", f"{_mean(rows, 'hand_arm_mean_m'):.3f}",
            str(sum(r["violations"] for r in rows)), str(sum(r["photo_aborts"] for r in rows)),
            f"{inside} / {_pct(moving, inside)}", f"{1000 * max(r['max_inside_mps'] for r in rows):.1f}",
            f"{t_in} / {_pct(t_mov, t_in)}", f"{1000 * max(r['max_true_inside_mps'] for r in rows):.1f}"]


HEAD = ["done", "total s", "robot idle %", "hand-EE min m", "hand-EE mean m", "hand-arm min m", "hand-arm mean m",
        "violations", "photo aborts", "steps < S_0 (tracked) / % moving", "max mm/s", "steps < S_0 (true) / % moving",
        "max mm/s"]


def table(first: list[str], groups: dict[tuple[str, ...], list[dict[str, Any]]]) -> str:
    """A markdown table: the ``first`` columns (each group's key), then HEAD."""
    head = first + HEAD
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, rows in groups.items():
        lines.append("| " + " | ".join([*key, *summarise(rows)]) + " |")
    return "\n".join(lines)
