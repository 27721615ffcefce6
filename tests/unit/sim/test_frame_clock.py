"""The causal frame clock: the camera's schedule, which frame it renders with what, and robot_sim's gate.

Hand-computed timelines, then a lockstep model of robot_sim + sim_camera on an explicit wall clock
(render and step costs drawn by Hypothesis) that checks the issue's promises: every image is rendered for
the sim time it claims, stamped k / rate, every frame is delivered before the clock passes its due time,
and a dead camera costs one timeout, not the session.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_tool.sim.frame_clock import CameraFrames, ClockGate, FrameSchedule, GateParams, Stage

DT = 0.01   # robot_sim's control period


def q_at(t: float) -> np.ndarray:
    """A joint state that names its own time, so a render's input time can be read back."""
    return np.full(6, t)


def feed(frames: CameraFrames, t0: float, t1: float, dt: float = DT) -> None:
    for i in range(int(round(t0 / dt)), int(round(t1 / dt)) + 1):
        t = i * dt if i % 3 else sum([dt] * i)   # some ticks as float sums, as robot_sim's clock is
        frames.add_joints(t, q_at(t))


def test_schedule_times_and_validation() -> None:
    s = FrameSchedule(5.0, latency_frames=1)
    assert s.period_s == pytest.approx(0.2)
    assert s.exposure_ns(3) == 600_000_000 and s.exposure_ns(7) == 1_400_000_000
    assert s.due_s(3) == pytest.approx(0.8)
    assert s.last_exposed(0.6 - 1e-9) == 3 and s.last_exposed(0.599) == 2 and s.last_exposed(-0.1) == -1
    assert s.divides(0.01) and not FrameSchedule(3.0).divides(0.01) and FrameSchedule(25.0).divides(0.01)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="rate_hz"):
            FrameSchedule(bad)
    with pytest.raises(ValueError, match="latency_frames"):
        FrameSchedule(5.0, latency_frames=-1)
    with pytest.raises(ValueError, match="timeout_s"):
        GateParams(timeout_s=0.0)


def test_camera_renders_the_joint_state_of_the_exposure_not_the_newest() -> None:
    cam = CameraFrames(FrameSchedule(5.0, latency_frames=1))
    feed(cam, 0.0, 0.15)
    req = cam.next_frame()
    assert req is not None and req.k == 0 and req.stamp_ns == 0 and req.q_rad[0] == 0.0
    cam.delivered(0)
    assert cam.next_frame() is None, "frame 1 (0.2 s) not exposed yet"
    feed(cam, 0.16, 0.37)            # the clock ran on while frame 0 rendered
    req = cam.next_frame()
    assert req is not None and req.k == 1 and req.stamp_ns == 200_000_000
    assert req.q_rad[0] == pytest.approx(0.2), "rendered at its exposure, though 0.37 s is newer"
    assert req.skipped == 0


def test_camera_gives_up_frames_whose_due_time_has_passed() -> None:
    cam = CameraFrames(FrameSchedule(5.0, latency_frames=1))
    feed(cam, 0.0, 0.05)
    cam.delivered(cam.next_frame().k)  # type: ignore[union-attr]
    feed(cam, 0.06, 0.75)            # no gate: the clock ran past frame 1's and 2's due times (0.4, 0.6)
    req = cam.next_frame()
    assert req is not None and (req.k, req.skipped) == (3, 2) and req.q_rad[0] == pytest.approx(0.6)
    latency0 = CameraFrames(FrameSchedule(5.0, latency_frames=0))
    feed(latency0, 0.0, 0.20)
    req = latency0.next_frame()
    assert req is not None and req.k == 1, "with no latency frame 0 was due at 0.0: the clock has left it"
    latency0.add_joints(0.21, q_at(0.21))
    req = latency0.next_frame()
    assert req is None, "frame 1 was due at 0.2 and the clock has left it too: wait for frame 2"


def test_camera_starting_mid_session_waits_for_a_frame_its_history_covers() -> None:
    cam = CameraFrames(FrameSchedule(5.0))
    feed(cam, 3.45, 3.50)
    assert cam.next_frame() is None, "3.4 s is before its first joint state: 3.6 s is the first frame"
    feed(cam, 3.51, 3.60)
    req = cam.next_frame()
    assert req is not None and req.k == 18 and req.stamp_ns == 3_600_000_000


