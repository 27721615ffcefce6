"""The live calibration path: calibration.launch (robot_sim taking joint goals, sim_camera carrying the board)
on a private roscore, scripts/calibrate_station --master-uri driving it. The live samples must be the ones the
in-process collection gets at the same poses (same renderer, same detector): the ROS path loses nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

from hrc_calibration.extrinsics import load_extrinsics
from hrc_calibration.handeye import load_samples
from hrc_calibration.target import TagBoard
from hrc_common.scene import load_scene
from hrc_tool.robot import jaco2
from hrc_tool.sim import calibration as sc
from hrc_tool.sim.world import StationWorld

REPO = Path(__file__).resolve().parents[2]
SCENE = REPO / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"


def test_live_calibration_samples_match_the_in_process_ones(ros, tmp_path):
    ros.launch("hrc_tool", "calibration.launch", f"scene:={SCENE}")
    out = tmp_path / "table1_camera.yaml"
    done = subprocess.run([sys.executable, str(REPO / "scripts/calibrate_station"), "table1", "--master-uri",
                           ros.env["ROS_MASTER_URI"], "--samples", "6", "--verify", "2", "--out", str(out)],
                          env=ros.env, capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"wrote {out}" in done.stdout and "<- picked" in done.stdout
    ext = load_extrinsics(out)
    assert ext.method.startswith("hand_eye_") and ext.residual["samples"] == 6.0
    live = load_samples(tmp_path / "table1_samples.yaml")

    scene = load_scene(SCENE)
    board = TagBoard()
    poses = sc.calibration_poses(scene, board, sc.board_mount(scene), 6, seed=0)
    with StationWorld(scene, tmp_path / "cache") as world:
        sc.attach_board(world, board, sc.board_mount(scene))
        robot, camera = sc.collect(world, sc.board_detector(board), board, poses)
    assert len(live.T_base_ee) == 6
    for k in range(6):
        np.testing.assert_allclose(live.T_base_ee[k], robot[k], atol=1e-6)       # the arm went to the goal
        np.testing.assert_allclose(live.T_base_ee[k], jaco2.fk(poses[k].q), atol=1e-4)
        assert live.T_camera_target[k] is not None and camera[k] is not None
        np.testing.assert_allclose(live.T_camera_target[k], camera[k], atol=1e-6)  # the same image, the same board



def test_sim_camera_publishes_the_camera_info_file_it_is_given(ros, tmp_path):
    """calibration.launch camera_info_url:=FILE: sim_camera's camera/color/camera_info carries the file's K and
    plumb_bob D (what a calibrated camera's driver publishes), not the renderer's exact K."""
    cam = load_scene(SCENE).camera
    k = [[871.25, 0.0, 641.5], [0.0, 869.75, 358.25], [0.0, 0.0, 1.0]]   # distinct from the exact K (~869.1, 640, 360)
    d = [0.0125, -0.0375, 0.0005, -0.00025, 0.0]
    info = tmp_path / "camera.yaml"
    info.write_text(yaml.safe_dump({
        "image_width": cam.width, "image_height": cam.height, "camera_name": "sim", "distortion_model": "plumb_bob",
        "camera_matrix": {"rows": 3, "cols": 3, "data": [v for row in k for v in row]},
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": d}}))
    ros.launch("hrc_tool", "calibration.launch", f"scene:={SCENE}", f"camera_info_url:=file://{info}")
    got = subprocess.run(["rostopic", "echo", "-n", "1", "/camera/color/camera_info"], env=ros.env, capture_output=True,
                         text=True, timeout=90)
    assert got.returncode == 0, got.stdout + got.stderr
    msg = yaml.safe_load(got.stdout.split("---")[0])
    assert (msg["width"], msg["height"]) == (cam.width, cam.height) and msg["distortion_model"] == "plumb_bob"
    np.testing.assert_allclose(np.reshape(msg["K"], (3, 3)), k, atol=1e-9)
    np.testing.assert_allclose(msg["D"], d, atol=1e-12)
