"""The whole station in one process, stepped in lockstep: participant -> tracker -> ToolCore (algorithm
1) or the Algorithm 2 baseline (no tracking: the participant's announced completions) -> RobotAction (pybullet
JACO2, photo task), 100 Hz of sim time, no ROS, deterministic for a seed. The study's measures
(hrc_tool.experiment.measures) come with each result, defined as session_monitor's.

WP inputs: with ``camera`` (``LockstepCameraParams``) the world camera is rendered at its rate and
perception's own rules turn the tags into the WP poses and photo goal poses the controller gets, after
the live path's latency, and the participant waits for the controller to be ready as on the live
station (``wait_for_tool``); without it the WP poses are the scene's, as the oracle publishes them,
from t = 0. What the live graph adds and this does not: the transport delays between nodes. It runs the
controllers' exact cores, so it is the fast path for experiments and for reproducing a live session.
"""

from __future__ import annotations

import copy
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrc_common.geometry import FloatArray, matrix_to_quat
from hrc_common.scene import Scene
from hrc_tool.baseline.fixed_order import BaselineCore, BaselineInputs, BaselineOut, BaselineParams
from hrc_tool.experiment.lockstep_camera import CameraStats, LockstepCamera, LockstepCameraParams
from hrc_tool.experiment.measures import HUMAN_EVENTS, MeasureParams, Timeline, TrialMeasures, closest_hand
from hrc_tool.experiment.safety_measures import SafetyStats
from hrc_tool.experiment.session_log import SessionLog, SessionSummary
from hrc_tool.human.participant_params import ParticipantPopulation
from hrc_tool.human.population import make_participant, participant_scene
from hrc_tool.human.skeleton import TRACKER_RATE_HZ, nearest_hand_and_elbow
from hrc_tool.human.tracking import track_frame
from hrc_tool.robot.goal_poses import GoalPoseParams, candidate_arrays, scene_goal_poses
from hrc_tool.safety.ssm import SafetyMonitor, SsmParams, holds_arm
from hrc_tool.sim.arm import ArmParams
from hrc_tool.sim.photo_task import PhotoParams
from hrc_tool.sim.robot_action import RobotAction
from hrc_tool.sim.world import StationWorld
from hrc_tool.tool.core import ToolCore, ToolInputs, ToolOutputs, ToolParams

TOOL, BASELINE = 1, 2   # the paper's Algorithm 1 (the tool) and Algorithm 2 (the baseline)


@dataclass
class LockstepResult:
    completed: bool
    end_s: float
    robot_done: list[tuple[int, float]]          # (WP, sim time) of each goal_done
    human_events: list[tuple[float, str, int]]   # (time, kind, WP)
    summary: SessionSummary | None               # always set (an unfinished session: as of end_s, complete false)
    last: ToolOutputs | BaselineOut | None = None
    stalls: list[tuple[float, str]] = field(default_factory=list)   # (time, report) of each stalled constraint
    camera: CameraStats | None = None         # with a lockstep camera: frames, publications, costs
    costs: dict[str, tuple[int, float]] = field(default_factory=dict)   # core -> (calls, wall s), for benchmarks
    start_s: float = 0.0                      # sim time the participant started (the controller ready, if waited for)
    # every trace_every_s: t, possible goals, stop, twist status reason, twist target, EE xyz, twist, joints
    trace: list[tuple[float, tuple[int, ...], bool, str, int, FloatArray, FloatArray, FloatArray]] = field(default_factory=list)
    algorithm: int = TOOL
    violations: int = 0   # the controller's own count (tool: goal_done under a robot constraint; baseline: before the announcement)
    timeline: Timeline | None = None   # the samples behind the measures (EE, true and tracked hand), for distributions
    safety: SafetyStats | None = None  # the safety layer's record (with SSM off: the arm's speeds and distances only)

    @property
    def measures(self) -> TrialMeasures:
        assert self.summary is not None
        return self.summary.measures


@dataclass(frozen=True)
class _Command:
    twist: FloatArray
    stop: bool
    possible: tuple[int, ...]
    reason: str
    target_wp: int
    new_stalled: tuple[str, ...]
    violations: int
    waiting: str = ""     # the input the controller still lacks ('' = ready)


class _ToolDriver:
    def __init__(self, params: ToolParams) -> None:
        self.core = ToolCore(params)
        self.last: ToolOutputs | None = None

    def step(self, t: float, inputs: ToolInputs) -> _Command:
        out = self.core.step(t, inputs)
        self.last = out
        assert out.goals is not None
        return _Command(out.twist.twist, out.stop.stop, out.goals.possible, out.twist.reason, out.twist.target_wp,
                        out.goals.new_stalled, out.goals.violations, out.twist.waiting)


