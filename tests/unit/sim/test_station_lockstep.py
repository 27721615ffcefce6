"""The lockstep station (participant -> tracker -> ToolCore -> pybullet JACO2): whole sessions without ROS."""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
