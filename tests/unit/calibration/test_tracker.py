"""Tracker extrinsics by point-set registration: exact recovery, bad input, and the sim procedure (hand held at
EE positions, the simulated tracker's noise) against the sim tracker's true pose."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from hrc_calibration import tracker as tr
from hrc_calibration.extrinsics import load_extrinsics
from hrc_calibration.handeye import transform_error
from hrc_common.scene import load_scene
from hrc_tool.sim import calibration as sc

CONFIG = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config"


def random_T(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rng.normal(size=3))[0]
    T[:3, 3] = rng.uniform(-1.0, 1.0, 3)
    return T


def test_exact_points_give_the_transform():
    rng = np.random.default_rng(0)
    T = random_T(rng)
    p_base = rng.uniform([0.3, -0.4, 0.0], [0.7, 0.4, 0.4], (8, 3))
    Ti = np.linalg.inv(T)
    r = tr.register(p_base, p_base @ Ti[:3, :3].T + Ti[:3, 3])
    np.testing.assert_allclose(r.T_base_tracker, T, atol=1e-9)
    assert r.rms_mm < 1e-6 and r.points == 8
    ext = r.extrinsics()
    assert ext.child_frame == "tracker" and ext.method == "hand_at_ee_point_registration"


def test_hold_position_is_robust_to_outliers_and_dropouts():
    hold = np.tile([0.1, 0.2, 1.5], (30, 1))
    hold[3] = [5.0, 5.0, 5.0]
    hold[7] = np.nan
    np.testing.assert_allclose(tr.hold_position(hold), [0.1, 0.2, 1.5])
    hold[:20] = np.nan
    with pytest.raises(tr.TrackerCalibrationError, match=r"hold 4: the hand was tracked in only 10 of 30 frames"):
        tr.hold_position(hold, 4)


@pytest.mark.parametrize(("p_base", "p_tracker", "message"), [
    (np.zeros((2, 3)), np.zeros((2, 3)), r"only 2 positions, need at least 3"),
    (np.zeros((4, 3)), np.zeros((3, 3)), r"mismatched counts: 4 EE positions but 3 hand positions"),
    (np.outer(np.linspace(0, 1, 5), [1.0, 0.5, 0.2]), np.zeros((5, 3)), r"lie \(nearly\) on one line"),
    (np.eye(3).tolist() + [[np.nan, 0, 0]], np.eye(4)[:, :3], r"EE position 3 contains NaN"),
])
def test_bad_input(p_base, p_tracker, message):
    with pytest.raises(tr.TrackerCalibrationError, match=message):
        tr.register(p_base, p_tracker)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sim_procedure_recovers_the_sim_tracker_pose(seed):
    """16 holds of 2 s at 30 Hz with the simulated Kinect noise (15 mm jitter, outliers, dropouts). Worst over
    seeds 0-29: 1.13 deg and 5.7 mm RMS on workspace points (23 mm at the tracker origin, 1.6 m away)."""
    scene = load_scene(CONFIG / "scenes/table1.yaml")
    T_true = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    ee = sc.tracker_hold_positions(scene, 16, seed)
    assert len(ee) == 16
    holds = sc.simulate_tracker_holds(T_true, ee, seed, frames=60)
    r = tr.register(ee, [tr.hold_position(h, i) for i, h in enumerate(holds)])
    _, deg = transform_error(r.T_base_tracker, T_true)
    assert deg < 1.5
    grid = np.random.default_rng(99).uniform([0.3, -0.5, 0.0], [0.9, 0.5, 0.5], (200, 3))
    Ti = np.linalg.inv(T_true)
    mapped = (grid @ Ti[:3, :3].T + Ti[:3, 3]) @ r.T_base_tracker[:3, :3].T + r.T_base_tracker[:3, 3]
    assert 1000.0 * np.sqrt(np.mean(np.sum((mapped - grid) ** 2, axis=1))) < 8.0
    assert 2.0 < r.rms_mm < 8.0           # the residual sees the tracker noise left after the medians