def test_off_grid_rate_renders_and_stamps_the_first_tick_after_the_exposure() -> None:
    cam = CameraFrames(FrameSchedule(3.0))
    feed(cam, 0.0, 0.30)
    cam.delivered(cam.next_frame().k)  # type: ignore[union-attr]
    feed(cam, 0.31, 0.40)
    req = cam.next_frame()
    assert req is not None and req.k == 1
    assert req.t_s == pytest.approx(0.34) and req.q_rad[0] == pytest.approx(0.34)
    assert req.stamp_ns == 340_000_000, "the stamp is the content's time, not 1/3 s"


def test_skeleton_is_the_newest_one_not_after_the_exposure_and_not_too_old() -> None:
    cam = CameraFrames(FrameSchedule(5.0), skeleton_timeout_s=0.5)
    hand = {t: np.array([t, 0.0, 0.0]) for t in (0.10, 0.19, 0.21)}
    for t, h in hand.items():
        cam.add_human(t, h, None)
    feed(cam, 0.0, 0.25)
    cam.delivered(0)
    req = cam.next_frame()
    assert req is not None and req.k == 1 and req.hand_xyz is not None
    assert req.hand_xyz[0] == pytest.approx(0.19), "0.21 s is after the exposure at 0.2 s"
    late = CameraFrames(FrameSchedule(5.0), skeleton_timeout_s=0.5)
    late.add_human(0.05, hand[0.10], None)
    feed(late, 0.0, 0.79)
    late.delivered(2)
    req = late.next_frame()
    assert req is not None and req.k == 3 and req.hand_xyz is None, "0.55 s older than the exposure at 0.6 s: no human drawn"


def test_wp_poses_are_the_newest_not_after_the_exposure_and_a_wp_at_rest_is_kept_for_ever() -> None:
    cam = CameraFrames(FrameSchedule(5.0), history_s=5.0)
    assert cam.next_frame() is None
    feed(cam, 0.0, 0.05)
    req = cam.next_frame()
    assert req is not None and req.k == 0 and req.wp_poses is None   # nothing received: the world as built
    quat = np.array([[0.0, 0.0, 0.0, 1.0]])
    for t in (0.0, 0.19, 0.20, 0.21):   # the latched start pose, then a move's ticks (x names the time)
        cam.add_workpieces(t, np.array([[t, 0.0, 0.0]]), quat)
    feed(cam, 0.06, 0.25)
    cam.delivered(0)
    req = cam.next_frame()
    assert req is not None and req.k == 1 and req.wp_poses is not None
    assert req.wp_poses[0][0, 0] == pytest.approx(0.20), "0.21 s is after the exposure at 0.2 s"
    # At rest since 0.21 s: 10 s later (beyond history_s) the last pose is still the one drawn.
    feed(cam, 0.26, 10.25)
    cam.delivered(50)
    req = cam.next_frame()
    assert req is not None and req.k == 51 and req.wp_poses is not None and req.wp_poses[0][0, 0] == pytest.approx(0.21)


def test_gate_waits_only_for_a_camera_that_has_announced_itself() -> None:
    gate = ClockGate(GateParams(timeout_s=2.0))
    assert gate.check(10.0, 0.0) is None, "no camera report yet: no schedule, no wait"
    s = FrameSchedule(5.0, latency_frames=1)
    assert gate.camera_done(0.4, s) is True       # frame 2 delivered: engaged
    assert gate.check(0.79, 1.0) is None, "frame 3 is exposed at 0.6 and due one period later"
    hold = gate.check(0.8, 1.0)
    assert hold is not None and (hold.stage, hold.k) == (Stage.CAMERA, 3) and hold.due_s == pytest.approx(0.8)
    assert gate.camera_done(0.6, s) is False
    assert gate.check(0.8, 1.1) is None
    assert gate.check(0.8 + DT, 1.1) is None and gate.check(1.0, 1.1) is not None


def test_gate_with_no_latency_holds_at_the_exposure_itself() -> None:
    gate = ClockGate(GateParams())
    s = FrameSchedule(5.0, latency_frames=0)
    gate.camera_done(0.0, s)
    assert gate.check(0.19, 0.0) is None
    assert gate.check(0.2 - 1e-12, 0.0) is not None, "float sums of 10 ms steps hold too"


