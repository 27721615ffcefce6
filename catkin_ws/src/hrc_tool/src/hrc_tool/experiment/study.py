"""The user study of seed paper Sections 5-6, simulated: its plan, one trial in lockstep, the trial
records kept on disk, and the statistics over them. ROS-free; ``study_live`` runs the same plan on the live
ROS graph, ``scripts/run_experiment`` drives both and ``scripts/study_report`` writes the report.

**Design.** Participant k (k = 0 .. n-1) is the simulated participant of seed k on its own randomised WP
layout (``load_station_scene(scene, k)``); all its trials use that one layout, as both of a person's trials
used one station setup in the paper, so that the paired difference is the algorithm's and not the layout's.
The study is two pairs (``PAIRS``), each run as the paper's experiment: every participant does the task once
with each algorithm of the pair, in an order drawn from the study seed (a fair coin per participant and pair,
as the paper's random choice of the first algorithm).

* **ours**: Algorithm 1 = the tool with the default profile (``alg1``) against the best Algorithm 2 variant as
  measured (``OURS_ALG2``), on our station (``Condition()``: the safety layer on, 1 s photo).
* **paper**: the tool with the paper profile (``paper``, ``config/tool_paper.yaml``) against the paper's
  Algorithm 2 (``alg2_paper``, ``config/baseline_paper.yaml``: scene order, a free WP at once), on the paper's
  station (``PAPER_STATION``: no safety layer, the paper robot's task length).

The Algorithm 2 variants (``ALG2_VARIANTS``: the sequence and free-WP rules crossed; ``alg2`` =
``config/baseline.yaml``) run on our station to pick the best Algorithm 2 for our pair by measurement. The simulated participant does not learn or
tire, so the order cannot change a measure (the records keep it, and the runner runs the trials of a
participant in it); it is drawn because the protocol draws it.

**Conditions** (``Condition``): the world-camera rate of the lockstep path (``camera_hz``; 0 = the scene's
poses, no camera), and the parameters a sweep varies: the photo hold (``photo_hold_s``: robot_sim's
``hold_s`` and the measures' robot-task length), the participant's task times (``task_time_scale``: mean,
spread and T_min of every human task) and the robot's speed (``robot_speed_scale``: the tool's and the
baseline's cruise speeds and Cartesian limits; <= 1, the JACO2's limits are the defaults).

**Records.** One JSON per finished trial, ``trials/<key>.json`` (written whole or not at all, so an
interrupted trial leaves nothing and is redone), holding the plan entry, the condition, the session summary
(``SessionSummary.to_dict``: the measures at its top level, per-WP records, the intervals of who did what
when, the timeline), the wall time and the real-time factor.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.geometry import FloatArray
from hrc_common.scene import Scene, TaskTime, load_scene
from hrc_tool.baseline.fixed_order import BaselineParams
from hrc_tool.experiment.lockstep_camera import LockstepCameraParams
from hrc_tool.experiment.measures import ContactMeasures, MeasureParams, Timeline, TrialMeasures, hand_ee_distances
from hrc_tool.experiment.safety_measures import SafetyStats
from hrc_tool.experiment.station_lockstep import LockstepResult, run_station_lockstep
from hrc_tool.experiment.stats import MeasureStats, compare_algorithms
from hrc_tool.human.participant_params import ParticipantPopulation
from hrc_tool.safety.ssm import SsmParams
from hrc_tool.sim.layout import load_station_scene
from hrc_tool.tool.core import ToolParams

# Trial record schema. 2: the measures of fluency in the summary (measures.py) and the condition's safety_mode;
# a schema 1 record loads with them None (not measured) and its condition's safety_mode "default".
SCHEMA = 2
SAFETY_MODES = ("default", "ssm", "pfl", "hybrid", "off")   # default: config/safety.yaml's own mode


@dataclass(frozen=True)
class Arm:
    name: str        # key in records and tables
    algorithm: int   # 1 the tool, 2 the baseline
    profile: str     # tool profile: default | paper ("-" for the baseline)
    label: str
    baseline: str = "baseline"                         # the baseline's config/<name>.yaml (algorithm 2)
    overrides: tuple[tuple[str, str], ...] = ()        # baseline keys set over that file (the variants)


ARMS: dict[str, Arm] = {
    "alg1": Arm("alg1", 1, "default", "Algorithm 1 (tool, default profile)"),
    "alg2": Arm("alg2", 2, "-", "Algorithm 2, config/baseline.yaml (planned order, free WP after the human)"),
    "paper": Arm("paper", 1, "paper", "Algorithm 1, paper profile"),
    "alg2_paper": Arm("alg2_paper", 2, "-", "the paper's Algorithm 2 (scene order, free WP at once)", "baseline_paper"),
    "alg2_planned_immediate": Arm("alg2_planned_immediate", 2, "-", "Algorithm 2 variant: planned order, free WP at once",
                                  overrides=(("sequence", "planned"), ("free_wp_rule", "immediate"))),
    "alg2_scene_after_human": Arm("alg2_scene_after_human", 2, "-", "Algorithm 2 variant: scene order, free WP after the human",
                                  overrides=(("sequence", "scene"), ("free_wp_rule", "after_human"))),
    "alg2_scene_immediate": Arm("alg2_scene_immediate", 2, "-", "Algorithm 2 variant: scene order, free WP at once",
                                overrides=(("sequence", "scene"), ("free_wp_rule", "immediate"))),
}
# The Algorithm 2 variants measured on our station: the sequence and free-WP rules crossed (alg2 = the file's).
ALG2_VARIANTS = ("alg2", "alg2_planned_immediate", "alg2_scene_after_human", "alg2_scene_immediate")
# Our pair's Algorithm 2: the best variant as measured (the report's "Which Algorithm 2 for our pair": on our
# station, scene order with a free WP after the human's announcement had the shortest trials, no same-WP work;
# config/baseline.yaml, the shipped default, is kept and measured beside it as alg2).
OURS_ALG2 = "alg2_scene_after_human"
# The two pairs of the study, each (Algorithm 1, Algorithm 2). A pair's order per participant is drawn from its
# own stream of the study seed.
PAIRS: dict[str, tuple[str, str]] = {"ours": ("alg1", OURS_ALG2), "paper": ("paper", "alg2_paper")}
PAIRED_ARMS = PAIRS["ours"]

SWEEP_KEYS = ("photo_hold_s", "task_time_scale", "robot_speed_scale", "ssm")   # ssm: 0 = off, 1 = on, or a safety mode
DISTANCE_BIN_M = 0.02   # m, bins of the per-sample hand-EE distance histogram kept per trial


@dataclass(frozen=True)
class Condition:
    camera_hz: float = 0.5          # lockstep world camera, frames per s of sim time (0 = no camera)
    photo_hold_s: float = 1.0       # s, the photo hold (robot_sim hold_s; config/sim.yaml)
    task_time_scale: float = 1.0    # x the scene's human task times (mean, std, T_min)
    robot_speed_scale: float = 1.0  # x the cruise speeds and Cartesian limits of tool and baseline (<= 1)
    ssm: bool = True                # the safety layer (config/safety.yaml) between controller and arm, as station.launch's ssm
    safety_mode: str = "default"    # with ssm: the safety layer's mode (SAFETY_MODES; default = safety.yaml's own)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> Condition:
        """From a record's ``condition`` (a schema 1 one has no safety_mode: "default"); an unknown key is an error."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(doc) - names)
        if unknown:
            raise ValueError(f"condition: unknown key(s) {unknown}; known are {sorted(names)}")
        return cls(**doc)

    def __post_init__(self) -> None:
        if self.safety_mode not in SAFETY_MODES:
            raise ValueError(f"safety_mode must be one of {SAFETY_MODES}, got {self.safety_mode!r}")
        if not self.ssm and self.safety_mode != "default":
            raise ValueError(f"safety_mode {self.safety_mode!r} needs the safety layer (ssm true); without it there is none")
        if not (math.isfinite(self.camera_hz) and self.camera_hz >= 0):
            raise ValueError(f"camera_hz must be >= 0, got {self.camera_hz!r}")
        for name in ("photo_hold_s", "task_time_scale", "robot_speed_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be > 0, got {v!r}")
        if not isinstance(self.ssm, bool):
            raise ValueError(f"ssm must be true or false, got {self.ssm!r}")
        if self.robot_speed_scale > 1.0:
            raise ValueError(f"robot_speed_scale must be <= 1 (the defaults are the JACO2's limits), got {self.robot_speed_scale}")

    def with_value(self, key: str, value: float | str) -> Condition:
        if key not in SWEEP_KEYS:
            raise ValueError(f"cannot sweep {key!r}; known are {SWEEP_KEYS}")
        if key == "ssm":
            if isinstance(value, str):   # a safety mode by name; "off" = no safety layer, as ssm 0
                if value not in SAFETY_MODES:
                    raise ValueError(f"ssm is swept as 0, 1 or a safety mode {SAFETY_MODES}, got {value!r}")
                if value == "off":
                    return dataclasses.replace(self, ssm=False, safety_mode="default")
                return dataclasses.replace(self, ssm=True, safety_mode=value)
            if value not in (0, 1):
                raise ValueError(f"ssm is swept as 0 (off) or 1 (on), got {value!r}")
            return dataclasses.replace(self, ssm=bool(value), safety_mode="default")
        if isinstance(value, str):
            raise ValueError(f"{key} is swept as numbers, got {value!r}")
        return dataclasses.replace(self, **{key: float(value)})  # type: ignore[arg-type]  # key: a float field


