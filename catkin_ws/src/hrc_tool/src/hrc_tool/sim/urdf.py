"""URDF writer of the project's JACO2 model (visual and collision cylinders from the DH table)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from hrc_common.geometry import FloatArray, rot_x, rot_z
from hrc_tool.robot.jaco2 import JACO2, DhRow, Jaco2Params

BASE_HEIGHT_M = 0.15
"""Height of the base housing (joint-1 actuator) above the mounting face, m."""
LINK_RADIUS_M = 0.04
ACTUATOR_RADIUS_M = 0.046
WRIST_RADIUS_M = 0.035
LINK_MASS_KG = (0.46, 0.75, 0.99, 0.45, 0.55, 0.43, 1.16)
"""Masses of robot_base and links 1-6 (link 6 includes the 3-finger hand), kg; plausible, not measured."""
JOINT_EFFORT_NM = (30.5, 30.5, 30.5, 6.8, 6.8, 6.8)
"""Approximate peak actuator torques (large KA-75+ for joints 1-3, small KA-58 for 4-6), N m."""

_MATERIALS = {
    "jaco2_carbon": (0.10, 0.10, 0.11, 1.0),
    "jaco2_ring": (0.55, 0.55, 0.57, 1.0),
    "jaco2_finger": (0.18, 0.18, 0.19, 1.0),
}


@dataclass(frozen=True)
class _Cylinder:
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    radius: float
    material: str
    mass_share: float


@dataclass(frozen=True)
class _Sphere:
    centre: tuple[float, float, float]
    radius: float
    material: str
    mass_share: float


def _vec(p: FloatArray) -> tuple[float, float, float]:
    # Round-off such as cos(pi/2) would otherwise make cylinder angles arbitrary (atan2 of two zeros).
    return tuple(0.0 if abs(float(v)) < 1e-12 else float(v) for v in p[:3])  # type: ignore[return-value]


def _fmt(*values: float) -> str:
    return " ".join(f"{0.0 if abs(v) < 1e-12 else v:.12g}" for v in values)


def _cylinder_pose(c: _Cylinder) -> tuple[FloatArray, float, float, float]:
    """Midpoint and (roll, pitch, length) of the rotation Ry(pitch) Rx(roll) that maps z onto the axis."""
    p0, p1 = np.array(c.start), np.array(c.end)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    u = axis / length
    roll = math.atan2(-u[1], math.hypot(u[0], u[2]))
    pitch = math.atan2(u[0], u[2])
    return (p0 + p1) / 2.0, roll, pitch, length


def _shape_xml(shape: _Cylinder | _Sphere, tag: str) -> str:
    material = f'\n      <material name="{shape.material}"/>' if tag == "visual" else ""
    if isinstance(shape, _Sphere):
        return (
            f'    <{tag}>\n      <origin xyz="{_fmt(*shape.centre)}" rpy="0 0 0"/>\n'
            f'      <geometry><sphere radius="{_fmt(shape.radius)}"/></geometry>{material}\n    </{tag}>\n'
        )
    mid, roll, pitch, length = _cylinder_pose(shape)
    return (
        f'    <{tag}>\n      <origin xyz="{_fmt(*mid)}" rpy="{_fmt(roll, pitch, 0.0)}"/>\n'
        f'      <geometry><cylinder radius="{_fmt(shape.radius)}" length="{_fmt(length)}"/></geometry>'
        f"{material}\n    </{tag}>\n"
    )


def _inertial_xml(shapes: list[_Cylinder | _Sphere], mass: float, com_at_origin: bool = False) -> str:
    """Mass, COM and inertia (about the COM, link axes) of solid primitives sharing ``mass`` (kg)."""
    total_share = sum(s.mass_share for s in shapes)
    parts: list[tuple[float, FloatArray, FloatArray]] = []
    for s in shapes:
        m = mass * s.mass_share / total_share
        if isinstance(s, _Sphere):
            parts.append((m, np.array(s.centre), 0.4 * m * s.radius**2 * np.eye(3)))
        else:
            mid, _, _, length = _cylinder_pose(s)
            u = (np.array(s.end) - np.array(s.start)) / length
            uu = np.outer(u, u)
            inertia = m * (3 * s.radius**2 + length**2) / 12.0 * (np.eye(3) - uu) + 0.5 * m * s.radius**2 * uu
            parts.append((m, mid, inertia))
    # sum() is typed "array | Literal[0]" (0 only for no shapes; every link has some), so it is an array here.
    com = np.zeros(3) if com_at_origin else cast(FloatArray, sum(m * c for m, c, _ in parts)) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        r = c - com
        inertia += i_c + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return (
        f'    <inertial>\n      <origin xyz="{_fmt(*com)}" rpy="0 0 0"/>\n      <mass value="{_fmt(mass)}"/>\n'
        f'      <inertia ixx="{_fmt(inertia[0, 0])}" ixy="{_fmt(inertia[0, 1])}" ixz="{_fmt(inertia[0, 2])}"'
        f' iyy="{_fmt(inertia[1, 1])}" iyz="{_fmt(inertia[1, 2])}" izz="{_fmt(inertia[2, 2])}"/>\n    </inertial>\n'
    )


def _link_xml(name: str, shapes: list[_Cylinder | _Sphere], mass: float, com_at_origin: bool = False) -> str:
    body = _inertial_xml(shapes, mass, com_at_origin)
    body += "".join(_shape_xml(s, "visual") for s in shapes)
    body += "".join(_shape_xml(s, "collision") for s in shapes)
    return f'  <link name="{name}">\n{body}  </link>\n'


def _tiny_link_xml(name: str) -> str:
    # Massless frames would get pybullet's default mass; give them a negligible explicit one.
    return (
        f'  <link name="{name}">\n    <inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <mass value="0.001"/>\n      <inertia ixx="1e-07" ixy="0" ixz="0" iyy="1e-07" iyz="0" izz="1e-07"/>\n'
        f"    </inertial>\n  </link>\n"
    )


def _row_origin(row: DhRow) -> tuple[FloatArray, tuple[float, float, float]]:
    """xyz and rpy of Rz(offset) Tz(d) Tx(a) Rx(alpha): the fixed part of a DH row (rpy = alpha, 0, offset)."""
    c, s = math.cos(row.offset_rad), math.sin(row.offset_rad)
    return np.array([row.a_m * c, row.a_m * s, row.d_m]), (row.alpha_rad, 0.0, row.offset_rad)


def urdf_text(arm: Jaco2Params = JACO2) -> str:
    """URDF of the arm from the DH table; pybullet's and robot_state_publisher's FK equal ``fk``.

    Link i's frame is DH frame i-1 turned by joint i (``Rz(sign_i q_i)``); the fixed part of DH row i
    (``Rz(offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``) is the origin of joint i+1, so that ``ee_link`` is
    exactly DH frame 6. Joints 2-3 are ``revolute`` with the position limits, the others
    ``continuous``. ``robot_base``'s inertial origin is its frame origin, so that pybullet's base pose
    (a COM frame) is the robot_base frame; the base is fixed, so this has no physical effect.
    """
    origins = [_row_origin(row) for row in arm.dh]
    link_shapes: list[list[_Cylinder | _Sphere]] = [
        [
            _Cylinder((0, 0, 0), (0, 0, BASE_HEIGHT_M), ACTUATOR_RADIUS_M + 0.004, "jaco2_carbon", 1.0),
        ]
    ]
    for i in range(6):
        end = _vec(origins[i][0])
        start = (0.0, 0.0, BASE_HEIGHT_M) if i == 0 else (0.0, 0.0, 0.0)
        radius = LINK_RADIUS_M if i < 4 else WRIST_RADIUS_M
        shapes: list[_Cylinder | _Sphere] = []
        if i < 5:
            if np.linalg.norm(np.subtract(end, start)) > 0.02:
                shapes.append(_Cylinder(start, end, radius, "jaco2_carbon", 1.0))
            act_r = ACTUATOR_RADIUS_M if i < 3 else WRIST_RADIUS_M + 0.006
            shapes.append(_Sphere(end, act_r, "jaco2_ring", 0.6))
        else:
            shapes.extend(_hand_shapes(arm.dh[5]))
        link_shapes.append(shapes)

    names = ["robot_base"] + [f"jaco2_link_{i}" for i in range(1, 7)]
    out = ['<?xml version="1.0"?>\n',
           "<!-- Generated by hrc_tool.sim.urdf.urdf_text() (scripts/make_jaco2_urdf); do not edit. -->\n",
           "<!-- Kinova JACO2 j2n6s300 from its classic DH table; primitive shapes, plausible masses. -->\n",
           '<robot name="jaco2">\n']
    for name, rgba in _MATERIALS.items():
        out.append(f'  <material name="{name}"><color rgba="{_fmt(*rgba)}"/></material>\n')
    out.append(_link_xml(names[0], link_shapes[0], LINK_MASS_KG[0], com_at_origin=True))
    for i, row in enumerate(arm.dh):
        xyz, rpy = (np.zeros(3), (0.0, 0.0, 0.0)) if i == 0 else origins[i - 1]
        continuous = not math.isfinite(arm.joint_lower_rad[i])
        kind = "continuous" if continuous else "revolute"
        limits = "" if continuous else f'lower="{_fmt(arm.joint_lower_rad[i])}" upper="{_fmt(arm.joint_upper_rad[i])}" '
        out.append(
            f'  <joint name="{arm.joint_names[i]}" type="{kind}">\n'
            f'    <parent link="{names[i]}"/>\n    <child link="{names[i + 1]}"/>\n'
            f'    <origin xyz="{_fmt(*xyz)}" rpy="{_fmt(*rpy)}"/>\n    <axis xyz="0 0 {_fmt(row.sign)}"/>\n'
            f'    <limit {limits}effort="{_fmt(JOINT_EFFORT_NM[i])}"'
            f' velocity="{_fmt(arm.joint_speed_limit_radps[i])}"/>\n'
            f'    <dynamics damping="0.0" friction="0.0"/>\n  </joint>\n'
        )
        out.append(_link_xml(names[i + 1], link_shapes[i + 1], LINK_MASS_KG[i + 1]))
    xyz, rpy = origins[5]
    out.append(
        f'  <joint name="ee_fixed_joint" type="fixed">\n    <parent link="{names[6]}"/>\n    <child link="ee_link"/>\n'
        f'    <origin xyz="{_fmt(*xyz)}" rpy="{_fmt(*rpy)}"/>\n  </joint>\n'
    )
    out.append(_tiny_link_xml("ee_link"))
    out.append(
        '  <!-- Optical frame (x right, y down, z forward) on the approach axis: the camera looks along ee +z. -->\n'
        '  <joint name="camera_fixed_joint" type="fixed">\n    <parent link="ee_link"/>\n'
        '    <child link="camera_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n'
    )
    out.append(_tiny_link_xml("camera_link"))
    out.append("</robot>\n")
    return "".join(out)


def _hand_shapes(row6: DhRow) -> list[_Cylinder | _Sphere]:
    """Wrist actuator, hand body and three fingers of link 6, expressed in link 6's frame.

    Defined in ee_link coordinates (tool point at the origin, approach +z) and mapped into link 6 by the
    fixed part of DH row 6; the fingertips stop 5 mm short of the tool point so that nothing sits in front
    of the EE camera.
    """
    xyz, (roll, _, yaw) = _row_origin(row6)
    T_link6_ee = np.eye(4)
    T_link6_ee[:3, :3] = rot_z(yaw) @ rot_x(roll)
    T_link6_ee[:3, 3] = xyz

    def to_link6(p: tuple[float, float, float]) -> tuple[float, float, float]:
        return _vec(T_link6_ee[:3, :3] @ np.array(p) + T_link6_ee[:3, 3])

    wrist_z = -abs(row6.d_m)
    shapes: list[_Cylinder | _Sphere] = [
        _Cylinder(to_link6((0, 0, wrist_z)), to_link6((0, 0, -0.065)), LINK_RADIUS_M, "jaco2_carbon", 1.0),
    ]
    for k in range(3):
        ang = math.radians(90.0 + 120.0 * k)
        x, y = 0.026 * math.cos(ang), 0.026 * math.sin(ang)
        shapes.append(_Cylinder(to_link6((x, y, -0.07)), to_link6((x, y, -0.005)), 0.008, "jaco2_finger", 0.05))
    return shapes