def test_gate_times_out_warns_once_and_resumes_when_the_camera_reports_again() -> None:
    gate = ClockGate(GateParams(timeout_s=2.0))
    s = FrameSchedule(5.0)
    gate.camera_done(0.0, s)
    assert gate.check(0.4, 10.0) is not None
    assert gate.check(0.4, 11.9) is not None and gate.pop_timeouts() == []
    assert gate.check(0.4, 12.1) is None
    (timeout,) = gate.pop_timeouts()
    assert (timeout.stage, timeout.k) == (Stage.CAMERA, 1) and timeout.waited_wall_s == pytest.approx(2.1)
    assert gate.check(5.0, 13.0) is None and gate.pop_timeouts() == [], "runs without the camera, no more warnings"
    assert gate.camera_done(5.2, s) is True, "a respawned camera's first frame re-engages the gate"
    assert gate.check(5.4, 20.0) is None
    assert gate.check(5.6, 20.0) is not None
    assert gate.check(5.6, 21.9) is not None, "a new hold starts its own timeout"


def test_gate_waits_for_perception_only_when_asked_and_only_on_delivered_frames() -> None:
    s = FrameSchedule(5.0)
    off = ClockGate(GateParams())
    off.camera_done(0.0, s)
    assert off.perception_done(0.0) is False
    off.camera_done(0.2, s)
    assert off.check(0.4, 0.0) is None
    gate = ClockGate(GateParams(wait_for_perception=True, timeout_s=1.0))
    gate.camera_done(0.0, s)
    assert gate.perception_done(0.0) is True
    gate.camera_done(0.2, s)
    hold = gate.check(0.4, 0.0)
    assert hold is not None and (hold.stage, hold.k) == (Stage.PERCEPTION, 1)
    gate.perception_done(0.2)
    assert gate.check(0.4, 0.1) is None
    hold = gate.check(0.6, 0.2)
    assert hold is not None and hold.stage is Stage.CAMERA, "frame 2 not delivered: the camera is waited for first"
    assert gate.check(0.6, 1.3) is None                  # the camera times out ...
    assert gate.check(0.6, 1.3) is None, "... and perception is not waited for on a frame never delivered"
    assert [t.stage for t in gate.pop_timeouts()] == [Stage.CAMERA]


def test_a_new_camera_schedule_restarts_the_frame_numbers() -> None:
    gate = ClockGate(GateParams())
    gate.camera_done(1.0, FrameSchedule(5.0))
    gate.camera_done(1.0, FrameSchedule(2.0))
    assert gate.check(1.99, 0.0) is None, "2 Hz: frame 2 delivered, frame 3 exposed at 1.5, due at 2.0"
    assert gate.check(2.0, 0.0) is not None


# --- lockstep model of robot_sim + sim_camera on an explicit wall clock --------------------------------------


@dataclass
class Delivery:
    k: int
    stamp_ns: int
    content_t: float
    clock_at_delivery: float


@dataclass
class Station:
    """robot_sim steps (step_wall_s each) and holds on the gate; sim_camera renders one frame at a time
    (render_wall_s each) from what robot_sim published; the camera dies at ``camera_dies_at`` sim s and is
    back (a respawn) ``dead_wall_s`` later."""

    schedule: FrameSchedule
    step_wall_s: float
    render_wall_s: float
    timeout_s: float = 1.0
    camera_dies_at: float = float("inf")
    dead_wall_s: float = 0.0
    deliveries: list[Delivery] = field(default_factory=list)
    timeouts: list[float] = field(default_factory=list)

    def run(self, sim_s: float) -> None:
        gate = ClockGate(GateParams(timeout_s=self.timeout_s))
        cam = CameraFrames(self.schedule)
        wall, n = 0.0, 0
        rendering: tuple[float, object] | None = None   # (wall time it finishes, request)
        dead_until = -1.0
        t = 0.0
        cam.add_joints(t, q_at(t))
        while t < sim_s:
            if rendering is not None and rendering[0] <= wall:
                req = rendering[1]
                self.deliveries.append(Delivery(req.k, req.stamp_ns, req.t_s, t))  # type: ignore[attr-defined]
                cam.delivered(req.k)  # type: ignore[attr-defined]
                gate.camera_done(req.stamp_ns * 1e-9, self.schedule)  # type: ignore[attr-defined]
                rendering = None
            if t >= self.camera_dies_at and dead_until < 0:
                dead_until = wall + self.dead_wall_s
                rendering = None
                cam = CameraFrames(self.schedule)   # the respawned process starts with no history
            alive = wall >= dead_until
            if alive and rendering is None:
                req = cam.next_frame()
                if req is not None:
                    rendering = (wall + self.render_wall_s, req)
            hold = gate.check(t, wall)
            self.timeouts += [t for _ in gate.pop_timeouts()]
            if hold is None:
                n += 1
                t = n * DT if n % 2 else t + DT
                wall += self.step_wall_s
                if alive:
                    cam.add_joints(t, q_at(t))
            else:
                wall = rendering[0] if rendering is not None else wall + 0.05