# The paper's station (Section 5; where it is silent, the authors' code). No speed and separation monitor: the
# paper's robot had the stop rule only. The robot's task on a WP: the paper gives no duration ("take WP photo",
# Table 1); the authors' fixed-sequence mover (itia_kinova/src/move_like_pomdp.cpp) makes three moves per object
# (above it, down 0.31 m, up again) and sleeps 10 s after each, so their robot spent three 10 s pauses on every
# WP: the hold is 30 s (assumed: that the pauses were the robot's work on the WP; swept, PAPER_HOLD_SWEEP_S).
# Speeds and the planned-move switch (0.03 m) are the paper profile's and config/baseline_paper.yaml's; the human
# task times are the scene's (the paper gives none; the authors' pomdp_tsr_with_constraint.cpp assumes a human
# task done after 12 s, the T_min of wp1 and wp4 here).
PAPER_PHOTO_HOLD_S = 30.0
PAPER_HOLD_SWEEP_S = (1.0, 10.0)        # s, the other robot task lengths the report runs the paper pair at
PAPER_STATION = Condition(photo_hold_s=PAPER_PHOTO_HOLD_S, ssm=False)


@dataclass(frozen=True)
class TrialSpec:
    participant: int       # participant number = participant seed = layout seed
    arm: str
    position: int          # 1, 2, 3: which trial of this participant
    order: tuple[str, ...]  # this participant's arms in the order run

    @property
    def key(self) -> str:
        return f"p{self.participant:02d}_{self.arm}"

    @property
    def algorithm(self) -> int:
        return ARMS[self.arm].algorithm

    @property
    def profile(self) -> str:
        return ARMS[self.arm].profile


