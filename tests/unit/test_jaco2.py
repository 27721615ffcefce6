"""JACO2 kinematics (hrc_tool.robot.jaco2) and the URDF written from it (hrc_tool.sim.urdf) against hand derivations, pybullet and finite differences."""

from __future__ import annotations

import math
import pathlib
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from hrc_common.geometry import quat_to_matrix
from hrc_tool.robot import jaco2
from hrc_tool.robot.jaco2 import JACO2, clip_twist, dls_step, dls_velocity, fk, fk_all, ik, jacobian
from hrc_tool.sim.urdf import urdf_text

URDF_PATH = pathlib.Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/urdf/jaco2.urdf"
EE_LINK, CAMERA_LINK = 6, 7  # pybullet link indices (= joint indices) of ee_link and camera_link


def rotation_angle_rad(r_a: np.ndarray, r_b: np.ndarray) -> float:
    """Angle of r_a^T r_b; from the chord ||r_a - r_b||_F = 2 sqrt(2) sin(angle / 2), exact near zero."""
    chord = float(np.linalg.norm(r_a - r_b)) / (2.0 * math.sqrt(2.0))
    return 2.0 * math.asin(min(1.0, chord))


def random_q(rng: np.random.Generator) -> np.ndarray:
    """Joint vector within limits; continuous joints beyond +-pi too, to exercise wrap-around."""
    lo = np.where(JACO2.continuous, -2 * np.pi, JACO2.lower)
    hi = np.where(JACO2.continuous, 2 * np.pi, JACO2.upper)
    return rng.uniform(lo, hi)


@pytest.fixture(scope="module")
def bullet(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[int, int]]:
    """pybullet client with the freshly generated URDF (the committed file is compared to it separately)."""
    urdf = tmp_path_factory.mktemp("urdf") / "jaco2.urdf"
    urdf.write_text(urdf_text())
    cid = p.connect(p.DIRECT)
    body = p.loadURDF(str(urdf), [0, 0, 0], useFixedBase=True, physicsClientId=cid)
    yield cid, body
    p.disconnect(physicsClientId=cid)


def bullet_link_pose(bullet: tuple[int, int], q: np.ndarray, link: int) -> np.ndarray:
    cid, body = bullet
    for j in range(6):
        p.resetJointState(body, j, float(q[j]), physicsClientId=cid)
    state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=cid)
    T_world_link = np.eye(4)
    T_world_link[:3, :3] = quat_to_matrix(np.array(state[5]))  # URDF link frame, not the COM frame
    T_world_link[:3, 3] = state[4]
    return T_world_link


def test_committed_urdf_is_generated_from_the_dh_table() -> None:
    assert URDF_PATH.read_text() == urdf_text(), "stale URDF: run scripts/make_jaco2_urdf"


def test_urdf_joint_types_and_limits_in_pybullet(bullet: tuple[int, int]) -> None:
    cid, body = bullet
    assert p.getNumJoints(body, physicsClientId=cid) == 8
    for j in range(6):
        info = p.getJointInfo(body, j, physicsClientId=cid)
        assert info[1].decode() == JACO2.joint_names[j]
        assert info[2] == p.JOINT_REVOLUTE
        assert info[11] == pytest.approx(JACO2.speed_limit[j])
        if JACO2.continuous[j]:
            assert info[8] > info[9], "pybullet marks an unlimited joint with lower > upper"
        else:
            assert (info[8], info[9]) == pytest.approx((JACO2.lower[j], JACO2.upper[j]))
    names = [p.getJointInfo(body, j, physicsClientId=cid)[12].decode() for j in (EE_LINK, CAMERA_LINK)]
    assert names == ["ee_link", "camera_link"]


def test_pybullet_fk_of_urdf_equals_dh_fk(bullet: tuple[int, int]) -> None:
    rng = np.random.default_rng(7)
    qs = [random_q(rng) for _ in range(10)] + [np.array([0.0, np.pi, np.pi, 0.0, 0.0, 0.0])]
    worst_mm, worst_deg = 0.0, 0.0
    for q in qs:
        T_base_ee = fk(q)
        T_bullet = bullet_link_pose(bullet, q, EE_LINK)
        worst_mm = max(worst_mm, 1e3 * float(np.linalg.norm(T_bullet[:3, 3] - T_base_ee[:3, 3])))
        worst_deg = max(worst_deg, math.degrees(rotation_angle_rad(T_bullet[:3, :3], T_base_ee[:3, :3])))
        # pybullet link j is jaco2_link_{j+1}, whose origin is DH frame j's (joint j+1 turns about z through it).
        frames = fk_all(q)
        for link in range(6):
            origin = bullet_link_pose(bullet, q, link)[:3, 3]
            np.testing.assert_allclose(origin, frames[link, :3, 3], atol=1e-6)
    assert worst_mm < 1.0
    assert worst_deg < 0.1