@settings(max_examples=40, deadline=None)
@given(rate=st.sampled_from([1.0, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 20.0, 25.0, 30.0]), latency=st.integers(0, 2),
       render=st.floats(0.001, 0.5), step=st.floats(5e-4, 5e-3))
def test_as_fast_as_possible_every_frame_is_delivered_on_time_for_its_stamp(rate, latency, render, step) -> None:
    s = FrameSchedule(rate, latency_frames=latency)
    station = Station(s, step_wall_s=step, render_wall_s=render, timeout_s=10.0)
    station.run(render / step * DT + 10.0)   # the first frame renders while the gate does not know the camera
    d = station.deliveries
    assert d and not station.timeouts
    # Before its first frame the camera is unknown to the gate; from then on no frame is skipped.
    ks = [x.k for x in d[1:]]
    assert ks == list(range(ks[0], ks[0] + len(ks))), "no frame skipped once the gate knows the camera"
    c0 = d[0].clock_at_delivery
    assert ks[0] <= max(d[0].k + 1, math.ceil(c0 * rate - latency - 1e-6)), "the first frame not yet due"
    for i, x in enumerate(d):
        if s.divides(DT):
            assert x.stamp_ns == round(x.k * 1e9 / rate), "stamped k / rate exactly"
            assert x.content_t == pytest.approx(x.k / rate, abs=1e-9), "rendered for the time it claims"
        else:   # off the control grid: the first tick after t_k, stamped with its own time
            assert x.k / rate - 1e-9 <= x.content_t < x.k / rate + DT
            assert x.stamp_ns == round(x.content_t * 1e9)
        # Delivered before the clock passed its due time (off the grid: held at the first tick after it).
        assert i == 0 or x.clock_at_delivery <= s.due_s(x.k) + (1e-9 if s.divides(DT) else DT)
    per_second = [sum(1 for x in d if int(x.k / rate + 1e-9) == sec) for sec in range(int(c0) + 2, int(c0) + 5)]
    assert per_second == [int(rate)] * 3, "the rate asked is the rate delivered"


def test_a_camera_that_keeps_up_is_never_waited_for() -> None:
    # Real time (one wall second per sim second) with a render shorter than the latency: no hold, ever.
    gate = ClockGate(GateParams())
    s = FrameSchedule(5.0)
    cam = CameraFrames(s)
    render = 0.19
    finish: list[tuple[float, int, int]] = []
    for n in range(0, 1001):
        t = n * DT
        wall = t
        cam.add_joints(t, q_at(t))
        while finish and finish[0][0] <= wall:
            _, k, ns = finish.pop(0)
            cam.delivered(k)
            gate.camera_done(ns * 1e-9, s)
        if not finish:
            req = cam.next_frame()
            if req is not None and (not cam.last_k >= req.k):
                finish.append((wall + render, req.k, req.stamp_ns))
        assert gate.check(t, wall) is None, t


def test_a_dead_camera_costs_one_timeout_and_the_respawned_one_is_gated_again() -> None:
    s = FrameSchedule(5.0)
    station = Station(s, step_wall_s=1e-3, render_wall_s=0.15, timeout_s=1.0, camera_dies_at=2.0, dead_wall_s=1.3)
    station.run(8.0)
    assert len(station.timeouts) == 1 and 2.0 <= station.timeouts[0] <= 2.0 + 2 * s.period_s
    after = [x for x in station.deliveries if x.k / 5.0 > station.timeouts[0]]
    assert len(after) >= 5, "the respawned camera delivers again"
    ks = [x.k for x in after[1:]]
    assert ks == list(range(ks[0], ks[0] + len(ks))), "and is waited for again: no frame skipped"
    assert all(x.clock_at_delivery <= s.due_s(x.k) + 1e-9 for x in after[1:])