def participant_orders(participants: Sequence[int], seed: int, arms: Sequence[str]) -> dict[int, tuple[str, ...]]:
    """Per participant, the order of its trials: each pair of ``PAIRS`` present in ``arms`` by a fair coin
    (pair "ours" from ``seed``, pair "paper" from (``seed``, 1); drawn for every participant number up to the
    largest, so a participant's order does not depend on which others run), pair by pair, then any further
    arm in ``arms``' order (the Algorithm 2 variants)."""
    for a in arms:
        if a not in ARMS:
            raise ValueError(f"unknown arm {a!r}; known are {sorted(ARMS)}")
    if not participants:
        return {}
    n = max(participants) + 1
    coins = {name: np.random.default_rng(seed if i == 0 else (seed, i)).random(n) < 0.5 for i, name in enumerate(PAIRS)}
    paired = {a for pair in PAIRS.values() for a in pair}
    out = {}
    for k in participants:
        order: list[str] = []
        for name, pair in PAIRS.items():
            mine = [a for a in pair if a in arms]
            if coins[name][k]:
                mine.reverse()
            order += mine
        out[k] = (*order, *[a for a in arms if a not in paired])
    return out


def plan(participants: Sequence[int], seed: int, arms: Sequence[str] = PAIRS["ours"]) -> list[TrialSpec]:
    """Every trial of the study, participant by participant, each participant's in its drawn order."""
    orders = participant_orders(participants, seed, arms)
    return [TrialSpec(k, arm, i + 1, order) for k, order in orders.items() for i, arm in enumerate(order)]


