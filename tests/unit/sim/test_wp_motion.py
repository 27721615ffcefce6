"""WPs moved during a session (hrc_tool.sim.wp_motion), the world following them, and the photo checked
against the true WP: hand-computed paths, validation, a render of a moved WP through the real detector."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hrc_common.errors import InputError
from hrc_common.geometry import quat_from_rpy
from hrc_common.scene import load_scene
from hrc_perception.detector import TagDetector
from hrc_tool.sim.photo_task import PhotoParams, PhotoTask
from hrc_tool.sim.world import StationWorld, camera_spec
from hrc_tool.sim.wp_motion import WorkpieceMover

SCENES = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config/scenes"
TABLE1 = load_scene(SCENES / "table1.yaml")
UP = np.array([0.0, 0.0, 0.0, 1.0])


def yaw_of(T: np.ndarray) -> float:
    return math.atan2(T[1, 0], T[0, 0])


def test_a_move_follows_the_straight_line_with_minimum_jerk_timing_and_a_sine_lift():
    mover = WorkpieceMover(TABLE1)
    move = mover.start(10.0, "wp2", [0.50, -0.10, 0.02], quat_from_rpy(0, 0, math.radians(10)), 2.0, lift_m=0.05)
    assert move.rest_s == 12.0 and mover.moving(11.99) == [1] and mover.moving(12.0) == []
    np.testing.assert_allclose(mover.pose(1, 9.0)[:3, 3], [0.45, -0.10, 0.02])   # before the start: where it was
    # tau = 1/2: s = 10/8 - 15/16 + 6/32 = 1/2 -> the midpoint, lifted by the full 5 cm, yaw 5 deg.
    mid = mover.pose(1, 11.0)
    np.testing.assert_allclose(mid[:3, 3], [0.475, -0.10, 0.02 + 0.05], atol=1e-12)
    assert math.degrees(yaw_of(mid)) == pytest.approx(5.0)
    # tau = 1/4: s = 10/64 - 15/256 + 6/1024 = 0.103515625; lift 0.05 sin(pi s).
    q = mover.pose(1, 10.5)
    s = 0.103515625
    np.testing.assert_allclose(q[:3, 3], [0.45 + 0.05 * s, -0.10, 0.02 + 0.05 * math.sin(math.pi * s)], atol=1e-12)
    rest = mover.pose(1, 12.0)
    np.testing.assert_allclose(rest[:3, 3], [0.50, -0.10, 0.02], atol=1e-12)
    assert math.degrees(yaw_of(rest)) == pytest.approx(10.0)
    xyz, quat = mover.poses(20.0)
    np.testing.assert_allclose(xyz[[0, 2, 3]], TABLE1.wp_positions()[[0, 2, 3]])   # the others stay
    np.testing.assert_allclose(xyz[1], [0.50, -0.10, 0.02], atol=1e-12)
    # A second move starts from where the first one left it, turning the short way (350 deg = -10 deg).
    mover.start(20.0, "wp2", [0.50, -0.10, 0.02], quat_from_rpy(0, 0, math.radians(-10)), 1.0)
    assert math.degrees(yaw_of(mover.pose(1, 20.5))) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("name", "xyz", "quat", "duration", "lift", "match"), [
    ("wp9", [0.5, -0.1, 0.02], UP, 1.0, 0.0, r"unknown WP 'wp9' \(the scene's are \['wp1', 'wp2', 'wp3', 'wp4'\]\)"),
    ("wp2", [math.nan, -0.1, 0.02], UP, 1.0, 0.0, r"wp2: target pose must be 3 \+ 4 finite numbers"),
    ("wp2", [0.5, -0.1, 0.02], [0.0, 0.0, 0.0, 2.0], 1.0, 0.0, r"is not a unit quaternion"),
    ("wp2", [0.5, -0.1, 0.02], UP, 0.0, 0.0, r"wp2: duration_s must be in \(0, 30.0\] s, got 0.0"),
    ("wp2", [0.5, -0.1, 0.02], UP, math.inf, 0.0, r"duration_s must be in"),
    ("wp2", [0.5, -0.1, 0.02], UP, 1.0, -0.01, r"wp2: lift_m must be in \[0, 0.3\] m, got -0.01"),
    ("wp2", [0.5, -0.1, 0.10], UP, 1.0, 0.0, r"wp2: target centre at z = 0.1000 m, lying on the table it is at 0.0200 m"),
    ("wp2", [0.5, -0.1, 0.02], quat_from_rpy(0.1, 0, 0), 1.0, 0.0, r"wp2: target pose tilted 5.7 deg from upright"),
    # table1's table: x 0.05..1.45 (centre 0.75, 1.4 m): a 0.3 m long WP centred at x 1.35 reaches x 1.5.
    ("wp2", [1.35, -0.1, 0.02], UP, 1.0, 0.0, r"wp2: target at \[1.35, -0.1\] m puts the WP \(partly\) off the table"),
])
def test_a_bad_move_is_refused_and_nothing_moves(name, xyz, quat, duration, lift, match):
    mover = WorkpieceMover(TABLE1)
    with pytest.raises(InputError, match=match):
        mover.start(1.0, name, xyz, quat, duration, lift)
    np.testing.assert_allclose(mover.poses(5.0)[0], TABLE1.wp_positions())
    assert mover.moving(1.5) == []


def test_a_wp_moving_already_is_not_moved_again():
    mover = WorkpieceMover(TABLE1)
    mover.start(0.0, "wp1", [0.5, -0.3, 0.02], UP, 2.0)
    with pytest.raises(InputError, match=r"wp1 is still moving \(at rest at t = 2.00 s\): one move at a time"):
        mover.start(1.0, "wp1", [0.4, -0.3, 0.02], UP, 1.0)
    np.testing.assert_allclose(mover.pose(0, 2.0)[:3, 3], [0.5, -0.3, 0.02])


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[StationWorld]:
    with StationWorld(TABLE1, tmp_path_factory.mktemp("cache")) as w:
        yield w


def test_a_moved_wp_is_rendered_and_detected_at_its_new_pose(world: StationWorld):
    mover = WorkpieceMover(TABLE1)
    mover.start(0.0, "wp2", [0.50, -0.12, 0.02], quat_from_rpy(0, 0, math.radians(10)), 1.0)
    tops = world.wp_top_positions()                 # kept by the world until a WP moves
    world.set_wp_pose(1, mover.pose(1, 1.0))
    xyz, quat = world.wp_poses()
    np.testing.assert_allclose(xyz[1], [0.50, -0.12, 0.02], atol=1e-12)
    np.testing.assert_allclose(world.wp_top_positions()[1], [0.50, -0.12, 0.04], atol=1e-12)
    frame = world.render(camera_spec(TABLE1.camera))
    sizes = {wp.tag_id: wp.tag_size_m for wp in TABLE1.workpieces}
    found = {d.id: d for d in TagDetector(mode="accurate", tag_sizes_m=sizes).detect(frame.rgb, frame.K, encoding="rgb8")}
    T_base_tag = world.world_camera_pose() @ found[1].T_camera_tag
    truth = world.T_world_tag_of(1)
    assert np.linalg.norm(T_base_tag[:3, 3] - truth[:3, 3]) < 0.01     # 6-DOF tag pose at ~1.5 m
    np.testing.assert_allclose(truth[:3, 3], [0.50, -0.12, 0.04], atol=1e-3)   # on the top face (+ sticker lift)
    assert math.degrees(math.atan2(T_base_tag[1, 0], T_base_tag[0, 0])) == pytest.approx(10.0, abs=2.0)
    world.set_wp_pose(1, mover.pose(1, -1.0))    # back in place for the other tests
    np.testing.assert_allclose(world.wp_poses()[0], TABLE1.wp_positions(), atol=1e-12)
    np.testing.assert_allclose(world.wp_top_positions(), tops, atol=1e-12)


def test_the_photo_counts_only_over_the_true_wp():
    down = quat_from_rpy(math.pi, 0.0, 0.0)          # EE camera optical z straight down
    goal = [(np.array([[0.45, -0.1, 0.19]]), down[None, :])]
    ee = np.array([0.452, -0.101, 0.19])

    def photos(true_top: np.ndarray | None) -> list[int]:
        task = PhotoTask(PhotoParams(hold_s=0.5))
        return [j for k in range(100) if (j := task.update(0.01 * k, ee, down, [0], goal, (), true_top)) >= 0]

    assert photos(None) == [0]                                   # as before: the tool's goal pose only
    assert photos(np.array([[0.45, -0.1, 0.04]])) == [0]         # the true WP under the camera
    assert photos(np.array([[0.50, -0.1, 0.04]])) == []          # moved 5 cm: the goal pose is where it was
    assert photos(np.array([[0.45, -0.1, 0.30]])) == []          # behind the camera (not on its view side)
    # 9 mm off the optical axis: inside position_tolerance_m (1 cm) -> counts; 11 mm -> not.
    assert photos(np.array([[0.452 + 0.009, -0.101, 0.04]])) == [0]
    assert photos(np.array([[0.452 + 0.011, -0.101, 0.04]])) == []