def test_paced_to_real_time_the_gate_only_uses_the_sleep_before_the_next_step() -> None:
    gate = ClockGate(GateParams(timeout_s=5.0))
    s = FrameSchedule(5.0)
    gate.camera_done(0.0, s)
    hold = gate.check(0.4, 10.0, next_step_wall_s=10.008)
    assert hold is not None and hold.wake_wall_s == pytest.approx(10.008), "wake when the next step is due"
    assert gate.check(0.4, 10.008, next_step_wall_s=10.008) is None, "real time first: frame 1 is let go"
    assert gate.check(0.4, 10.009, next_step_wall_s=10.008) is None
    assert gate.late == 1 and gate.pop_timeouts() == [], "counted once, and no timeout: the camera stays engaged"
    assert gate.check(0.41, 10.01, next_step_wall_s=10.02) is None, "frame 1 is gone; frame 2 is due at 0.6"
    gate.camera_done(0.2, s)                       # ... delivered late after all
    hold = gate.check(0.6, 10.2, next_step_wall_s=10.21)
    assert hold is not None and hold.k == 2
    assert gate.check(0.6, 10.2, next_step_wall_s=None) is not None, "as fast as possible: hold until the timeout"
    assert gate.check(0.6, 16.0) is None and len(gate.pop_timeouts()) == 1


def test_camera_rendering_late_at_real_time_skips_to_the_next_frame_still_due() -> None:
    # Real time, renders of 0.3 s wall = 0.3 s sim: every other frame is let go, none is rendered late twice.
    gate = ClockGate(GateParams())
    s = FrameSchedule(5.0)
    cam = CameraFrames(s)
    busy_until, current, delivered = -1.0, None, []
    for n in range(0, 401):
        t = n * DT
        cam.add_joints(t, q_at(t))
        if current is not None and busy_until <= t:
            delivered.append(current.k)
            cam.delivered(current.k)
            gate.camera_done(current.stamp_ns * 1e-9, s)
            current = None
        if current is None:
            current = cam.next_frame()
            busy_until = t + 0.3
        hold = gate.check(t, t, next_step_wall_s=t + DT)
        if hold is not None:   # robot_sim sleeps until its next step is due, then checks again: let go
            assert hold.wake_wall_s <= t + DT
            assert gate.check(t, t + DT, next_step_wall_s=t + DT) is None
    assert len(delivered) >= 12 and len(set(delivered)) == len(delivered)
    assert all(b - a in (1, 2) for a, b in zip(delivered, delivered[1:], strict=False))
    assert gate.late > 0


# --- the controller stage ---------------------------------------------------------------------------------


def test_controller_stage_is_off_unless_a_lag_is_set_and_a_bad_lag_is_refused() -> None:
    gate = ClockGate(GateParams())
    assert gate.controller_done(0.0) is False
    assert gate.check(10.0, 0.0) is None, "lag 0: the controller is never waited for"
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="controller_lag_s"):
            GateParams(controller_lag_s=bad)


def test_controller_stage_holds_once_the_newest_twist_lags_by_more_than_the_lag_without_a_camera() -> None:
    gate = ClockGate(GateParams(timeout_s=2.0, controller_lag_s=0.03))
    assert gate.check(1.0, 0.0) is None, "no twist yet: not engaged"
    assert gate.controller_done(1.0) is True
    assert gate.controller_done(1.01) is False, "already engaged"
    assert gate.check(1.03, 0.0) is None and gate.check(1.04, 0.0) is None, "1.01 + 0.03: the clock may reach 1.04"
    hold = gate.check(1.05, 0.1)
    assert hold is not None and hold.stage is Stage.CONTROLLER and hold.k == -1
    assert hold.due_s == pytest.approx(1.04) and hold.wake_wall_s == pytest.approx(2.1)
    assert gate.controller_done(math.nan) is False and gate.check(1.05, 0.2) is not None, "a NaN stamp is no twist"
    gate.controller_done(1.02)
    assert gate.check(1.05, 0.3) is None, "a newer twist lets the clock on"
    gate.controller_done(0.5)
    assert gate.check(1.05, 0.4) is None, "an older stamp (a late message) never moves the newest back"


def test_controller_timeout_counts_from_its_last_progress_and_a_new_twist_re_engages() -> None:
    gate = ClockGate(GateParams(timeout_s=2.0, controller_lag_s=0.03))
    gate.controller_done(1.0)
    assert gate.check(1.1, 10.0) is not None
    gate.controller_done(1.02)                     # progress, still lagging: waited for afresh
    assert gate.check(1.1, 11.5) is not None
    assert gate.check(1.1, 13.4) is not None and gate.pop_timeouts() == [], "1.9 s since the progress at 11.5"
    assert gate.check(1.1, 13.6) is None
    (out,) = gate.pop_timeouts()
    assert (out.stage, out.k, out.t_s) == (Stage.CONTROLLER, -1, 1.1) and out.waited_wall_s == pytest.approx(2.1)
    assert gate.check(9.0, 14.0) is None and gate.pop_timeouts() == [], "runs without it, warned once"
    assert gate.controller_done(9.0) is True, "a respawned controller's first twist re-engages the stage"
    assert gate.check(9.03, 15.0) is None and gate.check(9.04, 15.0) is not None