# --- configuration of one trial --------------------------------------------------------------------


def scaled_task_times(scene: Scene, factor: float) -> Scene:
    """The scene with every human task time (mean, std, T_min) times ``factor``: what the participant
    dwells and what Algorithm I waits for (T_min) scale together, as hrc_tool.human.population.scale_task_times."""
    if factor == 1.0:
        return scene
    wps = tuple(dataclasses.replace(w, human_task_time=TaskTime(w.human_task_time.mean_s * factor,
                                                                   w.human_task_time.sd_s * factor,
                                                                   w.human_task_time.min_s * factor))
                for w in scene.workpieces)
    return dataclasses.replace(scene, workpieces=wps)


def _scaled_speeds(block: Mapping[str, Any], factor: float) -> dict[str, Any]:
    out = dict(block)
    for k in ("cruise_linear_mps", "cruise_angular_radps", "max_linear_mps", "max_angular_radps"):
        if k in out:
            out[k] = float(out[k]) * factor
    return out


@dataclass(frozen=True)
class StudyConfig:
    """Where the station's files are; the defaults are the package's config/."""

    config_dir: Path
    scene_name: str = "table1"

    @property
    def scene_path(self) -> Path:
        return self.config_dir / f"scenes/{self.scene_name}.yaml"

    def tool_config(self, profile: str) -> dict[str, Any]:
        name = {"default": "tool.yaml", "paper": "tool_paper.yaml"}[profile]
        doc: dict[str, Any] = yaml.safe_load((self.config_dir / name).read_text())
        return doc

    def baseline_config(self, arm: str = "alg2") -> dict[str, Any]:
        """The baseline block of the arm's config file, with the arm's overrides."""
        a = ARMS[arm]
        doc: dict[str, Any] = yaml.safe_load((self.config_dir / f"{a.baseline}.yaml").read_text())["baseline"]
        doc.update(dict(a.overrides))
        return doc

    def tool_params(self, profile: str, cond: Condition) -> ToolParams:
        cfg = self.tool_config(profile)
        if cond.robot_speed_scale != 1.0:
            cfg["robot_twist"] = _scaled_speeds(cfg.get("robot_twist") or {}, cond.robot_speed_scale)
        return ToolParams.from_config(cfg)

    def baseline_params(self, cond: Condition, arm: str = "alg2") -> BaselineParams:
        return BaselineParams.from_config(_scaled_speeds(self.baseline_config(arm), cond.robot_speed_scale))

    def safety_params(self, cond: Condition) -> SsmParams | None:
        """config/safety.yaml's monitor with ``cond.ssm``; None without it (the station without a safety node)."""
        if not cond.ssm:
            return None
        params = SsmParams.from_config(yaml.safe_load((self.config_dir / "safety.yaml").read_text())["safety"])
        return params if cond.safety_mode == "default" else dataclasses.replace(params, safety_mode=cond.safety_mode)

    def T_base_tracker(self) -> FloatArray:
        T_base_tracker: FloatArray = load_extrinsics(self.config_dir / "extrinsics/sim_tracker.yaml").T_parent_child
        return T_base_tracker

    def scenes(self, layout_seed: int, cond: Condition) -> tuple[Scene, Scene]:
        """(the trial's randomised scene, the nominal scene file perception is configured with), task times scaled."""
        return (scaled_task_times(load_station_scene(self.scene_path, layout_seed), cond.task_time_scale),
                scaled_task_times(load_scene(self.scene_path), cond.task_time_scale))


