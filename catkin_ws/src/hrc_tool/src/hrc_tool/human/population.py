"""Participants from configuration: the scene a participant sees, population YAML, seeded draws."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.errors import InputError
from hrc_common.scene import Scene, TaskTime
from hrc_tool.human.participant import SimulatedParticipant
from hrc_tool.human.participant_params import (
    HardParams,
    ParticipantParams,
    ParticipantPopulation,
    ParticipantScene,
    draw_participant_params,
)
from hrc_tool.human.skeleton import (
    DEFAULT_FRAME_ID,
)


def participant_scene(
    scene: Scene,
    T_base_tracker: ArrayLike,
    frame_id: str = DEFAULT_FRAME_ID,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
) -> ParticipantScene:
    """What the participant knows of a station scene: WP centres, constraints, task times, home, floor."""
    times = tuple(w.human_task_time for w in scene.workpieces)
    return ParticipantScene(
        wp_xyz=scene.wp_positions(),
        constraints=tuple(int(c) for c in scene.constraints()),
        task_times=times,
        home_hand_xyz=scene.human_home_m,
        T_base_tracker=np.asarray(T_base_tracker, dtype=float),
        robot_xyz=np.asarray(robot_xyz, dtype=float),
        floor_z_m=float(scene.table_top_z_m - scene.table_size_m[2]),
        frame_id=frame_id,
        wp_size_m=np.array([w.size_m for w in scene.workpieces], dtype=float),
        wp_yaw_rad=np.array([w.yaw_rad for w in scene.workpieces], dtype=float),
    )


def _build(cls: Any, data: Any, where: str) -> Any:
    """A frozen dataclass from a YAML mapping; unknown keys are errors, missing keys keep the defaults."""
    if not isinstance(data, Mapping):
        raise InputError(f"{where}: expected a mapping, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise InputError(f"{where}: unknown key(s) {unknown}; known are {sorted(fields)}")
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            kwargs[name] = _build(hint, value, f"{where}.{name}")
        elif typing.get_origin(hint) is tuple or (isinstance(hint, types.GenericAlias) and hint.__origin__ is tuple):
            if not isinstance(value, Sequence) or isinstance(value, str):
                raise InputError(f"{where}.{name}: expected a list, got {value!r}")
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: {exc}") from exc


DIFFICULTIES = ("clean", "hard")

# The hard participant (config/human.yaml `hard:` holds the same values, with units; a test keeps them
# equal): population keys laid over `population` when skeleton_playback's ~difficulty is hard. Reach
# timing and shape and the tracker noise are fitted to the Kinect reaches of Intent_Traj_Prediction
# (scripts/realism_check --data, docs/realism.md).
HARD_PRESET: dict[str, Any] = {
    "noise": {                          # white part of the tracker noise: small, no outliers
        "sigma_m": 0.001,
        "outlier_probability": 0.0,
        "outlier_sigma_m": 0.15,
        "dropout_probability": 0.01,
    },
    "base": {
        "reach_duration_s": [0.6, 3.0],  # s, clip
        "reach_base_s": 0.70,            # s, duration = (base + per_m * distance) / speed_factor ...
        "reach_s_per_m": 2.57,           # s/m
        "reach_jitter": 0.2,             # ... times exp(N(0, jitter))
        "hard": {
            "enabled": True,
            "gap_rate_per_s": 0.1,            # 1/s, tracking gaps start at this rate (Poisson), dwells included
            "gap_duration_s": [0.3, 1.0],     # s, no tracked frame for this long
            "burst_rate_per_s": 0.1,          # 1/s, bursts start at this rate
            "burst_hold_s": [0.1, 0.4],       # s, frames held back this long, then delivered in one clump
            "work_travel_m": [0.05, 0.15],    # m, hand travel over the WP while working (end to end)
            "work_points": 4,                 # screw points on a line along the WP's long axis
            "work_move_s": [0.4, 0.8],        # s, one screw-to-screw move (minimum jerk)
            "work_edge_margin_m": 0.02,       # m, the hand stays this far inside the WP footprint
            "reach_bow_ratio": [0.05, 0.25],   # sideways bow at mid-reach / reach length, random side
            "reach_lift_m": [0.01, 0.05],     # m, lift at mid-reach
            "reach_peak_fraction": [0.38, 0.52],  # time of peak speed / duration
            "reach_profile_order": 5.0,       # a + b of the speed profile tau^a (1 - tau)^b (4 = minimum jerk)
            "smooth_noise_sigma_m": 0.002,    # m, correlated tracker noise per joint and axis ...
            "smooth_noise_tau_s": 0.2,        # s, ... and its correlation time
        },
    },
}


def _merged(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def population_from_config(config: Mapping[str, Any] | None, difficulty: str = "clean",
                           hard: Mapping[str, Any] | None = None) -> ParticipantPopulation:
    """ParticipantPopulation from the `population` mapping of config/human.yaml (keys as the dataclass fields).

    difficulty "hard" lays HARD_PRESET and then `hard` (the YAML's `hard:` overrides, same keys) over it.
    """
    if difficulty not in DIFFICULTIES:
        raise InputError(f"difficulty must be one of {DIFFICULTIES}, got {difficulty!r}")
    merged = dict(config or {})
    if difficulty == "hard":
        merged = _merged(_merged(merged, HARD_PRESET), dict(hard or {}))
    population: ParticipantPopulation = _build(ParticipantPopulation, merged, "population")
    return population


def hard_population(population: ParticipantPopulation | None = None) -> ParticipantPopulation:
    """`population` (default: the built-in one) with HARD_PRESET laid over it."""
    pop = population or ParticipantPopulation()
    noise = _build(type(pop.noise), _merged(dataclasses.asdict(pop.noise), HARD_PRESET["noise"]), "hard.noise")
    base_over = {k: v for k, v in HARD_PRESET["base"].items() if k != "hard"}
    hard = _build(HardParams, HARD_PRESET["base"]["hard"], "hard.base.hard")
    base = _build(ParticipantParams, base_over, "hard.base")
    return dataclasses.replace(pop, noise=noise, base=dataclasses.replace(
        pop.base, hard=hard, **{k: getattr(base, k) for k in base_over}))


def make_participant(scene: ParticipantScene, seed: int, population: ParticipantPopulation | None = None
                     ) -> SimulatedParticipant:
    """Participant number `seed`: its parameters, its choices, (hard mode) its extra choices and its tracker's
    per-frame draws come from four independent child streams of the seed."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"participant seed must be a non-negative integer, got {seed!r}")
    params_seq, run_seq, hard_seq, tracker_seq = np.random.SeedSequence(int(seed)).spawn(4)
    params = draw_participant_params(np.random.default_rng(params_seq), scene.n_wp, population)
    return SimulatedParticipant(scene, params, np.random.default_rng(run_seq), np.random.default_rng(hard_seq),
                                np.random.default_rng(tracker_seq))


def describe_participant(params: ParticipantParams) -> dict[str, Any]:
    """The seeded traits that make participants differ, as plain JSON values."""
    return {
        "handedness": params.handedness,
        "speed_factor": round(params.speed_factor, 4),
        "order_preference": list(params.order_preference),
        "task_time_multipliers": [round(m, 4) for m in params.task_time_multipliers],
        "latency_s": round(params.latency_s, 4),
        "height_scale": round(params.body.height_scale, 4),
    }


def scale_task_times(scene: ParticipantScene, factor: float) -> ParticipantScene:
    """The scene with every task time (mean, spread and T_min) multiplied by `factor` (short test sessions)."""
    if not (np.isfinite(factor) and factor > 0):
        raise InputError(f"task time scale must be > 0, got {factor!r}")
    return dataclasses.replace(scene, task_times=tuple(
        TaskTime(t.mean_s * factor, t.sd_s * factor, t.min_s * factor) for t in scene.task_times))