class _BaselineDriver:
    """Algorithm 2: no hand samples; the participant's completed tasks as announced (human/task_done)."""

    def __init__(self, params: BaselineParams) -> None:
        self.core = BaselineCore(params)
        self.last: BaselineOut | None = None

    def step(self, t: float, inputs: ToolInputs) -> _Command:
        out = self.core.step(t, BaselineInputs(goal_poses=inputs.goal_poses, constraints=inputs.constraints,
                                               goal_done=inputs.goal_done, task_done=inputs.task_done,
                                               ee_pose=inputs.ee_pose))
        self.last = out
        return _Command(out.twist, out.stop, out.possible, out.reason, out.target_wp, (), out.violations, out.waiting)


def run_station_lockstep(scene: Scene, seed: int, T_base_tracker: FloatArray, tool: ToolParams | None = None,
                         max_duration_s: float = 300.0, population: ParticipantPopulation | None = None,
                         trace_every_s: float = 0.0, cache_dir: Path | None = None,
                         goal_params: GoalPoseParams | None = None, rate_hz: float = TRACKER_RATE_HZ,
                         algorithm: int = TOOL, baseline: BaselineParams | None = None,
                         measure_params: MeasureParams | None = None, camera: LockstepCameraParams | None = None,
                         nominal_scene: Scene | None = None, wait_for_tool: bool | None = None,
                         progress: Callable[[float, int, int], None] | None = None,
                         safety: SsmParams | None = None, safety_stats: bool | None = None) -> LockstepResult:
    """One session of the participant ``seed`` on ``scene`` (already randomised if wanted), its tracker at
    ``rate_hz``, with ``algorithm`` 1 (the tool, ``tool`` params) or 2 (the Algorithm 2 baseline, ``baseline``
    params). Frames a hard participant holds (bursts) reach the tool in one clump with their capture stamps, as
    skeleton_playback delivers them. The result's ``measures`` are the study's (``measure_params``; the photo
    hold defaults to the robot action's). ``camera``: WP inputs from rendered images (``nominal_scene``: the
    scene file perception is configured with, for its nominal fallback); ``wait_for_tool`` (default: with a
    camera) holds the participant at home until the controller is ready. ``progress(t, human tasks completed,
    robot tasks done)`` is called once per second of sim time (a study runner's progress bar). ``safety``: the
    safety layer between the controller and the arm (speed and separation monitoring on the tracked
    skeleton, the photo guard), as the live station's safety node; None = none (as before it existed).
    ``safety_stats`` (default: with ``safety``): record the result's ``safety`` figures (arm speeds and
    distances to the noise-free forearms, a few forward kinematics per step)."""
    if algorithm not in (TOOL, BASELINE):
        raise ValueError(f"algorithm must be 1 (the tool) or 2 (the baseline), got {algorithm!r}")
    tool = tool or ToolParams()
    driver: _ToolDriver | _BaselineDriver = (_ToolDriver(tool) if algorithm == TOOL
                                             else _BaselineDriver(baseline or BaselineParams()))
    measure_params = measure_params or MeasureParams(photo_hold_s=PhotoParams().hold_s)
    tmp = None
    if cache_dir is None:
        tmp = tempfile.TemporaryDirectory()
        cache_dir = Path(tmp.name)
    world = StationWorld(scene, cache_dir)
    try:
        cam = None if camera is None else LockstepCamera(scene, world, camera, goal_params=goal_params,
                                                         nominal_scene=nominal_scene)
        wait = cam is not None if wait_for_tool is None else wait_for_tool
        result = _run(scene, seed, T_base_tracker, driver, max_duration_s, population, trace_every_s, world, goal_params,
                      rate_hz, measure_params, cam, wait, progress, safety,
                      safety is not None if safety_stats is None else safety_stats)
        result.algorithm = algorithm
        return result
    finally:
        world.close()
        if tmp is not None:
            tmp.cleanup()


