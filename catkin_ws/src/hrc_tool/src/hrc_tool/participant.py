"""Simulated participant: a reactive human model that does the human tasks of a station (SPEC 4).

One `SimulatedParticipant.step(now, goal_done, robot_ee_xyz)` per tracker frame (30 Hz). The core
never reads a clock and draws all randomness from the caller's numpy Generator, so the same seed
and the same inputs give the same session, in a live node, a lockstep loop or a replay.

State machine (`state` in each step's output)::

    idle ──choose WP──▶ reaching ──arrive, WP free──▶ working ──task time over──▶ idle
     ▲  │                  │  arrive, robot on WP                 (task_completed)
     │  │ nothing free      ▼
     │  └──▶ returning (hand home, then idle: waiting) ◀──┘
     └─ all tasks done ──▶ returning (final) ──▶ done

* idle: after `start_delay_s`, the participant picks the next WP among those whose human task is
  not done and that are *free*: not a human-constraint WP (code 2) whose robot task has not been
  reported by `goal_done`, and not a WP the robot end effector is at (inside a vertical cylinder
  of `robot_near_radius_m` x `robot_near_height_m` above the WP centre). The pick follows the
  participant's order preference, with probability `order_noise` a random free WP instead. If no
  WP is free the hand goes home and waits there; the choice is re-made every step.
* reaching: a minimum-jerk path (hrc_tool.motion.min_jerk) from the current hand position to a
  work point `hover_m` above the WP centre (plus a small random offset). Its duration grows with
  distance and is scaled by the participant's speed factor, clipped to `reach_duration_s`.
* On arrival the WP is checked again: if the robot is now on it the participant withdraws home
  (event `reach_abandoned`); otherwise `task_started` and the hand dwells for a task time drawn
  from the WP's `TaskTime` times the participant's multiplier, then `task_completed`.
* When every human task is done the hand returns home: `finished`, state done.

Each step outputs the tracker's view (a 15-landmark `SkeletonFrame` in the tracker frame, as old
as the tracker latency, with Kinect-like noise, per-joint and whole-body dropouts), the true hand
and skeleton in robot_base at `now`, the state and the events of this step. `session()` returns
every emitted frame as a `SkeletonSession`, which plays back to the same frames.

Body model: the participant stands opposite the robot, `stand_back_m` behind its home hand,
facing the robot base; the working hand is the dominant one. When the hand is out of the arm's
reach the upper body leans (rotates about the hip centre) toward it; elbows come from two-bone
inverse kinematics with the elbow down and outward, so shoulder-elbow and elbow-hand keep their
lengths. The other hand rests on the table beside the body and follows half of the lean.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hrc_tool import validation
from hrc_tool.errors import InputError
from hrc_tool.geometry import FloatArray
from hrc_tool.motion import TrackerNoise, min_jerk
from hrc_tool.scenario import work_point
from hrc_tool.skeleton import (
    DEFAULT_FRAME_ID,
    JOINT_INDEX,
    N_JOINTS,
    NOT_TRACKED,
    TRACKED,
    SkeletonFrame,
    SkeletonSession,
    check_transform,
    invert_transform,
    transform_points,
)

IDLE = "idle"
REACHING = "reaching"
WORKING = "working"
RETURNING = "returning"
DONE = "done"

REACH_STARTED = "reach_started"
REACH_ABANDONED = "reach_abandoned"
TASK_STARTED = "task_started"
TASK_COMPLETED = "task_completed"
WAIT_STARTED = "wait_started"
FINISHED = "finished"

HOME = -1  # target index of the home position


@dataclass(frozen=True)
class TaskTime:
    """Duration of a human task, s: normal(mean_s, sd_s) truncated below at min_s (T_min of the WP)."""

    mean_s: float
    sd_s: float
    min_s: float

    def __post_init__(self) -> None:
        values = (self.mean_s, self.sd_s, self.min_s)
        if not all(np.isfinite(v) for v in values) or self.mean_s <= 0 or self.sd_s < 0 or self.min_s < 0:
            raise InputError(f"task time: need mean_s > 0, sd_s >= 0, min_s >= 0, got {values}")

    def draw(self, rng: np.random.Generator, multiplier: float = 1.0) -> float:
        """One task time, s; the multiplier scales mean and spread, the minimum stays."""
        mean, sd = self.mean_s * multiplier, self.sd_s * multiplier
        for _ in range(64):
            t = float(rng.normal(mean, sd)) if sd > 0 else mean
            if t >= self.min_s:
                return t
        return max(self.min_s, mean)


def min_task_times(task_times: Sequence[TaskTime]) -> FloatArray:
    """T_min per WP, s (what /human/min_task_time publishes)."""
    return np.array([t.min_s for t in task_times], dtype=float)


@dataclass(frozen=True, eq=False)
class ParticipantScene:
    """What the participant knows of the station. Positions in robot_base, m.

    wp_xyz (N, 3) WP centres; constraints (N,) TPC codes (1 robot, 2 human, 3 free); task_times
    one per WP; home_hand_xyz (3,) rest position of the working hand; T_base_tracker (4, 4) maps
    tracker-frame points into robot_base; robot_xyz (3,) the point the body faces and the closest
    hand is measured from; floor_z_m the floor height in robot_base.
    """

    wp_xyz: FloatArray
    constraints: tuple[int, ...]
    task_times: tuple[TaskTime, ...]
    home_hand_xyz: FloatArray
    T_base_tracker: FloatArray
    robot_xyz: FloatArray = field(default_factory=lambda: np.zeros(3))
    floor_z_m: float = -0.9
    frame_id: str = DEFAULT_FRAME_ID

    def __post_init__(self) -> None:
        wp = validation.finite_array("workpiece positions", self.wp_xyz)
        if wp.ndim != 2 or wp.shape[1] != 3 or wp.shape[0] == 0:
            raise InputError(f"workpiece positions: expected shape (N>0, 3), got {wp.shape}")
        codes = validation.constraints(self.constraints, wp.shape[0])
        if len(self.task_times) != wp.shape[0] or not all(isinstance(t, TaskTime) for t in self.task_times):
            raise InputError(f"task_times: need one TaskTime per WP ({wp.shape[0]}), got {len(self.task_times)}")
        if not np.isfinite(self.floor_z_m):
            raise InputError("floor_z_m is not finite")
        object.__setattr__(self, "wp_xyz", wp.copy())
        object.__setattr__(self, "constraints", tuple(int(c) for c in codes))
        object.__setattr__(self, "task_times", tuple(self.task_times))
        object.__setattr__(self, "home_hand_xyz", validation.position("home hand position", self.home_hand_xyz).copy())
        object.__setattr__(self, "T_base_tracker", check_transform("T_base_tracker", self.T_base_tracker).copy())
        object.__setattr__(self, "robot_xyz", validation.position("robot position", self.robot_xyz).copy())

    @property
    def n_wp(self) -> int:
        return int(self.wp_xyz.shape[0])


@dataclass(frozen=True)
class BodyParams:
    """Body dimensions of a 1.75 m adult, scaled by height_scale. Lengths m, heights above the floor m."""

    height_scale: float = 1.0
    upper_arm_m: float = 0.29          # shoulder to elbow
    forearm_m: float = 0.33            # elbow to hand (palm centre, the tracker's hand joint)
    shoulder_half_width_m: float = 0.19
    hip_half_width_m: float = 0.10
    head_height_m: float = 1.62
    neck_height_m: float = 1.45
    shoulder_height_m: float = 1.42
    torso_height_m: float = 1.18
    hip_height_m: float = 0.93
    knee_height_m: float = 0.50
    foot_height_m: float = 0.07
    stand_back_m: float = 0.20         # body centre behind the home hand (away from the robot)
    max_lean_rad: float = 1.0          # most the upper body leans toward an out-of-reach hand
    reach_margin: float = 0.98         # lean until hand distance <= margin x arm length

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"body.{f.name} must be a positive number, got {value}")
        if self.reach_margin > 1:
            raise ValueError("body.reach_margin must be <= 1")


@dataclass(frozen=True)
class ParticipantParams:
    """One participant's behaviour. Times s, lengths m, probabilities in [0, 1].

    task_time_multipliers: one per WP (empty = all 1). order_preference: WP indices, most preferred
    first (empty = scene order).
    """

    reach_duration_s: tuple[float, float] = (0.5, 1.5)
    reach_base_s: float = 0.45         # reach duration = (base + per_m x distance) / speed_factor
    reach_s_per_m: float = 0.9
    reach_jitter: float = 0.1          # sd of the log-normal factor on each reach duration
    speed_factor: float = 1.0
    handedness: str = "right"
    task_time_multipliers: tuple[float, ...] = ()
    order_preference: tuple[int, ...] = ()
    order_noise: float = 0.1
    noise: TrackerNoise = field(default_factory=TrackerNoise)
    frame_dropout_probability: float = 0.01
    latency_s: float = 0.06
    hover_m: float = 0.085             # working hand height above the WP centre
    work_jitter_m: float = 0.02        # horizontal spread of the work point
    start_delay_s: float = 1.0         # idle at home after the first step
    robot_near_radius_m: float = 0.10  # robot EE this close (horizontally) to a WP centre ...
    robot_near_height_m: float = 0.45  # ... and at most this high above it = robot on the WP
    body: BodyParams = field(default_factory=BodyParams)

    def __post_init__(self) -> None:
        lo, hi = self.reach_duration_s
        if not (0 < lo <= hi and np.isfinite(hi)):
            raise ValueError(f"reach_duration_s must be 0 < lo <= hi, got {self.reach_duration_s}")
        if self.handedness not in ("left", "right"):
            raise ValueError(f"handedness must be 'left' or 'right', got {self.handedness!r}")
        for name in ("reach_base_s", "reach_s_per_m", "reach_jitter", "latency_s", "hover_m", "work_jitter_m",
                     "start_delay_s", "robot_near_radius_m", "robot_near_height_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0, got {value}")
        if not (np.isfinite(self.speed_factor) and self.speed_factor > 0):
            raise ValueError(f"speed_factor must be > 0, got {self.speed_factor}")
        for name in ("order_noise", "frame_dropout_probability"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if any(not (np.isfinite(m) and m > 0) for m in self.task_time_multipliers):
            raise ValueError(f"task_time_multipliers must be > 0, got {self.task_time_multipliers}")


@dataclass(frozen=True)
class ParticipantPopulation:
    """Spread of participants that `draw_participant_params` samples from."""

    speed_factor_range: tuple[float, float] = (0.8, 1.25)
    left_handed_probability: float = 0.1
    task_time_log_sd: float = 0.12       # per-WP task-time multiplier = exp(N(0, sd))
    sequential_order_probability: float = 0.6  # prefers scene order or its reverse, else a random order
    order_noise: float = 0.1
    height_scale_sd: float = 0.04
    latency_range_s: tuple[float, float] = (0.05, 0.07)
    noise: TrackerNoise = field(default_factory=TrackerNoise)
    base: ParticipantParams = field(default_factory=ParticipantParams)


def draw_participant_params(
    rng: np.random.Generator | int, n_wp: int, population: ParticipantPopulation | None = None
) -> ParticipantParams:
    """Parameters of one participant, drawn from a seed or a Generator (drawn in a fixed order)."""
    gen = np.random.default_rng(rng) if isinstance(rng, (int, np.integer)) else rng
    pop = population or ParticipantPopulation()
    speed = float(gen.uniform(*pop.speed_factor_range))
    handedness = "left" if gen.random() < pop.left_handed_probability else "right"
    multipliers = tuple(float(m) for m in np.exp(gen.normal(0.0, pop.task_time_log_sd, n_wp)))
    order_kind = gen.random()
    permutation = [int(i) for i in gen.permutation(n_wp)]
    if order_kind < pop.sequential_order_probability / 2:
        order = tuple(range(n_wp))
    elif order_kind < pop.sequential_order_probability:
        order = tuple(reversed(range(n_wp)))
    else:
        order = tuple(permutation)
    height = float(np.clip(gen.normal(1.0, pop.height_scale_sd), 0.85, 1.15))
    latency = float(gen.uniform(*pop.latency_range_s))
    return dataclasses.replace(
        pop.base,
        speed_factor=speed,
        handedness=handedness,
        task_time_multipliers=multipliers,
        order_preference=order,
        order_noise=pop.order_noise,
        noise=pop.noise,
        latency_s=latency,
        body=dataclasses.replace(pop.base.body, height_scale=height),
    )


@dataclass(frozen=True)
class ParticipantEvent:
    kind: str      # REACH_STARTED, REACH_ABANDONED, TASK_STARTED, TASK_COMPLETED, WAIT_STARTED, FINISHED
    wp: int        # WP index, HOME (-1) for events not about a WP
    time_s: float


@dataclass(frozen=True)
class TaskRecord:
    wp: int
    start_s: float
    end_s: float


@dataclass(frozen=True, eq=False)
class ParticipantStep:
    """Output of one step. true_* are noise-free, at `time_s`, in robot_base; `frame` is what the tracker delivers."""

    time_s: float
    frame: SkeletonFrame
    true_hand_xyz: FloatArray     # (3,) working hand, robot_base, m
    true_joints_xyz: FloatArray   # (15, 3) robot_base, m
    hand_side: str                # "left" or "right"
    state: str                    # IDLE, REACHING, WORKING, RETURNING, DONE
    target_wp: int                # WP the hand is reaching for / working on, HOME otherwise
    events: tuple[ParticipantEvent, ...]

    @property
    def finished(self) -> bool:
        return self.state == DONE


@dataclass(frozen=True)
class _Reach:
    target: int
    start_s: float
    duration_s: float
    from_xyz: FloatArray
    to_xyz: FloatArray
    final: bool = False  # the last return home


_NEUTRAL = {  # joint: (forward, lateral (+ = body's right), height above floor), for height_scale 1
    "head": (0.0, 0.0, "head_height_m"),
    "neck": (0.0, 0.0, "neck_height_m"),
    "torso": (0.0, 0.0, "torso_height_m"),
    "left_shoulder": (0.0, -1.0, "shoulder_height_m"),
    "right_shoulder": (0.0, 1.0, "shoulder_height_m"),
    "left_hip": (0.0, -1.0, "hip_height_m"),
    "right_hip": (0.0, 1.0, "hip_height_m"),
    "left_knee": (0.02, -1.0, "knee_height_m"),
    "right_knee": (0.02, 1.0, "knee_height_m"),
    "left_foot": (0.05, -1.1, "foot_height_m"),
    "right_foot": (0.05, 1.1, "foot_height_m"),
}
_UPPER_BODY = ("head", "neck", "torso", "left_shoulder", "right_shoulder")


def _rotate(v: FloatArray, axis: FloatArray, angle: FloatArray) -> FloatArray:
    """Rodrigues rotation of vectors v (..., 3) about a unit axis (3,) by angle(s) (...,) or scalar."""
    c = np.cos(angle)[..., None]
    s = np.sin(angle)[..., None]
    return v * c + np.cross(axis, v) * s + axis * (v @ axis)[..., None] * (1.0 - c)


def elbow_position(
    shoulder: FloatArray, hand: FloatArray, upper_m: float, fore_m: float, pole: FloatArray
) -> FloatArray:
    """Two-bone IK: elbow with |elbow - shoulder| = upper_m and, when reachable, |hand - elbow| = fore_m.

    The elbow bends toward `pole`; an unreachable hand gets a straight arm pointing at it.
    """
    to_hand = hand - shoulder
    dist = float(np.linalg.norm(to_hand))
    if dist < 1e-9:
        return shoulder + upper_m * pole / np.linalg.norm(pole)
    u = to_hand / dist
    d = float(np.clip(dist, abs(upper_m - fore_m) + 1e-9, upper_m + fore_m))
    along = (upper_m**2 - fore_m**2 + d**2) / (2.0 * d)
    radius = float(np.sqrt(max(upper_m**2 - along**2, 0.0)))
    p = pole - (pole @ u) * u
    if np.linalg.norm(p) < 1e-9:
        p = np.cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.99 else np.cross(u, [1.0, 0.0, 0.0])
    return shoulder + along * u + radius * p / np.linalg.norm(p)


class _Body:
    """Noise-free 15-landmark skeleton in robot_base for a given working-hand position."""

    def __init__(self, scene: ParticipantScene, params: ParticipantParams):
        b = params.body
        self.b = b
        home = scene.home_hand_xyz
        away = home[:2] - scene.robot_xyz[:2]
        if np.linalg.norm(away) < 1e-6:
            raise InputError("participant: home hand position is above the robot base; cannot place the body")
        away = away / np.linalg.norm(away)
        self.forward = np.array([-away[0], -away[1], 0.0])
        self.right = np.cross(self.forward, [0.0, 0.0, 1.0])
        centre = np.array([*(home[:2] + b.stand_back_m * away), scene.floor_z_m])
        s = b.height_scale
        self.neutral = {}
        for name, (fwd, lat, height_field) in _NEUTRAL.items():
            half = b.shoulder_half_width_m if "shoulder" in name else b.hip_half_width_m
            z = s * getattr(b, height_field)
            self.neutral[name] = centre + s * fwd * self.forward + s * lat * half * self.right + np.array([0, 0, z])
        self.hip_centre = 0.5 * (self.neutral["left_hip"] + self.neutral["right_hip"])
        self.upper_m = s * b.upper_arm_m
        self.fore_m = s * b.forearm_m
        self.reach_m = b.reach_margin * (self.upper_m + self.fore_m)
        self.side = params.handedness
        self.other = "left" if self.side == "right" else "right"
        other_sign = 1.0 if self.other == "right" else -1.0
        other_shoulder = self.neutral[f"{self.other}_shoulder"]
        self.other_rest = np.array([*(other_shoulder[:2] + 0.1 * self.forward[:2] + 0.05 * other_sign * self.right[:2]),
                                    home[2] - 0.03])
        self.lean_grid = np.linspace(0.0, b.max_lean_rad, 121)
        self._cache_key: bytes | None = None
        self._cache: FloatArray | None = None

    def _lean(self, hand: FloatArray) -> tuple[FloatArray, float]:
        shoulder = self.neutral[f"{self.side}_shoulder"]
        horizontal = (hand - self.hip_centre) * [1.0, 1.0, 0.0]
        direction = horizontal / np.linalg.norm(horizontal) if np.linalg.norm(horizontal) > 1e-6 else self.forward
        axis = np.cross([0.0, 0.0, 1.0], direction)
        if np.linalg.norm(hand - shoulder) <= self.reach_m:
            return axis, 0.0
        shoulders = self.hip_centre + _rotate(shoulder - self.hip_centre, axis, self.lean_grid)
        dist = np.linalg.norm(hand - shoulders, axis=1)
        inside = np.flatnonzero(dist <= self.reach_m)
        if inside.size == 0:
            return axis, float(self.lean_grid[int(np.argmin(dist))])
        k = int(inside[0])
        frac = (dist[k - 1] - self.reach_m) / (dist[k - 1] - dist[k])
        return axis, float(self.lean_grid[k - 1] + frac * (self.lean_grid[k] - self.lean_grid[k - 1]))

    def joints(self, hand: FloatArray) -> FloatArray:
        """(15, 3) joints in robot_base, m, with the working hand at `hand`."""
        key = hand.tobytes()
        if key == self._cache_key and self._cache is not None:
            return self._cache
        axis, angle = self._lean(hand)
        out = np.empty((N_JOINTS, 3))
        for name, xyz in self.neutral.items():
            if name in _UPPER_BODY and angle > 0:
                xyz = self.hip_centre + _rotate(xyz - self.hip_centre, axis, np.asarray(angle))
            out[JOINT_INDEX[name]] = xyz
        other_shoulder = out[JOINT_INDEX[f"{self.other}_shoulder"]]
        shift = (other_shoulder - self.neutral[f"{self.other}_shoulder"]) * [0.5, 0.5, 0.0]
        other_hand = self.other_rest + shift
        for side, hand_xyz in ((self.side, hand), (self.other, other_hand)):
            outward = self.right if side == "right" else -self.right
            pole = np.array([0.0, 0.0, -1.0]) + 0.5 * outward
            shoulder = out[JOINT_INDEX[f"{side}_shoulder"]]
            out[JOINT_INDEX[f"{side}_elbow"]] = elbow_position(shoulder, hand_xyz, self.upper_m, self.fore_m, pole)
            out[JOINT_INDEX[f"{side}_hand"]] = hand_xyz
        out.setflags(write=False)
        self._cache_key, self._cache = key, out
        return out


class SimulatedParticipant:
    """Reactive simulated participant; see the module docstring for the state machine.

    rng is owned by the caller and used for everything random after construction (reach durations,
    work points, task times, WP choice noise, tracker noise), in a fixed order per step.
    """

    def __init__(self, scene: ParticipantScene, params: ParticipantParams, rng: np.random.Generator):
        n = scene.n_wp
        if params.task_time_multipliers and len(params.task_time_multipliers) != n:
            raise InputError(f"participant: {len(params.task_time_multipliers)} task-time multipliers for {n} WPs")
        if params.order_preference and sorted(params.order_preference) != list(range(n)):
            raise InputError(
                f"participant: order_preference {params.order_preference} is not a permutation of 0..{n - 1}"
            )
        self.scene = scene
        self.params = params
        self._rng = rng
        self._multipliers = params.task_time_multipliers or (1.0,) * n
        order = params.order_preference or tuple(range(n))
        self._rank = {wp: r for r, wp in enumerate(order)}
        self._body = _Body(scene, params)
        self._T_tracker_base = invert_transform(scene.T_base_tracker)
        self.human_done = np.zeros(n, dtype=bool)
        self.robot_done = np.zeros(n, dtype=bool)
        self.completed_tasks: list[TaskRecord] = []
        self.state = IDLE
        self._hand = scene.home_hand_xyz.copy()
        self._reach: _Reach | None = None
        self._working_wp = HOME
        self._task_start_s = 0.0
        self._task_end_s = 0.0
        self._idle_until: float | None = None
        self._waiting = False
        self._last_now: float | None = None
        self._history: deque[tuple[float, FloatArray]] = deque()
        self._times: list[float] = []
        self._positions: list[FloatArray] = []
        self._tracking: list[np.ndarray] = []

    # --- inputs -----------------------------------------------------------------------------

    def robot_on_wp(self, robot_ee_xyz: FloatArray | None, wp: int) -> bool:
        """Robot EE inside the cylinder above WP `wp` (radius robot_near_radius_m, height robot_near_height_m)."""
        if robot_ee_xyz is None:
            return False
        delta = robot_ee_xyz - self.scene.wp_xyz[wp]
        return bool(
            np.hypot(delta[0], delta[1]) < self.params.robot_near_radius_m
            and -self.params.robot_near_height_m <= delta[2] <= self.params.robot_near_height_m
        )

    def is_free(self, wp: int, robot_ee_xyz: FloatArray | None) -> bool:
        """The human may start WP `wp` now: task not done, human constraint released, robot not on it."""
        if self.human_done[wp]:
            return False
        if self.scene.constraints[wp] == validation.HUMAN_CONSTRAINT and not self.robot_done[wp]:
            return False
        return not self.robot_on_wp(robot_ee_xyz, wp)

    # --- step ---------------------------------------------------------------------------------

    def step(
        self, now: float, goal_done: Iterable[int] = (), robot_ee_xyz: ArrayLike | None = None
    ) -> ParticipantStep:
        """Advance to `now` (s, strictly increasing; call at the tracker rate) and produce one frame.

        goal_done: WP indices whose robot task was reported done since the previous step.
        robot_ee_xyz: current robot end-effector position in robot_base (None = unknown, not on any WP).
        """
        if not np.isfinite(now):
            raise InputError("participant: time is not finite")
        if self._last_now is not None and now <= self._last_now:
            raise InputError(f"participant: time must increase (got {now!r} after {self._last_now!r})")
        ee = None if robot_ee_xyz is None else validation.position("robot EE position", robot_ee_xyz)
        for wp in goal_done:
            self.robot_done[validation.wp_index("goal_done", wp, self.scene.n_wp)] = True
        if self._idle_until is None:
            self._idle_until = now + self.params.start_delay_s
        self._last_now = now

        events: list[ParticipantEvent] = []
        for _ in range(8):  # a few transitions may happen at one instant (task done -> next reach)
            if not self._transition(now, ee, events):
                break
        hand = self._hand_at(now)
        joints = self._body.joints(hand)
        frame = self._observe(now, joints)
        if self.state == REACHING and self._reach is not None:
            target = self._reach.target
        else:
            target = self._working_wp if self.state == WORKING else HOME
        return ParticipantStep(
            time_s=float(now),
            frame=frame,
            true_hand_xyz=hand.copy(),
            true_joints_xyz=joints,
            hand_side=self.params.handedness,
            state=self.state,
            target_wp=target,
            events=tuple(events),
        )

    def _transition(self, now: float, ee: FloatArray | None, events: list[ParticipantEvent]) -> bool:
        """Apply at most one state change due at `now`; returns whether one happened."""
        if self.state == IDLE:
            assert self._idle_until is not None
            if now < self._idle_until:
                return False
            return self._decide(now, ee, events)
        if self.state in (REACHING, RETURNING):
            reach = self._reach
            assert reach is not None
            if now < reach.start_s + reach.duration_s:
                return False
            self._hand = reach.to_xyz.copy()
            self._reach = None
            if reach.target == HOME:
                if reach.final:
                    self.state = DONE
                    events.append(ParticipantEvent(FINISHED, HOME, now))
                else:
                    self.state = IDLE
                return True
            if self.is_free(reach.target, ee):
                self.state = WORKING
                self._working_wp = reach.target
                self._task_start_s = now
                times = self.scene.task_times[reach.target]
                self._task_end_s = now + times.draw(self._rng, self._multipliers[reach.target])
                events.append(ParticipantEvent(TASK_STARTED, reach.target, now))
            else:
                events.append(ParticipantEvent(REACH_ABANDONED, reach.target, now))
                self._start_reach(now, HOME, events)
            return True
        if self.state == WORKING:
            if now < self._task_end_s:
                return False
            wp = self._working_wp
            self.human_done[wp] = True
            self.completed_tasks.append(TaskRecord(wp, self._task_start_s, now))
            events.append(ParticipantEvent(TASK_COMPLETED, wp, now))
            self._working_wp = HOME
            self.state = IDLE
            self._idle_until = now
            return True
        return False

    def _decide(self, now: float, ee: FloatArray | None, events: list[ParticipantEvent]) -> bool:
        at_home = bool(np.array_equal(self._hand, self.scene.home_hand_xyz))
        if np.all(self.human_done):
            if at_home:
                self.state = DONE
                events.append(ParticipantEvent(FINISHED, HOME, now))
            else:
                self._start_reach(now, HOME, events, final=True)
            return True
        free = [wp for wp in range(self.scene.n_wp) if self.is_free(wp, ee)]
        if free:
            free.sort(key=self._rank.__getitem__)
            if len(free) > 1 and self._rng.random() < self.params.order_noise:
                wp = free[int(self._rng.integers(len(free)))]
            else:
                wp = free[0]
            self._waiting = False
            self._start_reach(now, wp, events)
            return True
        if not at_home:
            self._start_reach(now, HOME, events)
            return True
        if not self._waiting:
            self._waiting = True
            events.append(ParticipantEvent(WAIT_STARTED, HOME, now))
        return False

    def _start_reach(self, now: float, target: int, events: list[ParticipantEvent], final: bool = False) -> None:
        p = self.params
        if target == HOME:
            to_xyz = self.scene.home_hand_xyz.copy()
        else:
            offset = np.array([*self._rng.uniform(-p.work_jitter_m, p.work_jitter_m, 2), p.hover_m])
            to_xyz = work_point(self.scene.wp_xyz[target], offset)
        distance = float(np.linalg.norm(to_xyz - self._hand))
        duration = (p.reach_base_s + p.reach_s_per_m * distance) / p.speed_factor
        duration *= float(np.exp(self._rng.normal(0.0, p.reach_jitter)))
        duration = float(np.clip(duration, *p.reach_duration_s))
        self._reach = _Reach(target, now, duration, self._hand.copy(), to_xyz, final)
        self.state = RETURNING if target == HOME else REACHING
        events.append(ParticipantEvent(REACH_STARTED, target, now))

    def _hand_at(self, now: float) -> FloatArray:
        if self._reach is None:
            return self._hand.copy()
        r = self._reach
        return min_jerk(r.from_xyz, r.to_xyz, r.duration_s, np.array([now - r.start_s]))[0]

    def _observe(self, now: float, joints_base: FloatArray) -> SkeletonFrame:
        """The tracker's frame delivered at `now`: the body `latency_s` ago, noisy, maybe with dropouts."""
        self._history.append((now, joints_base))
        cutoff = now - self.params.latency_s + 1e-9
        while len(self._history) > 1 and self._history[1][0] <= cutoff:
            self._history.popleft()
        seen = transform_points(self._T_tracker_base, self._history[0][1])
        noisy, delivered = self.params.noise.apply(self._rng, seen)
        body_lost = self._rng.random() < self.params.frame_dropout_probability
        if body_lost:
            delivered[:] = False
        tracking = np.where(delivered, TRACKED, NOT_TRACKED).astype(np.int8)
        noisy[~delivered] = np.nan
        self._times.append(float(now))
        self._positions.append(noisy)
        self._tracking.append(tracking)
        return SkeletonFrame(float(now), noisy, tracking)

    # --- results ------------------------------------------------------------------------------

    @property
    def finished(self) -> bool:
        return self.state == DONE

    def session(self, metadata: Mapping[str, Any] | None = None) -> SkeletonSession:
        """Every frame emitted so far as a SkeletonSession (tracker frame `scene.frame_id`)."""
        if not self._times:
            raise InputError("participant: no frames yet (call step first)")
        meta: dict[str, Any] = {
            "source": "hrc_tool.participant",
            "tracker_latency_s": self.params.latency_s,
            "handedness": self.params.handedness,
            "tasks": [[t.wp, t.start_s, t.end_s] for t in self.completed_tasks],
        }
        meta.update(metadata or {})
        return SkeletonSession(
            np.array(self._times), np.stack(self._positions), np.stack(self._tracking), self.scene.frame_id, meta
        )


def run_until_done(
    participant: SimulatedParticipant,
    start_s: float = 0.0,
    max_duration_s: float = 600.0,
    rate_hz: float = 30.0,
    robot: Any = None,
) -> list[ParticipantStep]:
    """Step at rate_hz from start_s until done. `robot(now, step_or_None) -> (goal_done, ee_xyz)` feeds inputs.

    Frame times are start_s + k / rate_hz (computed, not accumulated, so they do not drift).
    """
    steps: list[ParticipantStep] = []
    previous: ParticipantStep | None = None
    for k in range(int(max_duration_s * rate_hz) + 1):
        now = start_s + k / rate_hz
        goal_done, ee = robot(now, previous) if robot is not None else ((), None)
        previous = participant.step(now, goal_done, ee)
        steps.append(previous)
        if previous.finished:
            break
    return steps
