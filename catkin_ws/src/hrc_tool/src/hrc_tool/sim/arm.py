"""Robot action core: executes EE twist commands on the JACO2 like its Cartesian velocity driver.

Per control step (``dt``, 10 ms at 100 Hz):

1. the target twist is the last accepted command, or zero when the robot is told to stop, when
   the last command is older than ``watchdog_s`` (the real driver needs commands at 100 Hz), or when
   the "take WP photo" action holds the arm;
2. it is clipped to the Cartesian speed limits (direction kept);
3. the EE twist moves towards it by at most the Cartesian acceleration limits times ``dt`` (so
   stopping is a ramp, as on the real controller);
4. damped-least-squares resolved rate on the Jacobian supplied by the caller (pybullet's, in the
   station) gives joint velocities, scaled as a whole to respect joint speed and position limits
   (``hrc_tool.robot.jaco2.dls_step``);
5. joints are integrated kinematically; the achieved EE twist ``J qdot`` becomes the new state.

Commands are validated before acceptance: NaN/inf, a wrong length, or a norm above the
``reject_*`` bounds (a units or sign bug upstream, not a fast request) are rejected; the arm then
behaves as if the command were zero. No clock is read: every call passes ``now`` (s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.errors import InputError
from hrc_common.geometry import FloatArray
from hrc_tool.robot import jaco2

JacobianFn = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True)
class ArmParams:
    rate_hz: float = 100.0                 # Hz, control loop (the JACO2 DSP loop is 10 ms)
    watchdog_s: float = 0.1                # s, no command for longer -> target twist zero
    damping: float = 0.02                  # DLS damping (dimensionless; mixes m and rad)
    max_linear_mps: float = 0.2            # m/s, Cartesian limit (JACO2 settable 0.04-0.2)
    max_angular_radps: float = 1.07          # rad/s (JACO2 settable 0.16-1.07)
    max_linear_accel_mps2: float = 0.64    # m/s^2, JACO2 controller
    max_angular_accel_radps2: float = 2.75   # rad/s^2
    reject_linear_mps: float = 2.0         # m/s, commands faster than this are rejected, not clipped
    reject_angular_radps: float = 10.0       # rad/s

    def __post_init__(self) -> None:
        for name in ("rate_hz", "watchdog_s", "max_linear_mps", "max_angular_radps", "max_linear_accel_mps2",
                     "max_angular_accel_radps2", "reject_linear_mps", "reject_angular_radps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if not (isinstance(self.damping, int | float) and 0.0 <= self.damping < 1.0):
            raise ValueError(f"damping must be in [0, 1), got {self.damping!r}")

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz


def validate_twist(values: ArrayLike, params: ArmParams) -> FloatArray:
    """The twist as a (6,) array, or InputError naming the fault."""
    twist = np.asarray(values, dtype=float)
    if twist.shape != (6,):
        raise InputError(f"twist: expected 6 values, got shape {twist.shape}")
    if not np.all(np.isfinite(twist)):
        raise InputError("twist: contains NaN or infinite values")
    v, w = float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))
    if v > params.reject_linear_mps:
        raise InputError(f"twist: |v| = {v:.3g} m/s exceeds the rejection bound {params.reject_linear_mps} m/s")
    if w > params.reject_angular_radps:
        raise InputError(f"twist: |w| = {w:.3g} rad/s exceeds the rejection bound {params.reject_angular_radps} rad/s")
    return twist


@dataclass(frozen=True)
class ArmStep:
    """Result of one control step: joints after it (rad), joint velocity (rad/s), achieved EE twist,
    why the target was zero ('' if it was the command), and the limit scale of the DLS step."""

    q: FloatArray
    qdot_radps: FloatArray
    ee_twist: FloatArray
    hold_reason: str
    scale: float


class ArmController:
    def __init__(self, params: ArmParams, q0: FloatArray, jacobian_fn: JacobianFn, arm: jaco2.Jaco2Params = jaco2.JACO2):
        self.params = params
        self.arm = arm
        self.jacobian_fn = jacobian_fn
        self.q = np.array(q0, dtype=float)
        self.ee_twist: FloatArray = np.zeros(6)
        self.command: FloatArray = np.zeros(6)
        self.command_time = -np.inf
        self.joint_goal: FloatArray | None = None
        self._limits_of: tuple[jaco2.Jaco2Params, ArmParams, jaco2.Jaco2Params] | None = None

    def set_command(self, now: float, values: ArrayLike) -> FloatArray:
        """Accept a twist command at ``now``; raises InputError (and forgets the previous command, so the
        arm does not keep executing an old one) when it is invalid."""
        try:
            twist = validate_twist(values, self.params)
        except InputError:
            self.command, self.command_time = np.zeros(6), now
            raise
        self.command, self.command_time = twist, now
        self.joint_goal = None
        return twist

    def set_joint_goal(self, values: ArrayLike) -> FloatArray:
        """Go to joint positions (rad) at the joint speed limits, all joints arriving together, then hold there
        (calibration poses; a twist command cancels it). Raises InputError (and holds still) on NaN, a wrong
        length or a goal outside the joint limits."""
        q = np.asarray(values, dtype=float).reshape(-1)
        self.joint_goal = None
        self.command, self.ee_twist = np.zeros(6), np.zeros(6)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise InputError(f"joint goal: expected 6 finite joint positions (rad), got {np.asarray(values).tolist()}")
        if not jaco2.within_limits(q, self.arm):
            raise InputError(f"joint goal {np.round(q, 4).tolist()} is outside the joint limits")
        self.joint_goal = q
        return q

    def _joint_goal_step(self, stop: bool) -> ArmStep:
        assert self.joint_goal is not None
        if stop:
            return ArmStep(self.q.copy(), np.zeros(6), np.zeros(6), "stop", 1.0)
        dt = self.params.dt_s
        delta = self.joint_goal - self.q
        # the slowest joint sets the pace: every joint covers its share in the same time
        t_needed = float(np.max(np.abs(delta) / np.asarray(self.arm.joint_speed_limit_radps)))
        scale = 1.0 if t_needed <= dt else dt / t_needed
        qdot = delta * scale / dt
        self.q = self.joint_goal.copy() if scale == 1.0 else self.q + delta * scale
        return ArmStep(self.q.copy(), qdot, np.zeros(6), "joint_goal", scale)

    def target(self, now: float, stop: bool, hold: bool) -> tuple[FloatArray, str]:
        if stop:
            return np.zeros(6), "stop"
        if hold:
            return np.zeros(6), "photo"
        if now - self.command_time > self.params.watchdog_s:
            return np.zeros(6), "watchdog"
        return jaco2.clip_twist(self.command, self._limits()), ""

    def _limits(self) -> jaco2.Jaco2Params:
        """The arm's parameters with this controller's Cartesian limits; built once per (arm, params) pair
        (both frozen; a dataclass replace() per 10 ms step was ~3 % of a lockstep session)."""
        cached = self._limits_of
        if cached is None or cached[0] is not self.arm or cached[1] is not self.params:
            limits = replace(self.arm, linear_speed_limit_mps=self.params.max_linear_mps,
                             angular_speed_limit_radps=self.params.max_angular_radps)
            cached = self._limits_of = (self.arm, self.params, limits)
        return cached[2]

    def step(self, now: float, stop: bool = False, hold: bool = False) -> ArmStep:
        if self.joint_goal is not None:
            return self._joint_goal_step(stop)
        p = self.params
        dt = p.dt_s
        want, reason = self.target(now, stop, hold)
        twist = self.ee_twist.copy()
        for part, amax in ((slice(0, 3), p.max_linear_accel_mps2), (slice(3, 6), p.max_angular_accel_radps2)):
            change = want[part] - twist[part]
            size = float(np.linalg.norm(change))
            if size > amax * dt:
                change *= amax * dt / size
            twist[part] += change
        if not np.any(twist):
            self.ee_twist = twist
            return ArmStep(self.q.copy(), np.zeros(6), twist, reason, 1.0)
        jac = self.jacobian_fn(self.q)
        res = jaco2.dls_step(self.q, twist, dt, p.damping, self.arm, jac=jac)
        self.q = res.q_next
        self.ee_twist = jac @ res.qdot_radps
        return ArmStep(self.q.copy(), res.qdot_radps, self.ee_twist.copy(), reason, res.scale)
