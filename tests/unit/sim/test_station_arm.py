"""Robot action core (hrc_tool.sim.arm) on the pybullet JACO2: displacement, limits, watchdog, bad input.

Expected values are hand-computed from the discrete ramp the controller must follow: at step k the EE
speed is min(v, k a dt); positions are read back from pybullet's link state, not from the controller.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hrc_common.errors import InputError
from hrc_common.geometry import matrix_to_quat, quat_angle, rotation_vector_between
from hrc_common.scene import load_scene
from hrc_tool.robot import jaco2
from hrc_tool.robot.goal_poses import candidate_arrays, scene_goal_poses
from hrc_tool.sim.arm import ArmController, ArmParams
from hrc_tool.sim.photo_task import PhotoParams
from hrc_tool.sim.robot_action import RobotAction
from hrc_tool.sim.world import StationWorld

SCENE = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"
DT = 0.01


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[StationWorld]:
    with StationWorld(load_scene(SCENE), tmp_path_factory.mktemp("cache")) as w:
        yield w


def controller(world: StationWorld, **kw) -> ArmController:
    world.set_joints(world.scene.robot_home_joints_rad)
    return ArmController(ArmParams(**kw), world.scene.robot_home_joints_rad, world.jacobian)


def run(world: StationWorld, ctl: ArmController, t0: float, t1: float, command=None, stop: bool = False) -> list[np.ndarray]:
    """Step from t0 to t1 (s), re-sending ``command`` every step if given; returns EE poses after each step."""
    poses = []
    for k in range(int(round((t1 - t0) / DT))):
        now = t0 + k * DT
        if command is not None:
            ctl.set_command(now, command)
        step = ctl.step(now, stop=stop)
        world.set_joints(step.q)
        poses.append(world.ee_pose())
    return poses


def ramp_distance(v: float, a: float, n_steps: int) -> float:
    """Distance covered in n steps when the speed at step k (1-based) is min(v, k a dt)."""
    return DT * sum(min(v, k * a * DT) for k in range(1, n_steps + 1))


def test_pybullet_jacobian_equals_dh_jacobian(world: StationWorld) -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(np.where(jaco2.JACO2.continuous, -np.pi, jaco2.JACO2.lower),
                        np.where(jaco2.JACO2.continuous, np.pi, jaco2.JACO2.upper))
        world.set_joints(q)
        assert np.allclose(world.jacobian(q), jaco2.jacobian(q), atol=1e-9)
        assert np.allclose(world.ee_pose(), jaco2.fk(q), atol=1e-6)


def test_constant_twist_moves_the_ee_by_the_ramped_displacement(world: StationWorld) -> None:
    ctl = controller(world)
    start = world.ee_pose()
    v = np.array([0.03, -0.04, 0.0])  # 0.05 m/s, within the 0.2 m/s limit
    poses = run(world, ctl, 0.0, 1.0, command=np.concatenate([v, np.zeros(3)]))
    expected = ramp_distance(0.05, 0.64, 100) * v / 0.05
    moved = poses[-1][:3, 3] - start[:3, 3]
    assert np.linalg.norm(moved - expected) < 1e-3
    turned = rotation_vector_between(matrix_to_quat(start[:3, :3]), matrix_to_quat(poses[-1][:3, :3]))
    assert np.linalg.norm(turned) < 0.01


def test_constant_rotation_turns_the_ee_about_its_origin(world: StationWorld) -> None:
    ctl = controller(world)
    start = world.ee_pose()
    poses = run(world, ctl, 0.0, 1.0, command=[0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    expected = ramp_distance(0.3, 2.75, 100)
    turned = rotation_vector_between(matrix_to_quat(start[:3, :3]), matrix_to_quat(poses[-1][:3, :3]))
    assert turned[2] == pytest.approx(expected, abs=0.01)
    assert np.linalg.norm(poses[-1][:3, 3] - start[:3, 3]) < 2e-3


def test_excessive_twist_respects_cartesian_speed_acceleration_and_joint_limits(world: StationWorld) -> None:
    ctl = controller(world)
    qs = [ctl.q.copy()]
    positions = [world.ee_pose()[:3, 3]]
    for k in range(80):
        ctl.set_command(k * DT, [1.5, 0.5, -0.3, 0.0, 4.0, 2.0])  # far above the limits, below the rejection bound
        step = ctl.step(k * DT)
        world.set_joints(step.q)
        qs.append(step.q)
        positions.append(world.ee_pose()[:3, 3])
        assert np.linalg.norm(step.ee_twist[:3]) <= 0.2 + 1e-9
        assert np.linalg.norm(step.ee_twist[3:]) <= 1.07 + 1e-9
    qdot = np.diff(np.array(qs), axis=0) / DT
    assert np.all(np.abs(qdot) <= jaco2.JACO2.speed_limit + 1e-9)
    speed = np.linalg.norm(np.diff(np.array(positions), axis=0), axis=1) / DT
    assert speed.max() <= 0.2 * 1.02  # measured EE motion, first-order DLS error allowed
    accel = np.abs(np.diff(speed)) / DT
    assert accel[:5].max() <= 0.64 * 1.05
    assert speed.max() > 0.1, "the arm should still move fast when asked to"


def test_watchdog_stops_the_arm_after_the_last_command(world: StationWorld) -> None:
    ctl = controller(world)
    v = 0.1
    run(world, ctl, 0.0, 0.5, command=[v, 0, 0, 0, 0, 0])
    at_last = world.ee_pose()[:3, 3]
    poses = run(world, ctl, 0.5, 1.5)  # no commands from t = 0.49 s on
    travel = [np.linalg.norm(T[:3, 3] - at_last) for T in poses]
    # Commands within watchdog_s still count (0.1 s at 0.1 m/s), then a ramp down at 0.64 m/s^2.
    bound = v * 0.1 + v**2 / (2 * 0.64) + 1e-3
    assert travel[-1] <= bound
    assert travel[-1] >= v * 0.09  # it did keep the last command for the watchdog period
    assert np.allclose(poses[-1], poses[-20], atol=1e-12), "the arm must be still at the end"
    assert ctl.step(1.5).hold_reason == "watchdog"


def test_stop_holds_the_arm_even_with_fresh_commands(world: StationWorld) -> None:
    ctl = controller(world)
    start = world.ee_pose()
    poses = run(world, ctl, 0.0, 0.5, command=[0.1, 0, 0, 0, 0, 0], stop=True)
    assert np.allclose(poses[-1], start, atol=1e-12)


@pytest.mark.parametrize("bad", [
    [math.nan, 0, 0, 0, 0, 0],
    [0, 0, math.inf, 0, 0, 0],
    [50.0, 0, 0, 0, 0, 0],          # 50 m/s: a units bug, not a fast request
    [0, 0, 0, 0, 0, 100.0],
    [0.1, 0, 0],                    # wrong length
])
def test_invalid_twist_is_rejected_and_the_arm_comes_to_rest(world: StationWorld, bad: list[float]) -> None:
    ctl = controller(world)
    run(world, ctl, 0.0, 0.3, command=[0.1, 0, 0, 0, 0, 0])
    with pytest.raises(InputError, match="twist"):
        ctl.set_command(0.3, bad)
    at_reject = world.ee_pose()[:3, 3]
    poses = run(world, ctl, 0.3, 0.8)
    # The previous command is forgotten at once: only the deceleration ramp remains.
    assert np.linalg.norm(poses[-1][:3, 3] - at_reject) <= 0.1**2 / (2 * 0.64) + 1e-3
    assert np.allclose(poses[-1], poses[-10], atol=1e-12)


def test_arm_params_reject_nonsense() -> None:
    with pytest.raises(ValueError, match="watchdog_s"):
        ArmParams(watchdog_s=0.0)
    with pytest.raises(ValueError, match="damping"):
        ArmParams(damping=-1.0)


def test_lockstep_robot_action_servoing_to_a_photo_pose_reports_that_wp_once(world: StationWorld) -> None:
    """The robot_sim step function without ROS: servo to WP 3's photo pose, hold, exactly one done."""
    scene = world.scene
    goals = [candidate_arrays(c) for c in scene_goal_poses(scene)]
    action = RobotAction(world, ArmParams(), PhotoParams(hold_s=0.5))
    t, done, holds = 0.0, [], []
    for _ in range(800):
        T = world.ee_pose()
        xyz, quat = goals[3]
        k = int(np.argmin(quat_angle(quat, matrix_to_quat(T[:3, :3])[None, :])))
        twist = np.concatenate([2.0 * (xyz[k] - T[:3, 3]), 2.0 * rotation_vector_between(matrix_to_quat(T[:3, :3]), quat[k])])
        action.set_command(t, twist)
        step = action.step(t, False, [3], goals)
        t = step.t_s
        holds.append(step.hold_reason)
        if step.done_wp >= 0:
            done.append((t, step.done_wp))
    assert [wp for _, wp in done] == [3]
    assert holds.count("photo") >= 50  # the arm was held for the 0.5 s photo, whatever the twist said
    assert np.linalg.norm(world.ee_pose()[:3, 3] - goals[3][0][0]) < 0.01
