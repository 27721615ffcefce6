"""Scene description (YAML): table, workpieces with tasks and constraints, camera, robot home.

Every WP array in the system follows the order of `workpieces` in the scene file.
Errors name the offending field, e.g. "workpieces[2].constraint: 'robt' is not one of ...".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hrc_common.errors import HrcError, InputError
from hrc_common.geometry import FloatArray, IntArray, quat_from_rpy
from hrc_common.validation import FREE_CONSTRAINT, HUMAN_CONSTRAINT, ROBOT_CONSTRAINT
from hrc_common.yaml_io import read_yaml

CONSTRAINT_NAMES = {"robot": ROBOT_CONSTRAINT, "human": HUMAN_CONSTRAINT, "free": FREE_CONSTRAINT}
DEFAULT_TABLE_CENTER_XY_M = (0.45, 0.0)
"""Table centre (robot_base x, y, m) when a scene does not give ``table.center_xy_m``: the robot stands
near one edge, the WPs in front of it."""


class SceneError(HrcError, ValueError):
    """Invalid scene file; the message names the field."""


@dataclass(frozen=True)
class TaskTime:
    """Duration of a human task, s: normal(mean_s, sd_s) truncated below at min_s, the WP's T_min for
    Algorithm I (the human cannot finish faster). The one task-time distribution of the project: the
    simulated participant and the scripted human both draw from it."""

    mean_s: float
    sd_s: float
    min_s: float

    def __post_init__(self) -> None:
        values = (self.mean_s, self.sd_s, self.min_s)
        if not all(np.isfinite(v) for v in values) or self.mean_s <= 0 or self.sd_s < 0 or self.min_s < 0:
            raise InputError(f"task time: need mean_s > 0, sd_s >= 0, min_s >= 0, got {values}")

    def draw(self, rng: np.random.Generator, multiplier: float = 1.0) -> float:
        """One task time, s; the multiplier scales mean and spread, the minimum stays (resampled below it)."""
        mean, sd = self.mean_s * multiplier, self.sd_s * multiplier
        for _ in range(64):
            t = float(rng.normal(mean, sd)) if sd > 0 else mean
            if t >= self.min_s:
                return t
        return max(self.min_s, mean)


@dataclass(frozen=True)
class Workpiece:
    name: str
    size_m: FloatArray        # (3,) x, y, z extents
    position_m: FloatArray    # (3,) centre, robot_base
    yaw_rad: float
    tag_id: int
    tag_size_m: float
    human_task: str
    robot_task: str
    constraint: int           # 1 robot, 2 human, 3 free
    human_task_time: TaskTime

    @property
    def quaternion(self) -> FloatArray:
        return quat_from_rpy(0.0, 0.0, self.yaw_rad)

    @property
    def top_m(self) -> FloatArray:
        top: FloatArray = self.position_m + np.array([0.0, 0.0, self.size_m[2] / 2.0])
        return top


@dataclass(frozen=True)
class Camera:
    width: int
    height: int
    vfov_deg: float
    position_m: FloatArray
    target_m: FloatArray
    rate_hz: float


@dataclass(frozen=True)
class Randomisation:
    """Per-trial jitter of the WP layout (scene ``randomise:`` block); applied by hrc_tool.sim.randomise."""

    xy_jitter_m: float = 0.03       # uniform in [-j, j] on x and y of each WP centre
    yaw_jitter_rad: float = 0.0     # uniform in [-j, j] on each WP yaw
    min_gap_m: float = 0.01         # smallest allowed gap between the footprints of two WPs


@dataclass(frozen=True)
class Scene:
    name: str
    workpieces: tuple[Workpiece, ...]
    table_size_m: FloatArray
    table_top_z_m: float
    camera: Camera
    robot_home_joints_rad: FloatArray
    human_home_m: FloatArray
    photo_standoff_m: float
    table_center_xy_m: FloatArray = field(default_factory=lambda: np.array(DEFAULT_TABLE_CENTER_XY_M))
    randomisation: Randomisation = field(default_factory=Randomisation)
    # The photo camera swung towards the robot base by this angle, degrees (0 = straight down): the robot side of
    # the WP then holds the wrist and forearm. Needs home joints on the same wrist branch (goal_poses.swung_home_joints).
    photo_tilt_deg: float = 0.0

    @property
    def n_wp(self) -> int:
        return len(self.workpieces)

    def wp_positions(self) -> FloatArray:
        return np.array([w.position_m for w in self.workpieces])

    def wp_quaternions(self) -> FloatArray:
        return np.array([w.quaternion for w in self.workpieces])

    def constraints(self) -> IntArray:
        return np.array([w.constraint for w in self.workpieces], dtype=np.int32)

    def min_task_times(self) -> FloatArray:
        return np.array([w.human_task_time.min_s for w in self.workpieces])


def _get(d: dict[str, Any], key: str, where: str) -> Any:
    if not isinstance(d, dict) or key not in d:
        raise SceneError(f"{where}.{key}: missing")
    return d[key]


def _vec(d: dict[str, Any], key: str, where: str, n: int = 3) -> FloatArray:
    value = _get(d, key, where)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SceneError(f"{where}.{key}: expected {n} numbers, got {value!r}") from exc
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise SceneError(f"{where}.{key}: expected {n} finite numbers, got {value!r}")
    return arr


def _num(d: dict[str, Any], key: str, where: str, positive: bool = True, default: float | None = None) -> float:
    if default is not None and key not in d:
        return default
    value = _get(d, key, where)
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise SceneError(f"{where}.{key}: expected a number, got {value!r}")
    if positive and value <= 0:
        raise SceneError(f"{where}.{key}: must be > 0, got {value}")
    return float(value)


def _workpiece(d: dict[str, Any], where: str) -> Workpiece:
    constraint = _get(d, "constraint", where)
    if constraint not in CONSTRAINT_NAMES:
        raise SceneError(f"{where}.constraint: {constraint!r} is not one of {sorted(CONSTRAINT_NAMES)}")
    times = _get(d, "human_task_time_s", where)
    tw = f"{where}.human_task_time_s"
    task_time = TaskTime(_num(times, "mean", tw), _num(times, "std", tw, positive=False), _num(times, "min", tw))
    if task_time.min_s > task_time.mean_s:
        raise SceneError(f"{tw}.min: {task_time.min_s} exceeds the mean {task_time.mean_s}")
    size = _vec(d, "size_m", where)
    if np.any(size <= 0):
        raise SceneError(f"{where}.size_m: sizes must be > 0")
    tag = _get(d, "tag", where)
    tag_id = _get(tag, "id", f"{where}.tag")
    if isinstance(tag_id, bool) or not isinstance(tag_id, int) or tag_id < 0:
        raise SceneError(f"{where}.tag.id: expected a non-negative integer, got {tag_id!r}")
    return Workpiece(
        name=str(_get(d, "name", where)),
        size_m=size,
        position_m=_vec(d, "position_m", where),
        yaw_rad=float(np.deg2rad(_num(d, "yaw_deg", where, positive=False, default=0.0))),
        tag_id=tag_id,
        tag_size_m=_num(tag, "size_m", f"{where}.tag"),
        human_task=str(_get(d, "human_task", where)),
        robot_task=str(_get(d, "robot_task", where)),
        constraint=CONSTRAINT_NAMES[constraint],
        human_task_time=task_time,
    )


def parse_scene(data: Any, source: str = "scene") -> Scene:
    if not isinstance(data, dict):
        raise SceneError(f"{source}: expected a mapping at the top level")
    wps = _get(data, "workpieces", source)
    if not isinstance(wps, list) or not wps:
        raise SceneError(f"{source}.workpieces: expected a non-empty list")
    workpieces = tuple(_workpiece(w, f"{source}.workpieces[{i}]") for i, w in enumerate(wps))
    names = [w.name for w in workpieces]
    if len(set(names)) != len(names):
        raise SceneError(f"{source}.workpieces: duplicate names {names}")
    tags = [w.tag_id for w in workpieces]
    if len(set(tags)) != len(tags):
        raise SceneError(f"{source}.workpieces: duplicate tag ids {tags}")
    table = _get(data, "table", source)
    cam = _get(data, "camera", source)
    cw = f"{source}.camera"
    camera = Camera(
        width=int(_num(cam, "width", cw)),
        height=int(_num(cam, "height", cw)),
        vfov_deg=_num(cam, "vfov_deg", cw),
        position_m=_vec(cam, "position_m", cw),
        target_m=_vec(cam, "target_m", cw),
        rate_hz=_num(cam, "rate_hz", cw, default=5.0),
    )
    robot = _get(data, "robot", source)
    human = _get(data, "human", source)
    tw = f"{source}.table"
    center = _vec(table, "center_xy_m", tw, n=2) if isinstance(table, dict) and "center_xy_m" in table else np.array(DEFAULT_TABLE_CENTER_XY_M)
    return Scene(
        name=str(_get(data, "name", source)),
        workpieces=workpieces,
        table_size_m=_vec(table, "size_m", f"{source}.table"),
        table_top_z_m=_num(table, "top_z_m", f"{source}.table", positive=False),
        camera=camera,
        robot_home_joints_rad=np.deg2rad(_vec(robot, "home_joints_deg", f"{source}.robot", n=6)),
        human_home_m=_vec(human, "home_hand_m", f"{source}.human"),
        photo_standoff_m=_num(robot, "photo_standoff_m", f"{source}.robot", default=0.15),
        table_center_xy_m=center,
        randomisation=_randomisation(data.get("randomise", {}), f"{source}.randomise"),
        photo_tilt_deg=_photo_tilt(robot, f"{source}.robot"),
    )


def _photo_tilt(robot: Any, where: str) -> float:
    tilt = _num(robot, "photo_tilt_deg", where, positive=False, default=0.0)
    if not 0.0 <= tilt < 90.0:
        raise SceneError(f"{where}.photo_tilt_deg: must be in [0, 90) degrees, got {tilt!r}")
    return tilt


def _randomisation(d: Any, where: str) -> Randomisation:
    if not isinstance(d, dict):
        raise SceneError(f"{where}: expected a mapping, got {d!r}")
    unknown = sorted(set(d) - {"xy_jitter_m", "yaw_jitter_deg", "min_gap_m"})
    if unknown:
        raise SceneError(f"{where}.{unknown[0]}: unknown key (expected xy_jitter_m, yaw_jitter_deg, min_gap_m)")
    base = Randomisation()
    values = {
        "xy_jitter_m": _num(d, "xy_jitter_m", where, positive=False, default=base.xy_jitter_m),
        "yaw_jitter_deg": _num(d, "yaw_jitter_deg", where, positive=False, default=0.0),
        "min_gap_m": _num(d, "min_gap_m", where, positive=False, default=base.min_gap_m),
    }
    for key, value in values.items():
        if value < 0:
            raise SceneError(f"{where}.{key}: must be >= 0, got {value}")
    return Randomisation(values["xy_jitter_m"], float(np.deg2rad(values["yaw_jitter_deg"])), values["min_gap_m"])


def load_scene(path: str | Path) -> Scene:
    path = Path(path)
    return parse_scene(read_yaml(path, SceneError), source=path.name)