def test_controller_paced_to_real_time_waits_only_for_the_sleep_before_the_next_step() -> None:
    gate = ClockGate(GateParams(timeout_s=5.0, controller_lag_s=0.03))
    gate.controller_done(1.0)
    hold = gate.check(1.05, 10.0, next_step_wall_s=10.008)
    assert hold is not None and hold.wake_wall_s == pytest.approx(10.008)
    assert gate.check(1.05, 10.008, next_step_wall_s=10.008) is None, "real time first"
    assert gate.check(1.06, 10.009, next_step_wall_s=10.018) is not None
    assert gate.check(1.06, 10.018, next_step_wall_s=10.018) is None
    assert gate.controller_late == 1 and gate.pop_timeouts() == [], "one late stamp counted once, no timeout"
    gate.controller_done(1.05)
    assert gate.check(1.07, 10.02, next_step_wall_s=10.028) is None


def test_camera_frames_are_waited_for_before_the_controller() -> None:
    gate = ClockGate(GateParams(timeout_s=1.0, controller_lag_s=0.03))
    s = FrameSchedule(5.0)
    gate.camera_done(0.0, s)
    gate.controller_done(0.3)
    hold = gate.check(0.4, 0.0)
    assert hold is not None and hold.stage is Stage.CAMERA, "frame 1 due at 0.4 and the twist lagging: camera first"
    gate.camera_done(0.2, s)
    hold = gate.check(0.4, 0.1)
    assert hold is not None and hold.stage is Stage.CONTROLLER


@dataclass
class ControlledArm:
    """robot_sim (step_wall_s per step) publishing the state, and a controller that answers each state in turn
    after a compute delay drawn per state; its twist is stamped with the time of the state it answers. Records,
    at every step the clock takes once the controller has answered, how far the new clock is ahead of the
    newest answered state."""

    step_wall_s: float
    delays_wall_s: list[float]
    lag_s: float
    timeout_s: float = 1.0
    ahead_s: list[float] = field(default_factory=list)
    timeouts: int = 0

    def run(self, n_steps: int) -> None:
        gate = ClockGate(GateParams(timeout_s=self.timeout_s, controller_lag_s=self.lag_s))
        wall, t, n = 0.0, 0.0, 0
        queue: list[tuple[float, float]] = [(self.delays_wall_s[0], 0.0)]   # (wall done, state time), in order
        busy_until = self.delays_wall_s[0]
        newest = -math.inf
        while n < n_steps:
            while queue and queue[0][0] <= wall:
                newest = queue.pop(0)[1]
                gate.controller_done(newest)
            hold = gate.check(t, wall)
            self.timeouts += len(gate.pop_timeouts())
            if hold is None:
                n += 1
                t = n * DT
                if newest > -math.inf:
                    self.ahead_s.append(t - newest)
                wall += self.step_wall_s
                busy_until = max(busy_until, wall) + self.delays_wall_s[n % len(self.delays_wall_s)]
                queue.append((busy_until, t))
            else:
                wall = queue[0][0] if queue else wall + 0.05


@settings(max_examples=30, deadline=None)
@given(step=st.floats(2e-4, 2e-3), delays=st.lists(st.floats(1e-4, 0.05), min_size=1, max_size=20),
       lag=st.sampled_from([0.01, 0.02, 0.03, 0.1]))
def test_as_fast_as_possible_the_clock_never_runs_more_than_the_lag_ahead_of_the_controller(step, delays, lag) -> None:
    arm = ControlledArm(step, delays, lag, timeout_s=10.0)
    arm.run(600)   # up to 250 steps before the first answer (0.05 s / 0.2 ms): the stage engages on it
    assert arm.timeouts == 0 and len(arm.ahead_s) >= 300
    assert max(arm.ahead_s) <= lag + DT + 1e-9, "each step ends at most one step past the newest answer + lag"


def test_without_the_controller_stage_a_slow_controller_falls_behind_the_clock() -> None:
    """The model's control case: the same kind of slow controller, the stage off, falls behind without bound."""
    arm = ControlledArm(5e-4, [0.004], lag_s=0.0)
    arm.run(400)
    assert max(arm.ahead_s) > 1.0
