"""Participant parameters: the scene a participant works in, its body and behaviour parameters,
their population distributions, and the participant's state and event names."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, check_transform
from hrc_common.scene import TaskTime
from hrc_tool.human.motion import TrackerNoise
from hrc_tool.human.skeleton import DEFAULT_FRAME_ID


class ParticipantState(StrEnum):
    """State of the participant's state machine (hrc_tool.human.participant)."""

    IDLE = "idle"
    REACHING = "reaching"
    WORKING = "working"
    RETURNING = "returning"
    DONE = "done"


class ParticipantEventKind(StrEnum):
    """Events of a participant step; the strings are what /human/task_events and session logs carry."""

    REACH_STARTED = "reach_started"
    REACH_ABANDONED = "reach_abandoned"
    TASK_STARTED = "task_started"
    TASK_COMPLETED = "task_completed"
    WAIT_STARTED = "wait_started"
    FINISHED = "finished"


IDLE, REACHING, WORKING, RETURNING, DONE = (ParticipantState.IDLE, ParticipantState.REACHING, ParticipantState.WORKING,
                                            ParticipantState.RETURNING, ParticipantState.DONE)
REACH_STARTED = ParticipantEventKind.REACH_STARTED
REACH_ABANDONED = ParticipantEventKind.REACH_ABANDONED
TASK_STARTED = ParticipantEventKind.TASK_STARTED
TASK_COMPLETED = ParticipantEventKind.TASK_COMPLETED
WAIT_STARTED = ParticipantEventKind.WAIT_STARTED
FINISHED = ParticipantEventKind.FINISHED
HOME = -1  # target index of the home position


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
    wp_size_m: FloatArray | None = None  # (N, 3) WP box extents (x, y, z in the WP frame); the hard mode's work motion
    wp_yaw_rad: FloatArray | None = None  # (N,) WP yaw about z; None = 0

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
        if self.wp_size_m is not None:
            size = validation.finite_array("workpiece sizes", self.wp_size_m)
            if size.shape != wp.shape or np.any(size <= 0):
                raise InputError(f"workpiece sizes: expected positive (N={wp.shape[0]}, 3), got {size.shape}")
            object.__setattr__(self, "wp_size_m", size.copy())
        yaw = np.zeros(wp.shape[0]) if self.wp_yaw_rad is None else validation.finite_array("workpiece yaws",
                                                                                               self.wp_yaw_rad)
        if yaw.shape != (wp.shape[0],):
            raise InputError(f"workpiece yaws: expected shape ({wp.shape[0]},), got {yaw.shape}")
        object.__setattr__(self, "wp_yaw_rad", np.array(yaw, dtype=float))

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


def _check_range(name: str, value: tuple[float, float], low: float = 0.0) -> None:
    if len(value) != 2 or not (np.isfinite(value[0]) and np.isfinite(value[1]) and low <= value[0] <= value[1]):
        raise ValueError(f"hard.{name} must be [lo, hi] with {low:g} <= lo <= hi, got {value}")


@dataclass(frozen=True)
class HardParams:
    """The hard participant's extras (docs/realism.md). Off (`enabled` false) they change nothing: the
    participant is bit for bit the clean one. Times s, lengths m, rates 1/s; [lo, hi] are uniform ranges.

    Tracking gaps: no usable frame (whole body lost) for a run of frames lasting gap_duration_s, starting
    at gap_rate_per_s (Poisson, any state, dwells included). Bursts: from a burst start (burst_rate_per_s)
    the frames of the next burst_hold_s are held back and delivered in one clump, with their own stamps,
    together with the first frame after it. Work motion: while working, the hand goes screw to screw
    through work_points points on a line along the WP's long axis, work_travel_m end to end, each move
    taking work_move_s (minimum jerk), all inside the WP's footprint shrunk by work_edge_margin_m. Reaches:
    bowed sideways by reach_bow_ratio x their length (random side), lifted by reach_lift_m at mid-path,
    speed profile tau^a (1 - tau)^b with a + b = reach_profile_order peaking at reach_peak_fraction.
    Tracker noise: Ornstein-Uhlenbeck per joint and axis (smooth_noise_sigma_m, smooth_noise_tau_s) on top
    of the population's (white) TrackerNoise.
    """

    enabled: bool = False
    gap_rate_per_s: float = 0.0
    gap_duration_s: tuple[float, float] = (0.3, 1.0)
    burst_rate_per_s: float = 0.0
    burst_hold_s: tuple[float, float] = (0.1, 0.4)
    work_travel_m: tuple[float, float] = (0.05, 0.15)
    work_points: int = 4
    work_move_s: tuple[float, float] = (0.4, 0.8)
    work_edge_margin_m: float = 0.02
    reach_bow_ratio: tuple[float, float] = (0.0, 0.0)
    reach_lift_m: tuple[float, float] = (0.0, 0.0)
    reach_peak_fraction: tuple[float, float] = (0.5, 0.5)
    reach_profile_order: float = 4.0
    smooth_noise_sigma_m: float = 0.0
    smooth_noise_tau_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("gap_rate_per_s", "burst_rate_per_s", "work_edge_margin_m", "smooth_noise_sigma_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"hard.{name} must be >= 0, got {value}")
        for name in ("reach_profile_order", "smooth_noise_tau_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"hard.{name} must be > 0, got {value}")
        for name in ("gap_duration_s", "burst_hold_s", "work_travel_m", "work_move_s", "reach_bow_ratio",
                     "reach_lift_m"):
            _check_range(name, getattr(self, name))
        _check_range("reach_peak_fraction", self.reach_peak_fraction)
        if not (0 < self.reach_peak_fraction[0] and self.reach_peak_fraction[1] < 1):
            raise ValueError(f"hard.reach_peak_fraction must be inside (0, 1), got {self.reach_peak_fraction}")
        if isinstance(self.work_points, bool) or not isinstance(self.work_points, int) or self.work_points < 1:
            raise ValueError(f"hard.work_points must be an integer >= 1, got {self.work_points!r}")
        if self.work_move_s[0] <= 0 or self.gap_duration_s[0] <= 0 or self.burst_hold_s[0] <= 0:
            raise ValueError("hard: work_move_s, gap_duration_s and burst_hold_s must be > 0")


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
    hard: HardParams = field(default_factory=HardParams)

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
