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


def population_from_config(config: Mapping[str, Any] | None) -> ParticipantPopulation:
    """ParticipantPopulation from the `population` mapping of config/human.yaml (keys as the dataclass fields)."""
    population: ParticipantPopulation = _build(ParticipantPopulation, dict(config or {}), "population")
    return population


def make_participant(scene: ParticipantScene, seed: int, population: ParticipantPopulation | None = None
                     ) -> SimulatedParticipant:
    """Participant number `seed`: its parameters and its behaviour come from two independent child streams."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"participant seed must be a non-negative integer, got {seed!r}")
    params_seq, run_seq = np.random.SeedSequence(int(seed)).spawn(2)
    params = draw_participant_params(np.random.default_rng(params_seq), scene.n_wp, population)
    return SimulatedParticipant(scene, params, np.random.default_rng(run_seq))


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
