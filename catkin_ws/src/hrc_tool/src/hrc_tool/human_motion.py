"""Human motion tracking stand-in (SPEC 1, "skeleton playback node"): the ROS-free core of skeleton_playback.

Two sources produce the same output, one `HumanFrame` per tracker frame:

* `PlaybackSource` plays a recorded `SkeletonSession` at its recorded timing, shifted to a start time;
* `ParticipantSource` steps a `SimulatedParticipant` at frame times start + k / rate_hz (computed,
  never accumulated, so a long session does not drift and the same seed gives the same frames).

Both are driven by `step(now, ...)` with the caller's clock (sim or wall time), return every frame that
became due since the previous call, and expose `next_due_s` so a node can sleep until the next frame.
Each frame is turned into robot_base with the calibrated tracker extrinsics `T_base_tracker` and the hand
closest to the robot is picked (the paper's choice). A frame in which no hand is usable (tracking lost,
NaN) has `hand = None`: the node publishes no hand pose for it, so downstream staleness checks act.

`LockstepRobot` is a simple robot stand-in for lockstep runs without ROS (recording sessions, realism
checks, tests): it photographs the WPs one after the other, honouring the constraints.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_tool import validation
from hrc_tool.errors import InputError
from hrc_tool.geometry import FloatArray, matrix_to_quat
from hrc_tool.participant import (
    TASK_COMPLETED,
    ParticipantEvent,
    ParticipantParams,
    ParticipantPopulation,
    ParticipantScene,
    ParticipantStep,
    SimulatedParticipant,
    TaskTime,
    draw_participant_params,
    run_until_done,
)
from hrc_tool.scene import Scene
from hrc_tool.skeleton import (
    DEFAULT_FRAME_ID,
    INFERRED,
    JOINT_INDEX,
    TRACKER_RATE_HZ,
    HandChoice,
    PlaybackSchedule,
    SkeletonFrame,
    SkeletonSession,
    check_transform,
    frame_problems,
    select_closest_hand,
    transform_points,
)

IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])

# Bones drawn in RViz and by the sim renderer (pairs of JOINT_NAMES).
BONES: tuple[tuple[str, str], ...] = (
    ("head", "neck"), ("neck", "torso"),
    ("neck", "left_shoulder"), ("left_shoulder", "left_elbow"), ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"), ("right_shoulder", "right_elbow"), ("right_elbow", "right_hand"),
    ("torso", "left_hip"), ("left_hip", "left_knee"), ("left_knee", "left_foot"),
    ("torso", "right_hip"), ("right_hip", "right_knee"), ("right_knee", "right_foot"),
)


@dataclass(frozen=True, eq=False)
class HumanFrame:
    """One tracker frame and what the node publishes for it. Positions m, robot_base unless named otherwise.

    frame: as the tracker delivered it (tracker frame), stamped with its delivery time `frame.time_s`.
    joints_base (15, 3): the frame in robot_base, NaN where a joint is not usable.
    hand: the usable hand closest to the robot, None when neither hand is usable (publish no hand pose).
    hand_quat (4,): hand orientation, x axis along the forearm (elbow -> hand), z as close to up as
        possible; identity when the elbow is not usable.
    problems: why joints are missing (empty = complete frame), for a rate-limited warning.
    true_joints_base (15, 3): noise-free skeleton at frame time (participant only; None in playback).
    events: participant events of this frame (empty in playback).
    """

    frame: SkeletonFrame
    joints_base: FloatArray
    hand: HandChoice | None
    hand_quat: FloatArray
    problems: tuple[str, ...]
    true_joints_base: FloatArray | None = None
    events: tuple[ParticipantEvent, ...] = ()
    state: str = ""

    @property
    def time_s(self) -> float:
        return self.frame.time_s


def forearm_quaternion(elbow_xyz: FloatArray, hand_xyz: FloatArray) -> FloatArray:
    """Unit quaternion (x, y, z, w) of a frame with x along elbow -> hand and z nearest to +z of robot_base."""
    x = np.asarray(hand_xyz, dtype=float) - np.asarray(elbow_xyz, dtype=float)
    if not np.all(np.isfinite(x)) or np.linalg.norm(x) < 1e-6:
        return IDENTITY_QUAT.copy()
    x /= np.linalg.norm(x)
    up = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    return matrix_to_quat(np.column_stack([x, y, z]))


def process_frame(
    frame: SkeletonFrame,
    T_base_tracker: FloatArray,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
    min_state: int = INFERRED,
) -> tuple[FloatArray, HandChoice | None, FloatArray, tuple[str, ...]]:
    """(joints_base, closest hand or None, hand quaternion, problems) of one tracker frame."""
    usable = frame.usable(min_state)
    joints_base = transform_points(T_base_tracker, frame.positions_m)
    joints_base[~usable] = np.nan
    hand = select_closest_hand(frame, T_base_tracker, robot_xyz, min_state)
    quat = IDENTITY_QUAT.copy()
    if hand is not None:
        elbow = joints_base[JOINT_INDEX[f"{hand.side}_elbow"]]
        quat = forearm_quaternion(elbow, hand.xyz_base)
    return joints_base, hand, quat, frame_problems(frame, min_state)


class PlaybackSource:
    """Plays a recorded session: frame i is delivered at start_time_s + (t_i - t_0), re-stamped with that time."""

    def __init__(
        self,
        session: SkeletonSession,
        T_base_tracker: ArrayLike,
        start_time_s: float,
        robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
        min_state: int = INFERRED,
    ):
        self.session = session
        self.T_base_tracker = check_transform("T_base_tracker", T_base_tracker)
        self.robot_xyz = validation.position("robot position", robot_xyz)
        self.min_state = int(min_state)
        self.schedule = PlaybackSchedule(session, start_time_s)

    @property
    def next_due_s(self) -> float | None:
        return self.schedule.next_due_s

    @property
    def finished(self) -> bool:
        return self.schedule.finished

    def step(self, now: float) -> list[HumanFrame]:
        out = []
        for frame in self.schedule.due_frames(now):
            joints, hand, quat, problems = process_frame(frame, self.T_base_tracker, self.robot_xyz, self.min_state)
            out.append(HumanFrame(frame, joints, hand, quat, problems))
        return out


class ParticipantSource:
    """Steps a simulated participant at start_time_s + k / rate_hz; goal_done and the EE feed the first due frame."""

    def __init__(
        self,
        participant: SimulatedParticipant,
        start_time_s: float,
        rate_hz: float = TRACKER_RATE_HZ,
        min_state: int = INFERRED,
    ):
        if not (np.isfinite(start_time_s) and np.isfinite(rate_hz) and rate_hz > 0):
            raise InputError(f"participant source: bad start time {start_time_s!r} or rate {rate_hz!r}")
        self.participant = participant
        self.start_time_s = float(start_time_s)
        self.rate_hz = float(rate_hz)
        self.min_state = int(min_state)
        self._k = 0
        self._pending: list[int] = []  # goal_done reports not yet given to a frame

    @property
    def next_due_s(self) -> float:
        return self.start_time_s + self._k / self.rate_hz

    @property
    def finished(self) -> bool:
        return self.participant.finished

    def step(
        self, now: float, goal_done: Iterable[int] = (), robot_ee_xyz: ArrayLike | None = None
    ) -> list[HumanFrame]:
        """Every frame due by `now` (usually one; several after a stall). Time going backwards yields nothing."""
        if not np.isfinite(now):
            raise InputError("participant source: time is not finite")
        self._pending.extend(goal_done)
        scene = self.participant.scene
        out = []
        while self.next_due_s <= now + 1e-9:
            step = self.participant.step(self.next_due_s, self._pending, robot_ee_xyz)
            self._pending = []
            self._k += 1
            joints, hand, quat, problems = process_frame(step.frame, scene.T_base_tracker, scene.robot_xyz,
                                                         self.min_state)
            out.append(HumanFrame(step.frame, joints, hand, quat, problems, step.true_joints_xyz, step.events,
                                  step.state))
        return out

    def session(self, metadata: Mapping[str, Any] | None = None) -> SkeletonSession:
        return self.participant.session(metadata)


# --- building participants from a scene and a config ---------------------------------------------


def participant_scene(
    scene: Scene,
    T_base_tracker: ArrayLike,
    frame_id: str = DEFAULT_FRAME_ID,
    robot_xyz: ArrayLike = (0.0, 0.0, 0.0),
) -> ParticipantScene:
    """What the participant knows of a station scene: WP centres, constraints, task times, home, floor."""
    times = tuple(TaskTime(w.human_task_time.mean_s, w.human_task_time.std_s, w.human_task_time.min_s)
                  for w in scene.workpieces)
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


def _build(cls: type, data: Any, where: str) -> Any:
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
    return _build(ParticipantPopulation, dict(config or {}), "population")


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


# --- lockstep robot stand-in ---------------------------------------------------------------------


@dataclass
class LockstepRobot:
    """Photographs every WP once, in `order`, at `speed_mps` along straight lines, holding `photo_s` above each.

    Honours the TPCs like Algorithm 2: it waits before a robot-constraint WP until the human's task on
    it is complete, and does not go to the WP the human is reaching for or working on. Call it as the
    `robot` of `run_until_done`: robot(now, previous_step) -> (goal_done WPs, EE position).
    """

    wp_xyz: FloatArray
    constraints: Sequence[int]
    order: Sequence[int] = ()
    home_xyz: FloatArray = dataclasses.field(default_factory=lambda: np.array([0.30, 0.0, 0.35]))
    standoff_m: float = 0.19     # EE height above the WP centre while taking the photo
    speed_mps: float = 0.15
    photo_s: float = 1.0

    def __post_init__(self) -> None:
        self.wp_xyz = np.asarray(self.wp_xyz, dtype=float)
        self.order = list(self.order) or list(range(len(self.wp_xyz)))
        self.ee = np.asarray(self.home_xyz, dtype=float).copy()
        self.human_done: set[int] = set()
        self.done: list[tuple[int, float]] = []
        self._target: int | None = None
        self._hold_until: float | None = None
        self._last: float | None = None

    def __call__(self, now: float, previous: ParticipantStep | None) -> tuple[list[int], FloatArray]:
        dt = 0.0 if self._last is None else now - self._last
        self._last = now
        human_wp = -1
        if previous is not None:
            self.human_done.update(e.wp for e in previous.events if e.kind == TASK_COMPLETED)
            human_wp = previous.target_wp
        reported: list[int] = []
        if self._target is None:
            self._target = self._next(human_wp)
        if self._target is None:
            self._move(self.home_xyz, dt)
            return reported, self.ee.copy()
        goal = self.wp_xyz[self._target] + [0.0, 0.0, self.standoff_m]
        if self._hold_until is None:
            if self._target == human_wp:  # the human went there first: give way
                self._target = None
                return reported, self.ee.copy()
            if self._move(goal, dt):
                self._hold_until = now + self.photo_s
        elif now >= self._hold_until:
            reported.append(self._target)
            self.done.append((self._target, now))
            self._target, self._hold_until = None, None
        return reported, self.ee.copy()

    def _next(self, human_wp: int) -> int | None:
        done = {wp for wp, _ in self.done}
        for wp in self.order:
            if wp in done or wp == human_wp:
                continue
            if self.constraints[wp] == validation.ROBOT_CONSTRAINT and wp not in self.human_done:
                continue
            return wp
        return None

    def _move(self, goal: FloatArray, dt: float) -> bool:
        delta = goal - self.ee
        dist = float(np.linalg.norm(delta))
        step = self.speed_mps * dt
        if dist <= step:
            self.ee = np.asarray(goal, dtype=float).copy()
            return True
        self.ee = self.ee + delta * (step / dist)
        return False

    @property
    def finished(self) -> bool:
        return len(self.done) == len(self.wp_xyz)


def scale_task_times(scene: ParticipantScene, factor: float) -> ParticipantScene:
    """The scene with every task time (mean, spread and T_min) multiplied by `factor` (short test sessions)."""
    if not (np.isfinite(factor) and factor > 0):
        raise InputError(f"task time scale must be > 0, got {factor!r}")
    return dataclasses.replace(scene, task_times=tuple(
        TaskTime(t.mean_s * factor, t.sd_s * factor, t.min_s * factor) for t in scene.task_times))


def record_lockstep(
    scene: ParticipantScene, seed: int, max_duration_s: float = 600.0, population: ParticipantPopulation | None = None
) -> tuple[SimulatedParticipant, LockstepRobot, list[ParticipantStep]]:
    """Participant `seed` with a LockstepRobot from t = 0 at 30 Hz until the participant is done (or the limit)."""
    participant = make_participant(scene, seed, population)
    robot = LockstepRobot(scene.wp_xyz, scene.constraints)
    steps = run_until_done(participant, max_duration_s=max_duration_s, rate_hz=TRACKER_RATE_HZ, robot=robot)
    return participant, robot, steps