def _run(scene: Scene, seed: int, T_base_tracker: FloatArray, driver: _ToolDriver | _BaselineDriver,
         max_duration_s: float, population: ParticipantPopulation | None, trace_every_s: float, world: StationWorld,
         goal_params: GoalPoseParams | None, rate_hz: float, measure_params: MeasureParams,
         cam: LockstepCamera | None = None, wait_for_tool: bool = False,
         progress: Callable[[float, int, int], None] | None = None,
         safety: SsmParams | None = None, safety_stats: bool = False) -> LockstepResult:
    monitor = None if safety is None else SafetyMonitor(safety)
    sstats = SafetyStats(safety or SsmParams()) if safety_stats else None
    action = RobotAction(world, ArmParams(), PhotoParams(hold_s=measure_params.photo_hold_s))
    pscene = participant_scene(scene, T_base_tracker)
    participant = make_participant(pscene, seed, population)
    goal_poses = [candidate_arrays(c) for c in scene_goal_poses(scene, goal_params)]
    log = SessionLog(scene.n_wp, 0.0, [w.name for w in scene.workpieces], [w.human_task for w in scene.workpieces],
                     [w.robot_task for w in scene.workpieces], scene.constraints().tolist(), measure_params)
    t, frame_dt = 0.0, 1.0 / rate_hz
    held: list[tuple[FloatArray, float | None]] = []
    # Frame times are frame0 + k * frame_dt, computed, not accumulated (as ParticipantSource does live): a sum
    # drifts, and a frame that lands on the other side of the participant's start delay shifts its session.
    frame0, k_frame = 0.0, 1
    next_frame = frame_dt
    T_ee = world.ee_pose()
    statics = ToolInputs(constraints=scene.constraints(), min_task_time_s=np.array([tt.min_s for tt in pscene.task_times]),
                         ee_pose=(T_ee[:3, 3], matrix_to_quat(T_ee[:3, :3])))
    if cam is None:
        statics.workpieces_xyz = scene.wp_positions()
        statics.workpieces_yaw = np.array([w.yaw_rad for w in scene.workpieces])
        statics.goal_poses = goal_poses
        if monitor is not None:
            monitor.set_workpieces(statics.workpieces_xyz, statics.workpieces_yaw)
    q_now = action.arm.q.copy()
    true_hand: FloatArray | None = None
    cmd = driver.step(t, statics)
    log.ee(t, T_ee[:3, 3], matrix_to_quat(T_ee[:3, :3]))
    # Until the controller is ready (wait_for_tool) the participant rests at home, as skeleton_playback
    # holds it: the tracker still sees that resting body, so the tool gets hand samples.
    rest = copy.deepcopy(participant).step(frame_dt)
    rest_joints, rest_hand = track_frame(rest.frame, T_base_tracker)
    started = not wait_for_tool
    start_s = 0.0
    truth = rest.true_joints_xyz
    n_part, s_part, n_steps, s_ctrl, s_robot, s_safe = 0, 0.0, 0, 0.0, 0.0, 0.0
    robot_done: list[tuple[int, float]] = []
    human_events: list[tuple[float, str, int]] = []
    new_done: list[int] = []
    human_done_for_participant: list[int] = []
    task_done: list[int] = []
    human_finished = False
    trace = []
    stalls: list[tuple[float, str]] = []
    next_trace = next_progress = 0.0
    logged_goal_poses = None
    n_human_done = 0
    safety_held: bool | None = None
    while t < max_duration_s:
        hands: list[tuple[FloatArray, float | None]] = []
        extra = ToolInputs()
        if cam is not None:
            t_k = cam.due(t)
            if t_k is not None:
                cam.frame(t_k, *nearest_hand_and_elbow(truth))   # the noise-free joints: always finite
            wp_in = cam.ready(t)
            if wp_in is not None:
                extra = ToolInputs(workpieces_xyz=wp_in.xyz, workpieces_yaw=wp_in.yaw, goal_poses=wp_in.goal_poses)
                goal_poses = wp_in.goal_poses
                if monitor is not None:
                    monitor.set_workpieces(wp_in.xyz, wp_in.yaw)
        if not started and t + 1e-9 >= next_frame:
            if rest_hand is not None:
                hands.append((rest_hand.xyz_base, float(next_frame)))
            if monitor is not None:
                monitor.set_human(float(next_frame), rest_joints)
            k_frame += 1
            next_frame = frame0 + k_frame * frame_dt
        elif t + 1e-9 >= next_frame:
            w0 = time.perf_counter()
            step = participant.step(next_frame, human_done_for_participant, T_ee[:3, 3])
            n_part, s_part = n_part + 1, s_part + time.perf_counter() - w0
            truth = step.true_joints_xyz
            human_done_for_participant = []
            for e in step.events:
                human_events.append((e.time_s, str(e.kind), e.wp))
                if str(e.kind) in HUMAN_EVENTS:
                    log.human_event(e.time_s, str(e.kind), e.wp)
                if str(e.kind) == "task_completed":   # announced (human/task_done): Algorithm 2's only human input
                    task_done.append(e.wp)
                    n_human_done += 1
            tracked, hand = track_frame(step.frame, T_base_tracker)
            if monitor is not None and not (step.held and not step.finished):
                monitor.set_human(float(next_frame), tracked)
            log.body(t, truth)
            true_hand = closest_hand(step.true_joints_xyz)
            if true_hand is not None:
                log.hand(t, true_hand, truth=True)
            if hand is not None:
                (held if step.held and not step.finished else hands).append((hand.xyz_base, float(next_frame)))
                log.hand(t, hand.xyz_base)
            if hands and held:
                hands, held = held + hands, []
            human_finished = human_finished or step.finished
            k_frame += 1
            next_frame = frame0 + k_frame * frame_dt
        extra.hands, extra.goal_done, extra.task_done = hands, new_done, task_done
        extra.ee_pose = (T_ee[:3, 3], matrix_to_quat(T_ee[:3, :3]))
        extra.safety_held = safety_held
        w0 = time.perf_counter()
        cmd = driver.step(t, extra)
        n_steps, s_ctrl = n_steps + 1, s_ctrl + time.perf_counter() - w0
        new_done, task_done = [], []
        if not started and not cmd.waiting:
            started, start_s = True, t
            log.start_s = t             # as session_monitor with wait_for_ready: the session starts at the go
            frame0, k_frame = t, 1      # the participant's first frame: its clock (start delay) starts here
            next_frame = frame0 + frame_dt
        safe = None
        if monitor is None:
            action.set_command(t, cmd.twist)
        else:
            w0 = time.perf_counter()
            monitor.set_twist(t, cmd.twist)
            monitor.set_joints(t, q_now)
            safe = monitor.step(t)
            s_safe += time.perf_counter() - w0
            action.set_command(t, safe.twist)
            safety_held = holds_arm(safe.scale, safe.reason.value)   # the tool hears it next step, as over /safety/status
        stalls += [(t, why) for why in cmd.new_stalled]
        w0 = time.perf_counter()
        astep = action.step(t, cmd.stop, cmd.possible, goal_poses, () if safe is None else safe.blocked_wps)
        s_robot += time.perf_counter() - w0
        q_now = astep.q
        if sstats is not None:
            sstats.add(action.dt_s, astep.q, safe, truth if started else None, true_hand if started else None)
        log.robot_stop(t, cmd.stop)
        if goal_poses is not logged_goal_poses:
            log.goal_poses(goal_poses)
            logged_goal_poses = goal_poses
        # The causes of a still robot (measures.frozen_cause), as session_monitor gets them from the topics.
        log.status(t, possible=cmd.possible, twist_reason=cmd.reason, twist=cmd.twist,
                   safety_reason="" if safe is None else safe.reason.value, safety_scale=1.0 if safe is None else safe.scale,
                   blocked=() if safe is None else safe.blocked_wps)
        log.ee(astep.t_s, astep.ee_xyz, astep.ee_quat)
        log.arm(astep.t_s, astep.q)
        if trace_every_s > 0 and t >= next_trace:
            trace.append((t, cmd.possible, cmd.stop, cmd.reason, cmd.target_wp, T_ee[:3, 3].copy(), cmd.twist.copy(),
                          astep.q.copy()))
            next_trace += trace_every_s
        t = astep.t_s
        T_ee = astep.T_base_ee
        if astep.done_wp >= 0:
            robot_done.append((astep.done_wp, t))
            log.robot_goal_done(t, astep.done_wp)
            new_done.append(astep.done_wp)
            human_done_for_participant.append(astep.done_wp)
        if progress is not None and t >= next_progress:
            progress(t, n_human_done, len(robot_done))
            next_progress += 1.0
        if human_finished and len(robot_done) == scene.n_wp:
            break
    completed = human_finished and len(robot_done) == scene.n_wp
    if sstats is not None:
        sstats.photo_aborts = action.photo.aborted
    controller = "ToolCore.step" if isinstance(driver, _ToolDriver) else "BaselineCore.step"
    return LockstepResult(completed, t, robot_done, human_events, log.summary(t), driver.last, trace=trace, stalls=stalls,
                          violations=cmd.violations, camera=None if cam is None else cam.stats, start_s=start_s,
                          timeline=log.timeline(), safety=sstats,
                          costs={"participant.step": (n_part, s_part), controller: (n_steps, s_ctrl),
                                 "RobotAction.step": (n_steps, s_robot),
                                 **({"SafetyMonitor.step": (n_steps, s_safe)} if monitor is not None else {})})
