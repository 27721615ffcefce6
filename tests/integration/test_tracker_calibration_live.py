"""The live tracker calibration: calibration.launch without the camera (robot_sim taking joint goals, the
tracker_operator node: the sim tracker's view of an operator holding the right hand at the EE) on a private
roscore; ``calibrate_tracker --live --drive table1`` drives the arm through the hold positions, records the EE
and /human/skeleton streams (sim time as fast as possible), finds the holds with the same code as --bag and solves."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from hrc_calibration.extrinsics import load_extrinsics
from hrc_calibration.handeye import transform_error
from hrc_calibration.tracker_holds import load_holds
from hrc_common.scene import load_scene
from hrc_tool.sim import calibration as sc

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"
HOLDS = 5


def test_live_holds_driven_by_joint_goals_recover_the_sim_tracker(ros, tmp_path):
    ros.launch("hrc_tool", "calibration.launch", "camera:=false", "tracker_operator:=true")
    out, holds = tmp_path / "tracker.yaml", tmp_path / "holds.yaml"
    done = subprocess.run([sys.executable, str(REPO / "scripts/calibrate_tracker"), str(out), "--live", "--drive",
                           "table1", "--holds", str(HOLDS), "--save-holds", str(holds)],
                          env=ros.env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"{HOLDS}/{HOLDS}, {HOLDS} holds found" in done.stderr
    assert f"{HOLDS} holds kept of" in done.stdout and "0 with < 15 hand samples" in done.stdout
    # the holds are where the arm was sent (the joint goals' FK), each with the hand samples of ~2.2 s at 30 Hz
    ee, hand = load_holds(holds)
    targets = sc.tracker_hold_joints(load_scene(CONFIG / "scenes/table1.yaml"), HOLDS, 0)
    np.testing.assert_allclose(ee, [p for p, _ in targets], atol=5e-4)
    assert all(60 <= len(h) <= 70 for h in hand), [len(h) for h in hand]
    ext = load_extrinsics(out)
    assert (ext.parent_frame, ext.child_frame) == ("robot_base", "tracker")
    T_true = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    _, deg = transform_error(ext.T_parent_child, T_true)
    # 5 holds (the in-memory test's bound for 16 holds is 1.5 deg / 8 mm; 5 holds of ~66 frames: measured 0.48 deg)
    assert deg < 2.0
    grid = np.random.default_rng(99).uniform([0.3, -0.5, 0.0], [0.9, 0.5, 0.5], (200, 3))
    Ti = np.linalg.inv(T_true)
    mapped = (grid @ Ti[:3, :3].T + Ti[:3, 3]) @ ext.T_parent_child[:3, :3].T + ext.T_parent_child[:3, 3]
    assert 1000.0 * np.sqrt(np.mean(np.sum((mapped - grid) ** 2, axis=1))) < 12.0
