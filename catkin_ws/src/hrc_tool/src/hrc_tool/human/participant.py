"""Simulated participant: a reactive human model that does the human tasks of a station (docs/design.md).

One `SimulatedParticipant.step(now, goal_done, robot_ee_xyz)` per tracker frame (30 Hz). The core
never reads a clock and draws all randomness from the caller's numpy Generators, so the same seed
and the same inputs give the same session, in a live node, a lockstep loop or a replay. The participant's
choices (reach durations, work points, task times, WP order noise) and the tracker's per-frame draws
(noise, dropouts, gaps, bursts) come from separate streams: a session whose frames fall one tracker
frame apart elsewhere (a live graph's clock against a lockstep loop, a robot that reacts a frame later)
shifts that event by a frame and does not redraw every task time after it.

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
* reaching: a minimum-jerk path (hrc_tool.human.motion.min_jerk) from the current hand position to a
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

Hard mode (`params.hard.enabled`, hrc_tool.human.participant_params.HardParams): reaches are bowed,
lifted and skewed (`ReachShape`), the hand goes screw to screw over the WP while working, the tracker
noise is correlated (`SmoothNoise`), whole-body tracking gaps of several frames happen at a seeded rate,
and bursts hold frames back (`ParticipantStep.held`; `ParticipantSource` delivers them in a clump with
their own stamps). The hard mode's choices (work points and moves, reach shapes) come from a second
Generator (`hard_rng`) and its per-frame draws from the tracker stream, so a hard participant makes the
same choices (WP order, task times) as the clean one of the same seed.

Body model: the participant stands opposite the robot, `stand_back_m` behind its home hand,
facing the robot base; the working hand is the dominant one. When the hand is out of the arm's
reach the upper body leans (rotates about the hip centre) toward it; elbows come from two-bone
inverse kinematics with the elbow down and outward, so shoulder-elbow and elbow-hand keep their
lengths. The other hand rests on the table beside the body and follows half of the lean.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hrc_common import validation
from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray, invert_transform, transform_points
from hrc_tool.human.body import _Body
from hrc_tool.human.motion import ReachShape, SmoothNoise, min_jerk
from hrc_tool.human.participant_params import (
    DONE,
    FINISHED,
    HOME,
    IDLE,
    REACH_ABANDONED,
    REACH_STARTED,
    REACHING,
    RETURNING,
    TASK_COMPLETED,
    TASK_STARTED,
    WAIT_STARTED,
    WORKING,
    ParticipantParams,
    ParticipantScene,
)
from hrc_tool.human.session_file import SkeletonSession
from hrc_tool.human.skeleton import NOT_TRACKED, TRACKED, SkeletonFrame
from hrc_tool.human.tracks import work_point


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
    held: bool = False            # hard mode burst: deliver this frame later, with the next one not held
    gap: bool = False             # hard mode tracking gap: the frame carries no tracked joint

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
    shape: ReachShape | None = None  # hard mode: curved, skewed reach (None = minimum jerk, straight)


@dataclass(frozen=True)
class _Move:
    start_s: float
    duration_s: float
    from_xyz: FloatArray
    to_xyz: FloatArray


class SimulatedParticipant:
    """Reactive simulated participant; see the module docstring for the state machine.

    The Generators are owned by the caller: `rng` for the participant's choices (reach durations, work
    points, task times, WP choice noise) in the order they are made, `tracker_rng` for each frame's tracker
    draws (noise, dropouts; hard mode: correlated noise, gaps, bursts), `hard_rng` for the hard mode's
    choices. A stream not given is spawned from `rng` (which does not advance it).
    """

    def __init__(self, scene: ParticipantScene, params: ParticipantParams, rng: np.random.Generator,
                 hard_rng: np.random.Generator | None = None, tracker_rng: np.random.Generator | None = None):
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
        self._tracker_rng = tracker_rng if tracker_rng is not None else rng.spawn(1)[0]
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
        self._tracking: list[NDArray[np.int8]] = []
        self._hard = params.hard if params.hard.enabled else None
        self._hard_rng = (hard_rng if hard_rng is not None else rng.spawn(1)[0]) if self._hard is not None else None
        self._smooth = (SmoothNoise(params.hard.smooth_noise_sigma_m, params.hard.smooth_noise_tau_s,
                                    len(self._body.joints(self._hand))) if self._hard is not None else None)
        self._work_points: FloatArray | None = None  # hard mode: the screw points of the WP being reached / worked
        self._work_moves: list[_Move] = []
        self._gap_frames_left = 0
        self._burst_until: float | None = None
        self._prev_frame_s: float | None = None
        self._frame_flags = (False, False)  # (held, gap) of the last frame
        self.gaps: list[tuple[float, int]] = []   # hard mode: (start time s, frames) of each tracking gap
        self.bursts: list[tuple[float, float]] = []  # hard mode: (start s, end s) of each burst

    # --- inputs -----------------------------------------------------------------------------

    def move_workpieces(self, wp_xyz: ArrayLike, wp_yaw_rad: ArrayLike | None = None) -> None:
        """The WPs are now at ``wp_xyz`` (N, 3) with yaws ``wp_yaw_rad`` (N,) rad (robot_base): one was moved
        during the session and the person sees where it is. The next reach, the robot-on-WP wait and the work
        motion use the new places; a reach or a task already under way keeps its target. Raises InputError
        (nothing changed) for another number of WPs or non-finite values."""
        xyz = validation.finite_array("workpiece positions", wp_xyz)
        if xyz.shape != self.scene.wp_xyz.shape:
            raise InputError(f"participant: {xyz.shape} WP positions for a scene of {self.scene.wp_xyz.shape}")
        yaw = self.scene.wp_yaw_rad if wp_yaw_rad is None else validation.finite_array("workpiece yaws", wp_yaw_rad)
        self.scene = replace(self.scene, wp_xyz=xyz, wp_yaw_rad=yaw)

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
        ee = None if robot_ee_xyz is None else validation.position("robot EE position", np.asarray(robot_ee_xyz, dtype=float))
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
        held, gap = self._frame_flags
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
            held=held,
            gap=gap,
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
                if self._hard is not None:
                    self._plan_work_moves(now)
            else:
                self._work_points = None
                events.append(ParticipantEvent(REACH_ABANDONED, reach.target, now))
                self._start_reach(now, HOME, events)
            return True
        if self.state == WORKING:
            if now < self._task_end_s:
                return False
            wp = self._working_wp
            if self._work_moves:
                self._hand = self._work_hand(now)
                self._work_moves, self._work_points = [], None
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
            if self._hard is not None:
                self._work_points = self._plan_work_points(target, offset)
                to_xyz = self._work_points[0].copy()
        distance = float(np.linalg.norm(to_xyz - self._hand))
        duration = (p.reach_base_s + p.reach_s_per_m * distance) / p.speed_factor
        duration *= float(np.exp(self._rng.normal(0.0, p.reach_jitter)))
        duration = float(np.clip(duration, *p.reach_duration_s))
        shape = self._reach_shape(distance) if self._hard is not None else None
        self._reach = _Reach(target, now, duration, self._hand.copy(), to_xyz, final, shape)
        self.state = RETURNING if target == HOME else REACHING
        events.append(ParticipantEvent(REACH_STARTED, target, now))

    def _hand_at(self, now: float) -> FloatArray:
        if self._reach is None:
            if self._work_moves and self.state == WORKING:
                return self._work_hand(now)
            return self._hand.copy()
        r = self._reach
        if r.shape is not None:
            curved: FloatArray = r.shape.positions(r.from_xyz, r.to_xyz, r.duration_s, np.array([now - r.start_s]))[0]
            return curved
        hand: FloatArray = min_jerk(r.from_xyz, r.to_xyz, r.duration_s, np.array([now - r.start_s]))[0]
        return hand

    # --- hard mode ----------------------------------------------------------------------------

    def wp_footprint(self, wp: int) -> tuple[FloatArray, FloatArray, float, float]:
        """(centre xy, unit long axis xy, half length, half width) of WP `wp`'s footprint, m."""
        if self.scene.wp_size_m is None:
            raise InputError("participant: the hard mode's work motion needs the WP sizes (ParticipantScene.wp_size_m)")
        sx, sy = (float(v) for v in self.scene.wp_size_m[wp][:2])
        assert self.scene.wp_yaw_rad is not None
        yaw = float(self.scene.wp_yaw_rad[wp])
        x_axis = np.array([np.cos(yaw), np.sin(yaw)])
        axis = x_axis if sx >= sy else np.array([-x_axis[1], x_axis[0]])
        return self.scene.wp_xyz[wp][:2].copy(), axis, max(sx, sy) / 2.0, min(sx, sy) / 2.0

    def _plan_work_points(self, wp: int, offset: FloatArray) -> FloatArray:
        """(work_points, 3) screw points on a line along the WP's long axis, inside its footprint."""
        h = self._hard
        assert h is not None and self._hard_rng is not None
        rng = self._hard_rng
        centre, axis, half_length, half_width = self.wp_footprint(wp)
        length_room = max(half_length - h.work_edge_margin_m, 0.0)
        width_room = max(half_width - h.work_edge_margin_m, 0.0)
        travel = min(float(rng.uniform(*h.work_travel_m)), 2.0 * length_room)
        middle = float(rng.uniform(-1.0, 1.0)) * (length_room - travel / 2.0)
        normal = np.array([-axis[1], axis[0]])
        across = float(np.clip(offset[:2] @ normal, -width_room, width_room))
        along = middle + travel * (np.linspace(-0.5, 0.5, h.work_points) if h.work_points > 1 else np.zeros(1))
        if rng.random() < 0.5:
            along = along[::-1]
        xy = centre[None, :] + along[:, None] * axis[None, :] + across * normal[None, :]
        z = np.full(h.work_points, self.scene.wp_xyz[wp][2] + self.params.hover_m)
        points: FloatArray = np.column_stack([xy, z])
        return points

    def _plan_work_moves(self, now: float) -> None:
        """Screw to screw: the task time split evenly over the points, a minimum-jerk move between two."""
        h = self._hard
        assert h is not None and self._hard_rng is not None and self._work_points is not None
        points = self._work_points
        per_point = (self._task_end_s - now) / len(points)
        self._work_moves = []
        for i in range(1, len(points)):
            move_s = min(float(self._hard_rng.uniform(*h.work_move_s)), 0.6 * per_point)
            start = now + i * per_point - move_s
            self._work_moves.append(_Move(start, move_s, points[i - 1], points[i]))

    def _work_hand(self, now: float) -> FloatArray:
        assert self._work_points is not None
        hand = self._work_points[0]
        for move in self._work_moves:
            if now < move.start_s:
                break
            hand = min_jerk(move.from_xyz, move.to_xyz, move.duration_s, np.array([now - move.start_s]))[0]
        out: FloatArray = np.array(hand, dtype=float)
        return out

    def _reach_shape(self, distance: float) -> ReachShape:
        h = self._hard
        assert h is not None and self._hard_rng is not None
        rng = self._hard_rng
        bow = float(rng.uniform(*h.reach_bow_ratio)) * distance * (1.0 if rng.random() < 0.5 else -1.0)
        lift = float(rng.uniform(*h.reach_lift_m))
        peak = float(rng.uniform(*h.reach_peak_fraction))
        return ReachShape(bow, lift, peak, h.reach_profile_order)

    def _hard_flags(self, now: float) -> tuple[bool, bool]:
        """(held, gap) of the frame at `now` (hard mode): in a burst / in a tracking gap."""
        h = self._hard
        assert h is not None and self._hard_rng is not None
        rng = self._tracker_rng
        dt = None if self._prev_frame_s is None else now - self._prev_frame_s
        self._prev_frame_s = now
        gap_draw, burst_draw = rng.random(), rng.random()
        previous_gap = self._frame_flags[1]  # a new gap starts only after a tracked frame (gaps do not merge)
        if (self._gap_frames_left == 0 and not previous_gap and dt is not None
                and gap_draw < -np.expm1(-h.gap_rate_per_s * dt)):
            duration = float(rng.uniform(*h.gap_duration_s))
            self._gap_frames_left = max(1, int(round(duration / dt)))
            self.gaps.append((now, self._gap_frames_left))
        gap = self._gap_frames_left > 0
        if gap:
            self._gap_frames_left -= 1
        if self._burst_until is None and dt is not None and burst_draw < -np.expm1(-h.burst_rate_per_s * dt):
            self._burst_until = now + float(rng.uniform(*h.burst_hold_s))
            self.bursts.append((now, self._burst_until))
        held = False
        if self._burst_until is not None:
            if now < self._burst_until and self.state != DONE:
                held = True
            else:
                self._burst_until = None
        return held, gap

    def _observe(self, now: float, joints_base: FloatArray) -> SkeletonFrame:
        """The tracker's frame delivered at `now`: the body `latency_s` ago, noisy, maybe with dropouts."""
        self._history.append((now, joints_base))
        cutoff = now - self.params.latency_s + 1e-9
        while len(self._history) > 1 and self._history[1][0] <= cutoff:
            self._history.popleft()
        seen = transform_points(self._T_tracker_base, self._history[0][1])
        if self._smooth is not None:
            seen = seen + self._smooth.sample(self._tracker_rng, now)
        noisy, delivered = self.params.noise.apply(self._tracker_rng, seen)
        body_lost = self._tracker_rng.random() < self.params.frame_dropout_probability
        if self._hard is not None:
            self._frame_flags = self._hard_flags(now)
            body_lost = body_lost or self._frame_flags[1]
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
