"""calibrate_intrinsics on recorded images (issue 15 item 1: "images from a folder or a bag"): the station's
world camera renders the 4 x 6 tag board at 12 poses (and once without it); the frames go into a real rosbag
(sensor_msgs/Image, rgb8) and a folder of PNGs, and the script recovers the renderer's exact K from either."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import rosbag
import rospy

from hrc_common.scene import load_scene
from hrc_perception.camera_info import load_camera_info_yaml
from hrc_tool.ros.sim_convert import image_msg
from hrc_tool.sim import calibration as sc
from hrc_tool.sim.world import StationWorld

REPO = Path(__file__).resolve().parents[3]
SCENE = REPO / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"
TOPIC = "/camera/color/image_raw"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, np.ndarray]:
    """(bag, folder of PNGs, true K): 8 board views, then one frame with the board out of view."""
    root = tmp_path_factory.mktemp("intrinsics")
    scene = load_scene(SCENE)
    board = sc.INTRINSICS_BOARD
    folder = root / "images"
    folder.mkdir()
    with StationWorld(scene, root / "cache") as world, rosbag.Bag(str(root / "board.bag"), "w") as bag:
        bodies = sc.add_board(world, board)
        T_base_camera = world.world_camera_pose()
        poses = [T_base_camera @ T for T in sc.intrinsics_board_poses(scene, board, 8, seed=2)]
        away = np.eye(4)
        away[2, 3] = -10.0
        for k, T in enumerate([*poses, away]):
            sc.place_board(world, bodies, board, T)
            frame = world.render_world_camera()
            stamp = rospy.Time.from_sec(1.0 + k)
            bag.write(TOPIC, image_msg(frame.rgb, "camera_color_optical_frame", stamp), stamp)
            cv2.imwrite(str(folder / f"view{k:02d}.png"), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        K = frame.K
    return root / "board.bag", folder, K


def run(*args: str, home: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(REPO / "scripts/calibrate_intrinsics"), *args], capture_output=True,
                          text=True, timeout=120, env=dict(os.environ, ROS_HOME=str(home)))


def test_intrinsics_from_a_bag_and_from_a_folder(recorded, tmp_path):
    bag, folder, K_true = recorded
    Ks = []
    for source in (["--bag", str(bag)], ["--images", str(folder)]):
        out = tmp_path / f"{source[0][2:]}.yaml"
        done = run(str(out), *source, home=tmp_path)
        assert done.returncode == 0, done.stdout + done.stderr
        m = re.search(r"(\d+) views, reprojection RMS ([0-9.]+) px", done.stdout)
        assert m and int(m.group(1)) == 8, done.stdout      # the frame without the board is not a view
        assert float(m.group(2)) < 0.3
        assert "9/9" in done.stderr and "(board not seen)" in done.stderr      # the progress bar
        info = load_camera_info_yaml(out)
        assert (info.width, info.height) == (1280, 720)
        err = [info.K[0, 0] - K_true[0, 0], info.K[1, 1] - K_true[1, 1], info.K[0, 2] - K_true[0, 2],
               info.K[1, 2] - K_true[1, 2]]
        assert np.max(np.abs(err)) < 1.0, err
        Ks.append(info.K)
    np.testing.assert_allclose(Ks[0], Ks[1], atol=0.05)      # the same images, by either route


def test_every_nth_image_and_a_wrong_topic(recorded, tmp_path):
    bag, _, _ = recorded
    out = tmp_path / "cam.yaml"
    done = run(str(out), "--bag", str(bag), "--every", "3", home=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "3 views" in done.stdout and "3/3" in done.stderr          # messages 0, 3, 6
    out.unlink()
    done = run(str(out), "--bag", str(bag), "--image-topic", "/nope", home=tmp_path)
    assert done.returncode == 2
    assert re.search(r"no images on /nope \(the bag has /camera/color/image_raw\); pass --image-topic", done.stderr)
    assert not out.exists()
