"""Hand-eye pairs from a real rosbag of the two PoseStamped streams (no master needed): pairing by stamp,
pairs taken while the arm moved dropped, missing streams named; the offline script on the bag."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rosbag
import rospy
from geometry_msgs.msg import PoseStamped

from hrc_calibration.extrinsics import load_extrinsics, look_at_optical
from hrc_calibration.handeye import CalibrationError, solve, transform_error
from hrc_common.geometry import matrix_to_quat
from hrc_tool.ros.calibration_bag import samples_from_bag

REPO = Path(__file__).resolve().parents[3]


def pose_msg(T: np.ndarray, t: float, frame: str) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp, m.header.frame_id = rospy.Time.from_sec(t), frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in T[:3, 3])
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = (
        float(v) for v in matrix_to_quat(T[:3, :3]))
    return m


def rot(rvec) -> np.ndarray:
    import cv2
    return cv2.Rodrigues(np.asarray(rvec, dtype=float))[0]


def write_bag(path: Path, n: int = 8) -> tuple[np.ndarray, list[np.ndarray]]:
    """EE holds of 1 s at n poses (100 Hz stream, linear moves of 1 s between), a target pose 0.5 s into each
    hold, and one extra target pose in the middle of a move."""
    rng = np.random.default_rng(0)
    X = look_at_optical([0.45, -1.0, 1.15], [0.45, 0.0, 0.0])
    Y = np.eye(4)
    Y[:3, :3] = rot([0.2, -0.1, 0.3])
    Y[:3, 3] = [0.02, 0.05, 0.1]
    holds = []
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = rot(rng.normal(size=3) * 0.3) @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = [0.45, -0.2, 0.35] + rng.uniform(-0.1, 0.1, 3)
        holds.append(T)
    with rosbag.Bag(str(path), "w") as bag:
        t = 0.0
        for k, T in enumerate(holds):
            for i in range(100):                        # hold
                bag.write("/robot/ee_pose_stamped", pose_msg(T, t + i * 0.01, "robot_base"), rospy.Time.from_sec(t + i * 0.01))
            C = np.linalg.inv(X) @ T @ Y
            bag.write("/calibration/target_pose", pose_msg(C, t + 0.5, "cam"), rospy.Time.from_sec(t + 0.5))
            t += 1.0
            nxt = holds[(k + 1) % n]
            for i in range(100):                        # move (translation only is enough to be "moving")
                M = T.copy()
                M[:3, 3] = T[:3, 3] + (nxt[:3, 3] - T[:3, 3]) * i / 100.0
                bag.write("/robot/ee_pose_stamped", pose_msg(M, t + i * 0.01, "robot_base"), rospy.Time.from_sec(t + i * 0.01))
                if k == 0 and i == 50:
                    bag.write("/calibration/target_pose", pose_msg(np.linalg.inv(X) @ M @ Y, t + 0.5, "cam"),
                              rospy.Time.from_sec(t + 0.5))
            t += 1.0
    return X, holds


def test_pairs_from_a_bag_solve_to_the_truth(tmp_path):
    X, holds = write_bag(tmp_path / "cal.bag")
    samples, moving = samples_from_bag(tmp_path / "cal.bag")
    assert moving == 1 and len(samples.T_base_ee) == len(holds)
    assert samples.camera_frame == "cam" and samples.base_frame == "robot_base"
    result = solve(samples.T_base_ee, samples.T_camera_target)
    mm, deg = transform_error(result.best.T_base_camera, X)
    assert mm < 1e-3 and deg < 1e-4
    out = tmp_path / "cam.yaml"
    done = subprocess.run([sys.executable, str(REPO / "scripts/calibrate_handeye"), "--bag", str(tmp_path / "cal.bag"),
                           str(out)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "8 pairs, 1 dropped (the arm was moving)" in done.stdout
    ext = load_extrinsics(out)
    assert ext.child_frame == "cam"
    np.testing.assert_allclose(ext.T_parent_child, X, atol=1e-6)


def test_missing_streams_are_named(tmp_path):
    write_bag(tmp_path / "cal.bag", n=3)
    with pytest.raises(CalibrationError, match=r"no messages on /nope \(the EE pose stream\)"):
        samples_from_bag(tmp_path / "cal.bag", ee_topic="/nope")
    with pytest.raises(CalibrationError, match=r"no messages on /other: the target was never seen"):
        samples_from_bag(tmp_path / "cal.bag", target_topic="/other")
    with pytest.raises(CalibrationError, match=r"cannot read the bag"):
        samples_from_bag(tmp_path / "missing.bag")