def test_fk_hand_computed_candle_pose() -> None:
    # q = (0, pi, pi, 0, 0, 0): theta = (0, pi/2, 3pi/2, 0, -pi, pi/2). k = sin30/sin60 = 1/sqrt(3).
    # T1 = Tz(D1) Rx(pi/2): o1 = (0, 0, D1); z1 = (0, -1, 0); y1 = (0, 0, 1).
    # T2 = Rz(pi/2) Tx(D2) Rx(pi): x2 = y1 = up, so o2 = o1 + D2 * up = (0, 0, D1 + D2): upper arm vertical;
    #      z2 = -z1 = (0, 1, 0); y2 = x1 = (1, 0, 0).
    # T3 = Rz(3pi/2) Tz(-e2) Rx(pi/2): o3 = o2 - e2 * z2 = (0, -e2, D1 + D2); x3 = -y2; z3 = -x2 = (0, 0, -1).
    # T4 = Tz(-(D3 + k D4)) Rx(pi/3): o4 = o3 + (D3 + k D4) * up; z4 = -sin60 y3 + cos60 z3 = (0, -sin60, -cos60).
    # T5 = Rz(-pi) Tz(-2k D4) Rx(pi/3): o5 = o4 + 2k D4 (0, sin60, cos60) = o4 + (0, D4, k D4); z5 = (0, 0, -1).
    # T6 = Rz(pi/2) Tz(-(k D5 + D6)) Rx(pi): o6 = o5 + (k D5 + D6) * up; x6 = (0, -1, 0), y6 = (1, 0, 0), z6 = up.
    # => EE at (0, D4 - e2, D1 + D2 + D3 + D6 + 3k D4) = (0, 0.0643, 1.18114) m, approach axis straight up.
    d1, d2, d3, d4, d6, e2 = 0.2755, 0.41, 0.2073, 0.0741, 0.160, 0.0098
    k = 1.0 / math.sqrt(3.0)
    T_base_ee = fk(np.array([0.0, np.pi, np.pi, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(T_base_ee[:3, 3], [0.0, d4 - e2, d1 + d2 + d3 + d6 + 3 * k * d4], atol=1e-9)
    np.testing.assert_allclose(T_base_ee[:3, :3], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-9)
    # theta1 = -q1: q1 = +pi/2 turns the whole arm by -90 deg about z, (x, y) -> (y, -x).
    T_turned = fk(np.array([np.pi / 2, np.pi, np.pi, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(T_turned[:3, 3], [d4 - e2, 0.0, d1 + d2 + d3 + d6 + 3 * k * d4], atol=1e-9)


def test_camera_looks_along_the_ee_approach_axis(bullet: tuple[int, int]) -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = random_q(rng)
        T_ee = bullet_link_pose(bullet, q, EE_LINK)
        T_cam = bullet_link_pose(bullet, q, CAMERA_LINK)
        np.testing.assert_allclose(T_cam[:3, 2], T_ee[:3, 2], atol=1e-6)
        np.testing.assert_allclose(T_cam[:3, 2], fk(q)[:3, 2], atol=1e-6)
        # The optical centre lies on the approach axis.
        np.testing.assert_allclose(np.cross(T_cam[:3, 3] - T_ee[:3, 3], T_ee[:3, 2]), 0.0, atol=1e-6)


def test_ee_approach_axis_points_away_from_the_wrist() -> None:
    rng = np.random.default_rng(5)
    for _ in range(5):
        frames = fk_all(random_q(rng))
        wrist_to_ee = frames[6, :3, 3] - frames[5, :3, 3]
        assert float(wrist_to_ee @ frames[6, :3, 2]) == pytest.approx(np.linalg.norm(wrist_to_ee))


def _log_rotation(r: np.ndarray) -> np.ndarray:
    angle = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return axis / 2.0 if angle < 1e-9 else angle * axis / (2.0 * math.sin(angle))


def test_jacobian_matches_finite_differences_of_fk() -> None:
    rng = np.random.default_rng(11)
    h = 1e-6
    for _ in range(8):
        q = random_q(rng)
        jac = jacobian(q)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = h
            T_plus, T_minus = fk(q + dq), fk(q - dq)
            np.testing.assert_allclose(jac[:3, i], (T_plus[:3, 3] - T_minus[:3, 3]) / (2 * h), atol=1e-7)
            omega = _log_rotation(T_plus[:3, :3] @ T_minus[:3, :3].T) / (2 * h)
            np.testing.assert_allclose(jac[3:, i], omega, atol=1e-7)


joint_vectors = st.tuples(*[
    st.floats(-2 * math.pi, 2 * math.pi) if JACO2.continuous[i] else st.floats(JACO2.lower[i], JACO2.upper[i])
    for i in range(6)
]).map(np.array)


@settings(max_examples=150, deadline=None)
@given(
    q=joint_vectors,
    twist=st.tuples(*[st.floats(-0.2, 0.2)] * 3, *[st.floats(-1.0, 1.0)] * 3).map(np.array),
    dt=st.floats(0.002, 0.02),
)
def test_dls_step_moves_ee_by_twist_dt_to_first_order(q: np.ndarray, twist: np.ndarray, dt: float) -> None:
    damping = 1e-3
    assume(np.linalg.svd(jacobian(q), compute_uv=False).min() > 0.05)  # away from singularities
    step = dls_step(q, twist, dt, damping)
    T0, T1 = fk(q), fk(step.q_next)
    expected = step.scale * twist * dt
    dq2 = float(np.sum((step.q_next - q) ** 2))
    # DLS bias <= (damping / sigma_min)^2 = 4e-4 relative; second-order terms ~ |dq|^2 x lever (< 1 m).
    tol_p = 1e-3 * np.linalg.norm(expected[:3]) + 1.0 * dq2 + 1e-9  # 1e-9: round-off floor of fk differences
    tol_r = 1e-3 * np.linalg.norm(expected[3:]) + 1.0 * dq2 + 1e-9  # 1e-9: round-off floor of fk differences
    assert np.linalg.norm(T1[:3, 3] - T0[:3, 3] - expected[:3]) < tol_p
    assert np.linalg.norm(_log_rotation(T1[:3, :3] @ T0[:3, :3].T) - expected[3:]) < tol_r


@settings(max_examples=300, deadline=None)
@given(
    q=joint_vectors,
    twist=st.tuples(*[st.floats(-10.0, 10.0)] * 6).map(np.array),
    dt=st.floats(1e-3, 0.1),
    damping=st.floats(1e-3, 0.2),
)
def test_dls_step_never_exceeds_joint_limits_and_keeps_direction(
    q: np.ndarray, twist: np.ndarray, dt: float, damping: float
) -> None:
    step = dls_step(q, twist, dt, damping)
    assert np.all(np.abs(step.qdot_radps) <= JACO2.speed_limit * (1 + 1e-9))
    assert jaco2.within_limits(step.q_next)
    assert 0.0 <= step.scale <= 1.0
    np.testing.assert_allclose(step.qdot_radps, step.scale * dls_velocity(q, twist, damping), atol=1e-12)


def test_dls_step_clips_an_excessive_twist_by_scaling_the_whole_vector() -> None:
    q = np.radians([170.0, 185.0, 75.0, -25.0, 80.0, 145.0])
    twist = np.array([1.0, 0.5, -0.5, 0.0, 2.0, 0.0])
    step = dls_step(q, twist, 0.01, 0.02)
    raw = dls_velocity(q, twist, 0.02)
    assert step.scale < 1.0
    assert np.max(np.abs(step.qdot_radps) / JACO2.speed_limit) == pytest.approx(1.0)
    cosine = float(step.qdot_radps @ raw) / (np.linalg.norm(step.qdot_radps) * np.linalg.norm(raw))
    assert cosine == pytest.approx(1.0, abs=1e-12)


def test_dls_step_stops_a_joint_on_its_position_limit() -> None:
    q = np.radians([170.0, 47.0, 75.0, -25.0, 80.0, 145.0])
    q[1] += 1e-4  # 0.1 mrad above joint 2's lower limit
    push_down = jacobian(q) @ np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0])  # twist that needs qdot2 < 0
    step = dls_step(q, push_down, 0.01, 1e-3)
    assert step.scale < 0.1
    assert step.q_next[1] >= JACO2.lower[1] - 1e-12
    release = dls_step(q, -push_down, 0.01, 1e-3)
    assert release.scale == pytest.approx(1.0)


def test_clip_twist_scales_to_the_cartesian_limits() -> None:
    # |v| = 0.4 m/s is twice 0.2; |w| = 0.5 rad/s is fine: the whole twist is halved.
    np.testing.assert_allclose(clip_twist(np.array([0.4, 0, 0, 0, 0, 0.5])), [0.2, 0, 0, 0, 0, 0.25])
    # |w| = 2.14 rad/s is twice 1.07: halved.
    np.testing.assert_allclose(clip_twist(np.array([0.1, 0, 0, 0, 2.14, 0])), [0.05, 0, 0, 0, 1.07, 0])
    small = np.array([0.01, 0.02, 0.0, 0.1, 0.0, 0.0])
    np.testing.assert_allclose(clip_twist(small), small)


def test_ik_recovers_a_pose_from_fk_of_a_random_joint_vector() -> None:
    rng = np.random.default_rng(2024)
    for _ in range(8):
        q_true = random_q(rng)
        T_target = fk(q_true)
        q, ok = ik(T_target, q_true + rng.normal(0.0, 0.3, 6))
        assert ok
        T_reached = fk(q)
        assert np.linalg.norm(T_reached[:3, 3] - T_target[:3, 3]) < 1e-3
        assert math.degrees(rotation_angle_rad(T_reached[:3, :3], T_target[:3, :3])) < 0.1
        assert jaco2.within_limits(q)


def test_ik_reports_an_unreachable_pose() -> None:
    T_far = np.eye(4)
    T_far[:3, 3] = [1.5, 0.0, 0.3]  # reach is about 0.9 m
    q, ok = ik(T_far, np.radians([170.0, 185.0, 75.0, -25.0, 80.0, 145.0]), restarts=2)
    assert not ok
    assert jaco2.within_limits(q)