Progress = Callable[[float, int, int], None]   # (sim time s, human tasks completed, robot tasks done)


def run_tool_session(config: StudyConfig, seed: int, *, profile: str = "default", camera_hz: float = 0.0,
                     ssm: bool = False, tracker_rate_hz: float = 30.0, max_duration_s: float = 300.0,
                     population: ParticipantPopulation | None = None) -> LockstepResult:
    """One lockstep session of the tool from the station's config files: participant ``seed`` on layout ``seed``,
    the tool profile's YAML, the sim tracker's extrinsics, the lockstep camera at ``camera_hz`` (0 = the scene's
    WP poses, no camera), the safety layer with ``ssm``. The one builder of scripts/run_lockstep and
    scripts/lockstep_digest (a session as the study runs it, without the study's trial record)."""
    cond = Condition(camera_hz=camera_hz, ssm=ssm)
    scene, nominal = config.scenes(seed, cond)
    return run_station_lockstep(scene, seed, config.T_base_tracker(), config.tool_params(profile, cond),
                                max_duration_s=max_duration_s, rate_hz=tracker_rate_hz,
                                camera=LockstepCameraParams(rate_hz=camera_hz) if camera_hz > 0 else None,
                                nominal_scene=nominal, population=population, safety=config.safety_params(cond))


def run_lockstep_trial(spec: TrialSpec, cond: Condition, config: StudyConfig, max_duration_s: float = 240.0,
                       progress: Progress | None = None, cache_dir: Path | None = None) -> dict[str, Any]:
    """One trial in lockstep (run_station_lockstep: the participant, perception from rendered images at
    ``cond.camera_hz``, the tool or the baseline, the pybullet JACO2); its record (see the module doc)."""
    scene, nominal = config.scenes(spec.participant, cond)
    camera = LockstepCameraParams(rate_hz=cond.camera_hz) if cond.camera_hz > 0 else None
    w0 = time.perf_counter()
    r = run_station_lockstep(
        scene, spec.participant, config.T_base_tracker(), algorithm=spec.algorithm,
        tool=config.tool_params(spec.profile, cond) if spec.algorithm == 1 else None,
        baseline=config.baseline_params(cond, spec.arm) if spec.algorithm == 2 else None,
        measure_params=MeasureParams(photo_hold_s=cond.photo_hold_s), max_duration_s=max_duration_s,
        camera=camera, nominal_scene=nominal, cache_dir=cache_dir, progress=progress,
        safety=config.safety_params(cond))
    wall = time.perf_counter() - w0
    assert r.summary is not None
    doc = trial_header(spec, cond, "lockstep", config)
    doc.update(
        completed=bool(r.completed), sim_end_s=r.end_s, start_s=r.start_s, wall_s=wall,
        rtf=r.end_s / wall if wall > 0 else math.nan, max_duration_s=max_duration_s,
        stalls=[{"t_s": t, "report": why} for t, why in r.stalls], controller_violations=r.violations,
        costs={k: {"calls": n, "wall_s": s} for k, (n, s) in r.costs.items()},
        summary=r.summary.to_dict())
    if r.safety is not None:
        doc["safety"] = safety_record(r.safety)
    if r.timeline is not None:
        doc["hand_ee_histogram"] = distance_histogram(r.timeline, r.summary.measures.total_s, cond.photo_hold_s)
    if r.camera is not None:
        c = r.camera
        doc["camera"] = {"frames": c.frames, "publications": c.publications, "render_s": c.render_s,
                         "detect_s": c.detect_s, "first_publication_s": c.first_publication_s}
    return doc


