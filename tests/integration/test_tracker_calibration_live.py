"""The live tracker calibration: calibration.launch without the camera (robot_sim taking joint goals, the
tracker_operator node: the sim tracker's view of an operator holding the right hand at the EE) on a private
roscore; ``calibrate_tracker --live --drive table1`` drives the arm through the hold positions, records the EE
and /human/skeleton streams (sim time at 2x real time), finds the holds with the same code as --bag and
solves. 3 holds keep it short: the accuracy against the true pose is test_tracker_bag.py's (16 holds, the
same segmentation and solver)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_calibration.extrinsics import load_extrinsics
from hrc_calibration.handeye import transform_error
from hrc_calibration.tracker import hold_position, register
from hrc_calibration.tracker_holds import load_holds
from hrc_common.scene import load_scene
from hrc_tool.sim import calibration as sc

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"
HOLDS = 3


# solo: paced to real time; beside a station session (two test workers) two of four still intervals came out
# shorter than 1.5 s
@pytest.mark.solo
def test_live_holds_driven_by_joint_goals_are_recorded_and_solved(ros, tmp_path):
    # sim time at 2x: as fast as possible, a loaded machine drops EE / skeleton messages (holds come out short)
    ros.launch("hrc_tool", "calibration.launch", "camera:=false", "tracker_operator:=true", "real_time_factor:=2")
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
    # (up to 80: on a loaded machine the next joint goal can reach the arm late, and the hold lasts longer; measured
    # 72; two holds merged into one would give ~130)
    assert all(60 <= len(h) <= 80 for h in hand), [len(h) for h in hand]
    ext = load_extrinsics(out)
    assert (ext.parent_frame, ext.child_frame) == ("robot_base", "tracker")
    # the ROS path loses nothing: the file is the solver's result on the holds it recorded (accuracy against the
    # true pose with 16 holds: test_tracker_bag.py, the same segmentation and solver)
    r = register(ee, [hold_position(h, i) for i, h in enumerate(hand)])
    np.testing.assert_allclose(ext.T_parent_child, r.T_base_tracker, atol=1e-5)
    _, deg = transform_error(ext.T_parent_child, load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child)
    assert deg < 3.0            # 3 holds only: a sanity bound (measured 0.4-0.5 deg with 5 and 8 holds)
