"""Cost-to-go to one EE target pose and the twist that descends it: the one definition shared by the
tool's QMDP policy (hrc_tool.tool.policy, a belief-weighted mix of these descents) and the Algorithm 2
baseline (hrc_tool.baseline, one known target), so both command the robot with the same gains and limits.

Cost of a target: Huber costs of the translation distance and of the rotation angle (quadratic near the
target, linear far away), weighted by the seed authors' robot cost multipliers. The descent is -K grad V
with K scaled so that the linear Huber region commands the cruise speeds; ``limit`` clips the linear and
the angular part each to the arm's Cartesian limits.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from hrc_common.geometry import FloatArray, limit_twist, quat_angle, rotation_vector_between


class CostToGoParams(Protocol):
    """What the cost and the descent read (the tool's PolicyParams and the baseline's params have these)."""

    @property
    def translation_switch_m(self) -> float: ...
    @property
    def rotation_switch_rad(self) -> float: ...
    @property
    def translation_cost(self) -> float: ...
    @property
    def rotation_cost(self) -> float: ...
    @property
    def cruise_linear_mps(self) -> float: ...
    @property
    def cruise_angular_radps(self) -> float: ...
    @property
    def max_linear_mps(self) -> float: ...
    @property
    def max_angular_radps(self) -> float: ...


def huber(d: ArrayLike, switch: float) -> FloatArray:
    """d^2 / (2 switch) below the switch, d - switch / 2 above: C1, slope 1 far away."""
    d = np.asarray(d, dtype=float)
    out: FloatArray = np.where(d <= switch, d * d / (2.0 * switch), d - switch / 2.0)
    return out


def huber_slope(d: float, switch: float) -> float:
    return min(d / switch, 1.0)


def target_costs(p: CostToGoParams, ee_xyz: FloatArray, ee_quat: FloatArray, goal_xyz: FloatArray,
                 goal_quat: FloatArray) -> FloatArray:
    """Cost-to-go (k,) from the EE pose to each of k goal poses ((k, 3) positions, (k, 4) unit quaternions)."""
    d_t = np.linalg.norm(goal_xyz - ee_xyz[None, :], axis=1)
    d_r = quat_angle(goal_quat, ee_quat[None, :])
    out: FloatArray = p.translation_cost * huber(d_t, p.translation_switch_m) + p.rotation_cost * huber(d_r, p.rotation_switch_rad)
    return out


def descent(p: CostToGoParams, ee_xyz: FloatArray, ee_quat: FloatArray, goal_xyz: FloatArray,
            goal_quat: FloatArray) -> FloatArray:
    """-K grad V of one target: the twist (6,) that descends its cost-to-go (not yet limited).
    Scalar arithmetic: this runs once or twice per hand sample and EE pose."""
    dx, dy, dz = (float(g) - float(e) for g, e in zip(goal_xyz, ee_xyz, strict=True))
    d_t = math.sqrt(dx * dx + dy * dy + dz * dz)
    rx, ry, rz = (float(v) for v in rotation_vector_between(ee_quat, goal_quat))
    d_r = math.sqrt(rx * rx + ry * ry + rz * rz)
    k_t = 0.0 if d_t < 1e-12 else p.cruise_linear_mps * huber_slope(d_t, p.translation_switch_m) / d_t
    k_r = 0.0 if d_r < 1e-12 else p.cruise_angular_radps * huber_slope(d_r, p.rotation_switch_rad) / d_r
    return np.array([k_t * dx, k_t * dy, k_t * dz, k_r * rx, k_r * ry, k_r * rz])


def limit(p: CostToGoParams, twist: ArrayLike) -> FloatArray:
    """The linear and the angular part each clipped to the arm's Cartesian limits."""
    return limit_twist(twist, p.max_linear_mps, p.max_angular_radps, jointly=False)