def safety_record(st: SafetyStats) -> dict[str, Any]:
    """The safety layer's figures of one trial (hrc_tool.experiment.safety_measures), JSON-ready (None for inf)."""
    def num(v: float) -> float | None:
        return v if math.isfinite(v) else None
    return {"steps": st.steps, "zero_steps": st.zero_steps, "scaled_steps": st.scaled_steps,
            "inside_steps": st.inside_steps, "inside_moving": st.inside_moving,
            "max_speed_inside_mps": st.max_speed_inside_mps, "true_inside_steps": st.true_inside_steps,
            "true_inside_moving": st.true_inside_moving, "max_speed_true_inside_mps": st.max_speed_true_inside_mps,
            "min_true_separation_m": num(st.min_true_separation_m), "min_hand_arm_m": num(st.min_hand_arm_m),
            "mean_hand_arm_m": num(st.mean_hand_arm_m), "photo_aborts": st.photo_aborts, "reasons": dict(st.reasons)}


def distance_histogram(tl: Timeline, total_s: float, photo_hold_s: float) -> dict[str, Any]:
    """Counts of the per-sample hand-EE distances over the trial (true and tracked hand), in DISTANCE_BIN_M
    bins from 0: the distribution behind the trial's mean and minimum."""
    ee_timeout_s = MeasureParams(photo_hold_s=photo_hold_s).ee_timeout_s
    out: dict[str, Any] = {"bin_m": DISTANCE_BIN_M}
    for name, t, xyz in (("true", tl.hand_true_t_s, tl.hand_true_xyz), ("tracked", tl.hand_tracked_t_s, tl.hand_tracked_xyz)):
        d = hand_ee_distances(t, xyz, tl.ee_t_s, tl.ee_xyz, ee_timeout_s, tl.start_s, tl.start_s + total_s)
        out[name] = np.bincount((d / DISTANCE_BIN_M).astype(int)).tolist() if d.size else []
    return out


def trial_header(spec: TrialSpec, cond: Condition, mode: str, config: StudyConfig) -> dict[str, Any]:
    return {"schema": SCHEMA, "key": spec.key, "mode": mode, "scene": config.scene_name, "participant": spec.participant,
            "participant_seed": spec.participant, "layout_seed": spec.participant, "arm": spec.arm,
            "algorithm": spec.algorithm, "profile": spec.profile, "position": spec.position, "order": list(spec.order),
            "condition": dataclasses.asdict(cond)}


# --- records on disk ---------------------------------------------------------------------------------


def trial_path(out_dir: Path, spec: TrialSpec) -> Path:
    return out_dir / "trials" / f"{spec.key}.json"


