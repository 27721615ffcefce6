"""The paper's robot action module, simulated: one step function over the world, the twist executor
and the photo task. The robot_sim node and a lockstep runner drive the same object.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

from numpy.typing import ArrayLike

from hrc_common.geometry import FloatArray, matrix_to_quat
from hrc_common.stamped import Stamped
from hrc_tool.sim.arm import ArmController, ArmParams
from hrc_tool.sim.photo_task import PhotoParams, PhotoTask
from hrc_tool.sim.world import Frame, StationWorld

GoalPoses = Sequence[tuple[FloatArray, FloatArray]]


@dataclass(frozen=True)
class RobotActionStep:
    """State after one step at time ``t_s``: joints (rad), joint velocities (rad/s), ``T_base_ee`` (4x4),
    the WP whose photo completed in this step (-1 if none) and why the arm was held ('' if it was not)."""

    t_s: float
    q: FloatArray
    qdot_radps: FloatArray
    T_base_ee: FloatArray
    done_wp: int
    hold_reason: str

    @property
    def ee_xyz(self) -> FloatArray:
        return self.T_base_ee[:3, 3]

    @property
    def ee_quat(self) -> FloatArray:
        return matrix_to_quat(self.T_base_ee[:3, :3])


class StopSignal:
    """The robot action module's view of ``/robot/stop``: the last value, and what to do once it is old.

    Never received: no stop (a controller without one, such as Algorithm 2, moves the arm by its twist
    alone). Received: that value while it is at most ``timeout_s`` old (s, the caller's clock); older, the
    source has gone silent mid-session, so the last word of the safety signal is no longer known: stop
    (hold still) until a fresh one arrives, rather than hold the last value for ever."""

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0.0:
            raise ValueError(f"stop_timeout_s must be > 0, got {timeout_s}")
        self._last: Stamped[bool] = Stamped(timeout_s)

    def set(self, now: float, stop: bool) -> None:
        self._last.set(bool(stop), now)

    def state(self, now: float) -> tuple[bool, str]:
        """(stop, why): why is '' for a fresh value or none ever received, else the staleness."""
        if self._last.value is None:
            return False, ""
        problem = self._last.problem("robot/stop", now)
        return (True, problem) if problem else (self._last.value, "")


class RobotAction:
    def __init__(self, world: StationWorld, arm_params: ArmParams, photo_params: PhotoParams):
        self.world = world
        self.arm = ArmController(arm_params, world.scene.robot_home_joints_rad, world.jacobian)
        self.photo = PhotoTask(photo_params)
        world.set_joints(self.arm.q)

    @property
    def dt_s(self) -> float:
        return self.arm.params.dt_s

    def set_command(self, now: float, twist: ArrayLike) -> FloatArray:
        """Accept a twist at ``now`` (s); raises InputError for NaN / wrong length / absurd size (the arm
        then holds)."""
        return self.arm.set_command(now, twist)

    def set_joint_goal(self, q: ArrayLike) -> FloatArray:
        """Move to joint positions (rad) and hold there (``ArmController.set_joint_goal``)."""
        return self.arm.set_joint_goal(q)

    def step(self, now: float, stop: bool, possible: Sequence[int], goal_poses: GoalPoses | None,
             blocked: Collection[int] = ()) -> RobotActionStep:
        """Advance from ``now`` to ``now + dt_s``; ``blocked``: WPs the safety layer's photo guard forbids."""
        s = self.arm.step(now, stop=stop, hold=self.photo.holding)
        self.world.set_joints(s.q)
        T_ee = self.world.ee_pose()
        t = now + self.dt_s
        done = self.photo.update(t, T_ee[:3, 3], matrix_to_quat(T_ee[:3, :3]), possible, goal_poses, blocked,
                                 self.world.wp_top_positions())
        return RobotActionStep(t, s.q, s.qdot_radps, T_ee, done, s.hold_reason)

    def take_photo(self, width: int, height: int, fov_y_deg: float) -> Frame:
        """The EE camera image (hrc_tool.sim.world.Frame) of the current arm pose."""
        return self.world.render_ee_camera(width, height, fov_y_deg)
