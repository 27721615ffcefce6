"""A sim clock that keeps the world camera causal as fast as possible (ROS-free).

The world camera runs on a fixed schedule in sim time: frame k shows the station at its exposure time
t_k = k / rate_hz and is *due* ``latency_frames`` frame periods later (t_k + L). Two sides:

- ``CameraFrames`` (sim_camera): keeps the joint states and skeletons it received, and says which frame to
  render next and with what: the joint state stamped at t_k (on robot_sim's control grid; else the first
  control tick after t_k, whose stamp the image then carries) and the newest skeleton stamped no later. So
  an image is always rendered for the sim time it claims, however late it is rendered.
- ``ClockGate`` (robot_sim): the clock holds at sim time t once t has reached the due time of a frame the
  camera has not reported delivered (and, with ``wait_for_perception``, perception has not reported
  processed). It never waits longer than a wall-clock timeout: then it warns and runs without that stage
  until the stage reports a frame again (a respawned camera). It learns the schedule from the camera's
  reports, so it gates nothing before the camera's first frame and nothing when no camera runs.

A third stage, the controller (``controller_lag_s`` > 0): the clock holds at t while the newest twist of
the arm's controller (the tool's robot_twist or the baseline, on robot/twist_stamped) is stamped more than
``controller_lag_s`` before t. As fast as possible, a controller starved of CPU otherwise falls behind the
clock: the arm runs on an old twist, or the controller finds its EE pose stale and holds the arm, and the
session drifts from what the same controller computes in lockstep. It engages on the controller's first twist,
gives up after the same timeout (a dead or killed controller) and re-engages on its next twist; "waited"
restarts whenever the controller makes progress, so a slow but live controller is waited for.

When pacing to a real-time factor the gate only holds while robot_sim would sleep anyway (real time
first): a camera that cannot keep up at real time loses frames, as before, instead of slowing the clock,
and a late controller is not waited for.

Why a latency of one frame by default: with L = 0 the clock must stand still for every render, so even at
real time the station would fall behind whenever a frame is rendered (190 ms of every 200 ms at 1280x720
here). With L = one period the camera renders frame k while the station runs on to t_{k+1}, like a real
camera's pipeline delay: at real time with a camera that keeps up, nothing waits; as fast as possible, the
render overlaps the simulation and every frame is still delivered before the next one is exposed.

All times are sim seconds unless a name says wall; comparisons allow ``TOL_S`` (1 us) for the float sums of
the control steps.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

from hrc_common.geometry import FloatArray

TOL_S = 1e-6


@dataclass(frozen=True)
class FrameSchedule:
    """Frame k is exposed at ``k / rate_hz`` and due ``latency_frames`` periods later (sim time)."""

    rate_hz: float
    latency_frames: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz!r}")
        if int(self.latency_frames) != self.latency_frames or self.latency_frames < 0:
            raise ValueError(f"latency_frames must be a whole number >= 0, got {self.latency_frames!r}")

    @property
    def period_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def latency_s(self) -> float:
        return self.latency_frames / self.rate_hz

    def exposure_s(self, k: int) -> float:
        return k / self.rate_hz

    def exposure_ns(self, k: int) -> int:
        """t_k in integer nanoseconds (a ROS stamp), rounded once from k, not summed."""
        return round(k * 1e9 / self.rate_hz)

    def due_s(self, k: int) -> float:
        return (k + self.latency_frames) / self.rate_hz

    def last_exposed(self, t_s: float) -> int:
        """The newest frame exposed at or before ``t_s`` (-1 before 0)."""
        return max(-1, math.floor(t_s * self.rate_hz + TOL_S * self.rate_hz))

    def first_not_passed(self, t_prev_s: float) -> int:
        """The first frame whose due time the clock has not moved on from, when it was at ``t_prev_s``
        before its current value (the due time is held at the first control tick at or after it)."""
        if t_prev_s == -math.inf:
            return 0
        return math.floor((t_prev_s + TOL_S) * self.rate_hz) - self.latency_frames + 1

    def first_exposed_after(self, t_s: float) -> int:
        """The first frame exposed at or after ``t_s``."""
        return math.ceil((t_s - TOL_S) * self.rate_hz)

    def frame_of(self, stamp_s: float) -> int:
        """The frame an image stamped ``stamp_s`` shows (its exposure tick may be just after t_k)."""
        return self.last_exposed(stamp_s)

    def divides(self, control_period_s: float) -> bool:
        """True when every exposure falls on a control tick (so every stamp is exactly k / rate_hz)."""
        steps = self.period_s / control_period_s
        return abs(steps - round(steps)) < 1e-6


@dataclass(frozen=True)
class FrameRequest:
    """What sim_camera renders for frame ``k``: the state at sim time ``t_s`` (= t_k on the control grid),
    stamped ``stamp_ns``."""

    k: int
    t_s: float
    stamp_ns: int
    q_rad: FloatArray
    hand_xyz: FloatArray | None
    elbow_xyz: FloatArray | None
    skipped: int            # frames given up before this one (their due time had passed before they could render)
    wp_poses: tuple[FloatArray, FloatArray] | None = None   # WP centres (N, 3), quats (N, 4) at t_s; None = as built


@dataclass
class CameraFrames:
    """sim_camera's side: stamped inputs in, the next frame to render out. Feed ``add_joints`` /
    ``add_human`` in arrival order; call ``next_frame()`` and ``delivered(k)`` after publishing it."""

    schedule: FrameSchedule
    skeleton_timeout_s: float = 0.5
    history_s: float = 5.0
    last_k: int = -1
    _joints: deque[tuple[float, FloatArray]] = field(default_factory=deque)
    _human: deque[tuple[float, FloatArray | None, FloatArray | None]] = field(default_factory=deque)
    _wps: deque[tuple[float, FloatArray, FloatArray]] = field(default_factory=deque)

    def add_joints(self, stamp_s: float, q_rad: FloatArray) -> None:
        if self._joints and stamp_s < self._joints[-1][0] - TOL_S:
            self._joints.clear()   # time went backwards: a new session (or a restarted robot_sim)
            self._human.clear()
            self.last_k = -1
        self._joints.append((stamp_s, q_rad))
        while self._joints[0][0] < stamp_s - self._horizon_s():
            self._joints.popleft()

    def add_human(self, stamp_s: float, hand_xyz: FloatArray | None, elbow_xyz: FloatArray | None) -> None:
        if self._human and stamp_s < self._human[-1][0] - TOL_S:
            self._human.clear()
        self._human.append((stamp_s, hand_xyz, elbow_xyz))
        while self._human[0][0] < stamp_s - self._horizon_s():
            self._human.popleft()

    def add_workpieces(self, stamp_s: float, xyz: FloatArray, quat: FloatArray) -> None:
        """The WPs' true poses from ``stamp_s`` on (robot_sim sends them at every tick of a move). The newest
        one stamped before the horizon is kept: a WP at rest is sent once."""
        if self._wps and stamp_s < self._wps[-1][0] - TOL_S:
            self._wps.clear()
        self._wps.append((stamp_s, xyz, quat))
        while len(self._wps) > 1 and self._wps[1][0] < stamp_s - self._horizon_s():
            self._wps.popleft()

    def _horizon_s(self) -> float:
        return max(self.history_s, self.schedule.latency_s + 2.0 * self.schedule.period_s + self.skeleton_timeout_s)

    def newest_s(self) -> float | None:
        return self._joints[-1][0] if self._joints else None

    def next_frame(self) -> FrameRequest | None:
        """The oldest frame after the last delivered one that is still worth rendering, if its exposure
        has been received; None = wait for more joint states.

        A frame is given up (skipped) when the clock has moved on from its due time (no gate, or the gate
        timed out: the same rule as ``ClockGate``'s) or when the history does not reach back to its exposure
        (a camera started mid-session). Rendering it anyway would deliver an image late for its stamp."""
        if not self._joints:
            return None
        s = self.schedule
        newest = self._joints[-1][0]
        previous = self._joints[-2][0] if len(self._joints) > 1 else -math.inf
        k = max(self.last_k + 1, s.first_not_passed(previous), s.first_exposed_after(self._joints[0][0]), 0)
        t_k = s.exposure_s(k)
        if newest < t_k - TOL_S:
            return None
        exposure = next(((t, q) for t, q in self._joints if t >= t_k - TOL_S), None)
        if exposure is None:
            return None
        t, q = exposure
        stamp_ns = s.exposure_ns(k) if abs(t - t_k) <= TOL_S else round(t * 1e9)
        hand = elbow = None
        for t_h, h, e in reversed(self._human):
            if t_h <= t + TOL_S:
                if t - t_h <= self.skeleton_timeout_s:
                    hand, elbow = h, e
                break
        wps = next(((x, r) for t_w, x, r in reversed(self._wps) if t_w <= t + TOL_S), None)
        return FrameRequest(k=k, t_s=t, stamp_ns=stamp_ns, q_rad=q, hand_xyz=hand, elbow_xyz=elbow,
                            skipped=k - self.last_k - 1 if self.last_k >= 0 else 0, wp_poses=wps)

    def delivered(self, k: int) -> None:
        self.last_k = max(self.last_k, k)
        t_k = self.schedule.exposure_s(k)
        # Keep the exposure's neighbours: the next frame looks from t_{k+1} on.
        while len(self._joints) > 1 and self._joints[1][0] <= t_k + TOL_S:
            self._joints.popleft()


class Stage(StrEnum):
    CAMERA = "sim_camera"         # frame rendered and published
    PERCEPTION = "perception"     # frame processed
    CONTROLLER = "controller"     # a twist computed at most controller_lag_s before the clock


@dataclass(frozen=True)
class GateParams:
    timeout_s: float = 5.0              # wall s a hold may last before the gate gives up on that stage
    wait_for_perception: bool = False   # also hold until perception has processed the due frame
    controller_lag_s: float = 0.0       # sim s; > 0: hold while the controller's newest twist is older than this

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise ValueError(f"timeout_s must be > 0 (wall seconds), got {self.timeout_s!r}")
        if not (math.isfinite(self.controller_lag_s) and self.controller_lag_s >= 0):
            raise ValueError(f"controller_lag_s must be >= 0 (sim seconds; 0 = do not wait for the controller), "
                             f"got {self.controller_lag_s!r}")


@dataclass(frozen=True)
class Hold:
    """The clock must not pass ``t_s``: ``stage`` has not finished frame ``k`` (due at ``due_s``). For the
    controller, ``k`` is -1 and ``due_s`` the clock its newest twist would let pass (stamp + lag)."""

    stage: Stage
    k: int
    due_s: float
    waited_wall_s: float
    wake_wall_s: float      # check again by then at the latest (the timeout, or the real-time schedule's step)


@dataclass(frozen=True)
class GateTimeout:
    """``stage`` did not finish frame ``k`` (the controller: -1) within the timeout: the gate now runs
    without it. ``t_s``: the clock it was held at."""

    stage: Stage
    k: int
    waited_wall_s: float
    t_s: float = math.nan


@dataclass
class _StageState:
    engaged: bool = False
    last_k: int = -1
    wait_k: int = -1              # the frame a hold started on, and when (wall)
    wait_since_wall_s: float = 0.0


class ClockGate:
    """robot_sim's side. ``check(t, wall)`` after publishing the clock and state at t and before stepping
    on: a ``Hold`` while the clock must stay at t, else None. Reports: ``camera_done`` (with the camera's
    schedule), ``perception_done`` and ``controller_done``. A stage is waited for only once it has reported
    (a frame, a twist), and no longer after a timeout until it reports again."""

    def __init__(self, params: GateParams) -> None:
        self.params = params
        self.schedule: FrameSchedule | None = None
        self.stages = {Stage.CAMERA: _StageState(), Stage.PERCEPTION: _StageState()}
        self.timeouts: list[GateTimeout] = []      # since the last ``pop_timeouts``
        self.late = 0                              # frames let go for the real-time schedule (count)
        self.controller_late = 0                   # holds for the controller let go for it (count)
        self.controller = _StageState()            # last_k unused; the newest twist's stamp below
        self._controller_stamp_s = -math.inf
        self._late_k: tuple[Stage, int] | None = None
        self._t_s = -math.inf                      # the clock at the last check, and its value before
        self._t_prev_s = -math.inf

    def camera_done(self, stamp_s: float, schedule: FrameSchedule) -> bool:
        """The camera delivered the frame stamped ``stamp_s``. True when this (re-)engages the camera."""
        if schedule != self.schedule:
            self.schedule = schedule    # another schedule: its frame numbers start afresh
            self.stages = {Stage.CAMERA: _StageState(), Stage.PERCEPTION: _StageState()}
        return self._done(Stage.CAMERA, schedule.frame_of(stamp_s))

    def perception_done(self, stamp_s: float) -> bool:
        """Perception processed the image stamped ``stamp_s``. True when this (re-)engages perception."""
        if not self.params.wait_for_perception or self.schedule is None:
            return False
        return self._done(Stage.PERCEPTION, self.schedule.frame_of(stamp_s))

    def controller_done(self, stamp_s: float) -> bool:
        """The controller published a twist stamped ``stamp_s`` (its clock when it computed it). True when
        this (re-)engages the controller stage. Ignored with ``controller_lag_s`` 0 or a non-finite stamp."""
        if self.params.controller_lag_s <= 0.0 or not math.isfinite(stamp_s):
            return False
        self._controller_stamp_s = max(self._controller_stamp_s, stamp_s)
        engaged_now = not self.controller.engaged
        self.controller.engaged = True
        return engaged_now

    def _done(self, stage: Stage, k: int) -> bool:
        st = self.stages[stage]
        engaged_now = not st.engaged
        if engaged_now:
            st.engaged, st.last_k = True, k
        else:
            st.last_k = max(st.last_k, k)
        return engaged_now

    def check(self, t_s: float, wall_s: float, next_step_wall_s: float | None = None) -> Hold | None:
        """``next_step_wall_s``: when pacing to a real-time factor, the wall time the next step is scheduled
        for. The hold then only uses time robot_sim would sleep anyway (real time first): a frame not done by
        then is let go (counted in ``late``) and the camera skips it, as before the gate, so at real time the
        clock is never slowed. None (as fast as possible): hold until done or the timeout."""
        if t_s != self._t_s:
            self._t_prev_s, self._t_s = self._t_s, t_s
        hold = self._check_frames(t_s, wall_s, next_step_wall_s)
        return hold if hold is not None else self._check_controller(t_s, wall_s, next_step_wall_s)

    def _check_controller(self, t_s: float, wall_s: float, next_step_wall_s: float | None) -> Hold | None:
        st = self.controller
        if not st.engaged:
            return None
        due = self._controller_stamp_s + self.params.controller_lag_s
        if t_s <= due + TOL_S:
            return None
        # "k" of a controller hold: the stamp it waits beyond, in integer microseconds (a new stamp = progress,
        # which restarts the timeout: a slow controller is waited for, a silent one is given up on).
        k = round(self._controller_stamp_s * 1e6)
        if st.wait_k != k:
            st.wait_k, st.wait_since_wall_s = k, wall_s
        waited = wall_s - st.wait_since_wall_s
        if waited > self.params.timeout_s:
            st.engaged = False
            self.timeouts.append(GateTimeout(Stage.CONTROLLER, -1, waited, t_s))
            return None
        wake = st.wait_since_wall_s + self.params.timeout_s
        if next_step_wall_s is not None:
            if wall_s >= next_step_wall_s:
                if self._late_k != (Stage.CONTROLLER, k):
                    self._late_k = (Stage.CONTROLLER, k)
                    self.controller_late += 1
                return None
            wake = min(wake, next_step_wall_s)
        return Hold(Stage.CONTROLLER, -1, due, waited, wake)

    def _check_frames(self, t_s: float, wall_s: float, next_step_wall_s: float | None) -> Hold | None:
        if self.schedule is None:
            return None
        camera = self.stages[Stage.CAMERA]
        for stage in (Stage.CAMERA, Stage.PERCEPTION):
            st = self.stages[stage]
            if not st.engaged:
                continue
            # A frame whose due time the clock left behind (before the gate engaged, or after a timeout) is given
            # up, as CameraFrames gives it up: waiting for it would wait for a frame that will never come.
            k = max(st.last_k + 1, self.schedule.first_not_passed(self._t_prev_s))
            if stage is Stage.PERCEPTION and k > camera.last_k:
                continue   # perception cannot process what the camera has not delivered (the camera's hold covers it)
            due = self.schedule.due_s(k)
            if t_s < due - TOL_S:
                continue
            if st.wait_k != k:
                st.wait_k, st.wait_since_wall_s = k, wall_s
            waited = wall_s - st.wait_since_wall_s
            if waited > self.params.timeout_s:
                st.engaged = False
                self.timeouts.append(GateTimeout(stage, k, waited, t_s))
                continue
            wake = st.wait_since_wall_s + self.params.timeout_s
            if next_step_wall_s is not None:
                if wall_s >= next_step_wall_s:
                    if self._late_k != (stage, k):
                        self._late_k = (stage, k)
                        self.late += 1
                    continue
                wake = min(wake, next_step_wall_s)
            return Hold(stage, k, due, waited, wake)
        return None

    def pop_timeouts(self) -> list[GateTimeout]:
        out, self.timeouts = self.timeouts, []
        return out