def write_json(path: Path, doc: Mapping[str, Any]) -> None:
    """Whole or not at all: a temporary file in the same directory, then an atomic rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f, indent=1, allow_nan=True)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_manifest(out_dir: Path, manifest: Mapping[str, Any]) -> None:
    """Write ``study.json`` on the first run; a rerun into the same directory must have the same settings
    (else its finished trials would not be this study's)."""
    path = out_dir / "study.json"
    if path.exists():
        old = json.loads(path.read_text())
        manifest = dict(manifest)
        # A schema 1 manifest's condition has no safety_mode: compare with the defaults filled in.
        for m in (old, manifest):
            if isinstance(m.get("condition"), Mapping):
                m["condition"] = dataclasses.asdict(Condition.from_dict(m["condition"]))
        # The schema is each trial record's own (a schema 1 trial is kept and loads with the fluency measures None).
        diff = sorted(k for k in set(old) | set(manifest)
                      if k not in ("participants", "arms", "schema") and old.get(k) != manifest.get(k))
        if diff:
            raise ValueError(f"{out_dir} holds a study with other settings ({', '.join(f'{k}: {old.get(k)!r} -> {manifest.get(k)!r}' for k in diff)}); "
                             "use another --out")
        merged = dict(manifest)
        merged["participants"] = sorted(set(old.get("participants", [])) | set(manifest.get("participants", [])))
        merged["arms"] = [a for a in ARMS if a in set(old.get("arms", [])) | set(manifest.get("arms", []))]
        manifest = merged
    write_json(path, manifest)


def pending(out_dir: Path, specs: Iterable[TrialSpec]) -> list[TrialSpec]:
    """The trials without a record (never run, or interrupted)."""
    return [s for s in specs if not trial_path(out_dir, s).exists()]


def load_trials(out_dir: Path) -> list[dict[str, Any]]:
    """Every trial record under ``out_dir/trials``, by participant and arm."""
    docs = [json.loads(p.read_text()) for p in sorted((out_dir / "trials").glob("p*.json"))]
    newer = [d["key"] for d in docs if int(d.get("schema", 1)) > SCHEMA]
    if newer:
        raise ValueError(f"{out_dir}: trial records {newer[:3]} have schema > {SCHEMA} (written by a newer version)")
    return sorted(docs, key=lambda d: (d["participant"], list(ARMS).index(d["arm"])))


def measures_of(doc: Mapping[str, Any]) -> TrialMeasures:
    """The TrialMeasures of a record (the summary's top-level keys)."""
    s = doc["summary"]
    values: dict[str, Any] = {}
    for f in dataclasses.fields(TrialMeasures):
        if f.name not in s and int(doc.get("schema", 1)) < 2 and (f.default is not dataclasses.MISSING
                                                                  or f.default_factory is not dataclasses.MISSING):
            continue   # a schema 1 record: the measures of fluency were not measured (None)
        v = s[f.name]
        if f.name == "contact":
            v = ContactMeasures(**v)
        values[f.name] = tuple(v) if isinstance(v, list) else v
    return TrialMeasures(**values)


EVENT_KEYS = ("human_start_s", "human_end_s", "robot_done_s")   # per-WP event times of a summary (s from the start)


def event_diffs(a: Mapping[str, Any], b: Mapping[str, Any], keys: Sequence[str] = EVENT_KEYS) -> dict[str, float]:
    """Largest |a - b| per event kind over the WPs of two session summaries of one trial (live and lockstep: both
    list the WPs in scene order). An event on one side only (None on the other) is infinitely far: inf."""
    if len(a["workpieces"]) != len(b["workpieces"]):
        raise ValueError(f"event_diffs: {len(a['workpieces'])} against {len(b['workpieces'])} WPs")
    out = {}
    for key in keys:
        worst = 0.0
        for x, y in zip(a["workpieces"], b["workpieces"], strict=True):
            if (x[key] is None) != (y[key] is None):
                worst = math.inf
            elif x[key] is not None:
                worst = max(worst, abs(float(x[key]) - float(y[key])))
        out[key] = worst
    return out


@dataclass(frozen=True)
class Comparison:
    arm_1: str
    arm_2: str
    participants: tuple[int, ...]      # pairs used: both trials complete
    excluded: tuple[int, ...]          # participants with an incomplete trial in either arm
    stats: dict[str, MeasureStats]


def compare_arms(trials: Sequence[Mapping[str, Any]], arm_1: str = "alg1", arm_2: str = "alg2") -> Comparison:
    """The paper's statistics over participants who completed both trials (the paper excluded two
    participants with technical issues; here an incomplete trial is the only reason, and it is reported)."""
    by = {(d["participant"], d["arm"]): d for d in trials}
    people = sorted({d["participant"] for d in trials if d["arm"] in (arm_1, arm_2)})
    used, excluded = [], []
    for k in people:
        a, b = by.get((k, arm_1)), by.get((k, arm_2))
        if a is not None and b is not None and a["completed"] and b["completed"]:
            used.append(k)
        else:
            excluded.append(k)
    pairs = [(measures_of(by[(k, arm_1)]), measures_of(by[(k, arm_2)])) for k in used]
    return Comparison(arm_1, arm_2, tuple(used), tuple(excluded), compare_algorithms(pairs) if len(pairs) >= 2 else {})


def participants_arg(text: str) -> list[int]:
    """A command line's participant list, as ``0-14`` or ``0,3,5`` (ranges inclusive): sorted, without repeats."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        try:
            lo, hi = int(a), int(b or a)
        except ValueError:
            raise argparse.ArgumentTypeError(f"participants as 0-14 or 0,3,5, got {text!r}") from None
        out += range(lo, hi + 1)
    return sorted(set(out))
