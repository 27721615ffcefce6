"""The lockstep station (participant -> tracker -> ToolCore -> pybullet JACO2): whole sessions without ROS."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common import validation
from hrc_tool.experiment.station_lockstep import run_station_lockstep
from hrc_tool.sim.layout import load_station_scene

CONFIG = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config"
TRACKER = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child


def test_a_table1_session_completes_with_one_photo_per_wp_and_the_constraints_honoured(tmp_path: Path) -> None:
    scene = load_station_scene(CONFIG / "scenes/table1.yaml", -1)
    r = run_station_lockstep(scene, 0, TRACKER, max_duration_s=200.0, trace_every_s=0.5, cache_dir=tmp_path)
    assert r.completed and r.summary is not None
    assert sorted(wp for wp, _ in r.robot_done) == [0, 1, 2, 3]
    human_done = {wp: t for t, kind, wp in r.human_events if kind == "task_completed"}
    human_start = {wp: t for t, kind, wp in r.human_events if kind == "task_started"}
    for wp, t in r.robot_done:
        code = scene.workpieces[wp].constraint
        if code == validation.ROBOT_CONSTRAINT:      # the robot only after the human has worked there for T_min
            assert t > human_start[wp] + scene.workpieces[wp].human_task_time.min_s
        if code == validation.HUMAN_CONSTRAINT:      # the human only after the robot's photo
            assert human_start[wp] > t
    # The robot never photographs a WP while the human works on it.
    for wp, t in r.robot_done:
        assert not (human_start[wp] < t < human_done[wp]), (wp, t)
    # While stopped the twist is zero, and the status says why whenever it is zero.
    for _t, _possible, stop, reason, target, _ee, twist, _q in r.trace:
        assert (not np.any(twist)) == bool(reason) == (target < 0)
        if stop:
            assert not np.any(twist)


def test_the_same_seed_gives_the_same_session(tmp_path: Path) -> None:
    scene = load_station_scene(CONFIG / "scenes/table1.yaml", 2)
    a = run_station_lockstep(scene, 3, TRACKER, max_duration_s=200.0, cache_dir=tmp_path / "a")
    b = run_station_lockstep(scene, 3, TRACKER, max_duration_s=200.0, cache_dir=tmp_path / "b")
    assert a.completed and a.robot_done == b.robot_done and a.human_events == b.human_events and a.end_s == b.end_s


def _constraints_honoured(scene, r) -> None:
    human_start = {wp: t for t, kind, wp in r.human_events if kind == "task_started"}
    for wp, t in r.robot_done:
        code = scene.workpieces[wp].constraint
        if code == validation.ROBOT_CONSTRAINT:
            assert t > human_start[wp] + scene.workpieces[wp].human_task_time.min_s, (wp, t)
        if code == validation.HUMAN_CONSTRAINT:
            assert human_start[wp] > t, (wp, t)


def test_hard_participant_sessions_complete_with_the_constraints_kept_and_no_false_stall(tmp_path: Path) -> None:
    """The short version of scripts/robustness_sessions: the hard participant (tracking gaps, bursts,
    working motion, real-shaped reaches) at 20 and 30 Hz on randomised Table 1 and row6 layouts."""
    from hrc_tool.human.population import hard_population

    for scene_name, seed, rate in (("table1", 0, 20.0), ("row6", 1, 30.0)):
        scene = load_station_scene(CONFIG / f"scenes/{scene_name}.yaml", seed)
        r = run_station_lockstep(scene, seed, TRACKER, max_duration_s=250.0, population=hard_population(),
                                 rate_hz=rate, cache_dir=tmp_path)
        assert r.completed, (scene_name, seed)
        assert r.last is not None and r.last.goals is not None and r.last.goals.violations == 0
        assert r.stalls == [], r.stalls
        _constraints_honoured(scene, r)


def test_the_paper_profile_completes_and_frees_each_robot_constraint_after_t_min_above_the_threshold(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """config/tool_paper.yaml (humpred.py's squared cost, Algorithm I's continuous timer) on Table 1: the session
    completes without violations, and every robot constraint is freed only after T_min of cycles in which the
    belief Algorithm I used had P(WP) > P^T, none held, with the human's reach to it started before that window (the
    belief may pass P^T before the hand arrives: Algorithm I counts from then)."""
    import yaml

    from hrc_tool.tool.core import GoalStep, ToolParams

    cycles: list[tuple[float, np.ndarray | None, str, tuple[int, ...]]] = []
    original = GoalStep.cycle

    def recorded(self: GoalStep, now: float):  # type: ignore[no-untyped-def]
        out = original(self, now)
        if out is not None:
            belief = None if self.belief.value is None else self.belief.value.copy()
            cycles.append((now, belief, out.held, out.freed))
        return out

    monkeypatch.setattr(GoalStep, "cycle", recorded)
    paper = ToolParams.from_config(yaml.safe_load((CONFIG / "tool_paper.yaml").read_text()))
    threshold = paper.goal.algorithm.probability_threshold
    scene = load_station_scene(CONFIG / "scenes/table1.yaml", -1)
    r = run_station_lockstep(scene, 0, TRACKER, paper, max_duration_s=200.0, cache_dir=tmp_path)
    assert r.completed and r.violations == 0 and r.stalls == []
    reach_start = {wp: t for t, kind, wp in r.human_events if kind == "reach_started"}
    robot_done = dict((wp, t) for wp, t in r.robot_done)
    freed_at = {wp: now for now, _, _, freed in cycles for wp in freed}
    robot_wps = [j for j, w in enumerate(scene.workpieces) if w.constraint == validation.ROBOT_CONSTRAINT]
    assert sorted(freed_at) == robot_wps
    for j in robot_wps:
        t_free, t_min = freed_at[j], scene.workpieces[j].human_task_time.min_s
        # The last cycle at which the timer could have (re)started: P(j) not above P^T, or the belief held.
        breaks = [now for now, belief, held, _ in cycles
                  if now < t_free and (held or belief is None or not belief[j] > threshold)]
        assert breaks and t_free - max(breaks) > t_min, (j, t_free, max(breaks))
        assert reach_start[j] <= t_free - t_min, (j, reach_start[j], t_free)
        assert robot_done[j] > t_free
    _constraints_honoured(scene, r)


def test_with_the_lockstep_camera_the_tool_gets_wp_poses_from_pixels_and_the_session_matches_the_oracle(tmp_path: Path) -> None:
    """WP inputs from rendered world-camera images through perception's pipeline: published once every
    tag is read (0.1 s latency after the first frame), within 3 mm of the layout; the participant waits
    for the tool. The same session with the scene's poses (oracle) and the same wait gives the same
    robot task times within one camera period (the only difference: sub-mm WP poses, 0.1 s later)."""
    from hrc_common.scene import load_scene
    from hrc_tool.experiment.lockstep_camera import LockstepCameraParams

    path = CONFIG / "scenes/table1.yaml"
    scene = load_station_scene(path, 1)
    cam = LockstepCameraParams(rate_hz=0.5)
    r = run_station_lockstep(scene, 1, TRACKER, max_duration_s=200.0, camera=cam, nominal_scene=load_scene(path),
                             cache_dir=tmp_path / "cam")
    assert r.completed and r.camera is not None and r.summary is not None
    assert r.camera.first_publication_s == 0.1 and r.camera.publications >= 1
    assert r.camera.frames == int(r.end_s * cam.rate_hz) + 1
    assert 0.1 - 1e-9 <= r.start_s <= 0.2   # the first step at which the tool had every input
    _constraints_honoured(scene, r)
    oracle = run_station_lockstep(scene, 1, TRACKER, max_duration_s=200.0, wait_for_tool=True, cache_dir=tmp_path / "o")
    assert oracle.completed and oracle.summary is not None and 0.0 < oracle.start_s < 0.1
    assert [wp for wp, _ in r.robot_done] == [wp for wp, _ in oracle.robot_done]
    for (_, t_cam), (_, t_oracle) in zip(r.robot_done, oracle.robot_done, strict=True):
        assert abs(t_cam - t_oracle) < 1.0 / cam.rate_hz, (r.robot_done, oracle.robot_done)
    assert abs(r.measures.robot_idle_pct - oracle.measures.robot_idle_pct) < 2.0


def test_table1_with_the_algorithm_2_baseline_completes_without_violations_or_same_wp_work(tmp_path: Path) -> None:
    """Algorithm 2 in lockstep: the fixed sequence (wp3 first, then scene order), each robot task after the
    announced completion of the human task it follows; the study's measures say 0 violations and no
    simultaneous work on one WP."""
    scene = load_station_scene(CONFIG / "scenes/table1.yaml", 1)
    r = run_station_lockstep(scene, 2, TRACKER, max_duration_s=200.0, algorithm=2, trace_every_s=0.5, cache_dir=tmp_path)
    assert r.completed and r.algorithm == 2 and r.violations == 0
    assert [wp for wp, _ in r.robot_done] == [2, 0, 1, 3]
    m = r.measures
    assert m.complete and m.precedence_violations == 0 and m.simultaneous_work == 0 and m.simultaneous_work_s == 0.0
    _constraints_honoured(scene, r)
    human_done = {wp: t for t, kind, wp in r.human_events if kind == "task_completed"}
    for wp, t in r.robot_done:
        if scene.workpieces[wp].constraint != validation.HUMAN_CONSTRAINT:
            assert t > human_done[wp], (wp, t)        # after the announcement, free WPs included
    assert 0.0 < m.robot_idle_pct < 100.0 and 0.0 < m.human_idle_pct < 100.0
    assert m.n_true_samples > 1000 and m.hand_ee_true_min_m is not None and m.hand_ee_true_min_m > 0.0
    for _t, _possible, stop, reason, target, _ee, twist, _q in r.trace:   # no stop; zero twist <=> a reason
        assert not stop and (not np.any(twist)) == bool(reason) == (target < 0)
        assert np.linalg.norm(twist[:3]) <= 0.2 + 1e-9
