"""Whole-session robustness runs (scripts/robustness_sessions): one lockstep station session per (tool variant,
scene, seed) with the hard (or clean) participant on a randomised layout, or the same through the live ROS
station (hrc_tool.experiment.harness); each gives a row: completed, end time, constraint violations, stalls.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common import validation
from hrc_tool.experiment.harness import WallBudget, run_launch
from hrc_tool.experiment.station_lockstep import run_station_lockstep
from hrc_tool.human.population import hard_population
from hrc_tool.sim.layout import load_station_scene
from hrc_tool.tool.core import ToolOutputs, ToolParams
from hrc_tool.tool.prediction import PredictionParams
from hrc_tool.tool.robot_goals import RobotGoalParams

CONFIG = Path(__file__).resolve().parents[3] / "config"   # the package's config/
SCENES = ("table1", "row6")
VARIANTS = ("default", "cumulative", "previous", "previous-cumulative", "paper")
LIVE_ARGS = {"default": [], "paper": ["tool_profile:=paper"]}   # the variants a live station runs: station.launch args
LIVE_BUDGET = WallBudget(slowdown=3.0, startup_s=60.0)          # wall s of a live session: 3x its sim timeout + 60 s


def tracker_rate_hz(seed: int) -> float:
    """Trackers alternate by seed: 20 Hz on even seeds, 30 Hz on odd ones."""
    return 20.0 if seed % 2 == 0 else 30.0


def tool_variant(name: str) -> ToolParams:
    """The tool's parameters of a named variant (VARIANTS); ValueError for another name."""
    default = ToolParams.from_config(yaml.safe_load((CONFIG / "tool.yaml").read_text()))
    if name == "default":
        return default
    if name == "cumulative":
        algo = RobotGoalParams(default.goal.algorithm.probability_threshold, "cumulative")
        return dataclasses.replace(default, goal=dataclasses.replace(default.goal, algorithm=algo))
    if name in ("previous", "previous-cumulative"):
        # The previous release's prediction (Eq. 1 + kappa, beta 20, median 5, restarts on gaps).
        prev = dataclasses.replace(default, prediction=PredictionParams.paper(beta=20.0, time_cost_mps=0.6, filter_window=5))
        return prev if name == "previous" else dataclasses.replace(
            prev, goal=dataclasses.replace(prev.goal, algorithm=RobotGoalParams(prev.goal.algorithm.probability_threshold,
                                                                                "cumulative")))
    if name == "paper":
        return ToolParams.from_config(yaml.safe_load((CONFIG / "tool_paper.yaml").read_text()))
    raise ValueError(f"unknown variant {name!r} ({', '.join(VARIANTS)})")


def lockstep_session(job: tuple[str, str, int, float, bool]) -> dict[str, Any]:
    """One lockstep session, ``(variant, scene, seed, timeout s, clean participant)``: its row."""
    variant, scene_name, seed, max_s, clean = job
    tracker = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    scene = load_station_scene(CONFIG / f"scenes/{scene_name}.yaml", seed)
    rate = tracker_rate_hz(seed)
    start = time.monotonic()
    r = run_station_lockstep(scene, seed, tracker, tool_variant(variant), max_duration_s=max_s,
                             population=None if clean else hard_population(), rate_hz=rate)
    goals = r.last.goals if isinstance(r.last, ToolOutputs) else None   # a tool variant: ToolCore's outputs
    return {"variant": variant, "scene": scene_name, "seed": seed, "rate_hz": rate, "completed": r.completed,
            "end_s": r.end_s, "violations": 0 if goals is None else goals.violations, "stalls": [w for _, w in r.stalls],
            "wall_s": time.monotonic() - start}


def constraint_breaks(scene_name: str, seed: int, summary: dict[str, Any]) -> int:
    """Robot goals done before the human's T_min on a robot-constraint WP, or human tasks started before
    the robot goal on a human-constraint WP, from a live session's summary."""
    scene = load_station_scene(CONFIG / f"scenes/{scene_name}.yaml", seed)
    breaks = 0
    for wp, row in zip(scene.workpieces, summary.get("workpieces", []), strict=False):
        start, done = row.get("human_start_s"), row.get("robot_done_s")
        if start is None or done is None:
            continue
        if wp.constraint == validation.ROBOT_CONSTRAINT and done < start + wp.human_task_time.min_s:
            breaks += 1
        if wp.constraint == validation.HUMAN_CONSTRAINT and start < done:
            breaks += 1
    return breaks


def live_session(variant: str, scene_name: str, seed: int, max_s: float, clean: bool, common: Sequence[str],
                 workdir: Path) -> dict[str, Any]:
    """One live station session (roslaunch on its own master through the harness, real time unless ``common``
    says otherwise): its row, as ``lockstep_session``'s."""
    rate = tracker_rate_hz(seed)
    args = [f"scene_name:={scene_name}", f"randomise_seed:={seed}", f"seed:={seed}", f"tracker_rate:={rate:g}",
            "output:=log", *([] if clean else ["difficulty:=hard"]), *LIVE_ARGS[variant], *common, f"timeout:={max_s}"]
    run = run_launch("station.launch", args, workdir, LIVE_BUDGET.seconds(max_s))
    doc: dict[str, Any]
    if not run.ended:
        doc = {"complete": False, "error": "launch did not end", "wall_s": run.wall_s}
    elif run.summary is None:
        doc = {"complete": False, "error": f"no summary (see {run.log.name})", "wall_s": run.wall_s}
    else:
        doc = {**run.summary, "wall_s": run.wall_s}
    return {"variant": variant, "scene": scene_name, "seed": seed, "rate_hz": rate, "completed": bool(doc.get("complete")),
            "end_s": float(doc.get("total_s", max_s)), "violations": constraint_breaks(scene_name, seed, doc) if doc.get("complete") else 0,
            "stalls": [doc["error"]] if "error" in doc else [], "wall_s": float(doc.get("wall_s", 0.0))}
