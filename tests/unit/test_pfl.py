"""Power and force limiting: the ISO/TS 15066 Annex A formulas by hand, the JACO2's effective mass against
its URDF (and pybullet's mass matrix), the body capsules, and the monitor's pfl / hybrid modes: caps, SSM for
the head, neck (and trunk in hybrid), the clamping guard."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hrc_common.distance import segment_distance
from hrc_common.errors import InputError
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS
from hrc_tool.robot import jaco2
from hrc_tool.safety import pfl
from hrc_tool.safety.body import RegionRadii, body_capsules, closest_points
from hrc_tool.safety.ssm import SafetyMonitor, SafetyReason, SsmParams, arm_segments

Q_SCENE_HOME = np.radians([168.8, 184.3, 73.5, -23.5, 82.0, 145.3])   # table1's home: EE at (0.30, 0, 0.35), last link vertical
M_HALF = 4.332 / 2.0   # the URDF's moving links: 0.75 + 0.99 + 0.45 + 0.55 + 0.43 + 1.16 + 2 x 0.001 (ee, camera) kg, halved


# --- the body model and the formulas ---


def test_hand_transient_force_limited_by_hand():
    # F = 2 x 140 = 280 N, k = 75 N/mm, m_H = 0.6 kg, m_R = 2 kg: mu = 1 / (1/0.6 + 1/2) = 0.461538 kg,
    # sqrt(mu k) = sqrt(0.461538 * 75000) = 186.052 N s/m, v = 280 / 186.052 = 1.50496 m/s
    # (pressure: 2 x 190 N/cm^2 x 1 cm^2 = 380 N -> 2.0424 m/s, not governing).
    assert pfl.reduced_mass(0.6, 2.0) == pytest.approx(0.461538, abs=1e-6)
    assert pfl.transient_speed_limit("hand", 2.0) == pytest.approx(1.50496, abs=1e-5)


def test_pressure_limited_cases_by_hand():
    # Hand, A = 0.5 cm^2: 2 x 190 x 0.5 = 190 N < 280 N -> 190 / 186.052 = 1.02122 m/s.
    assert pfl.transient_speed_limit("hand", 2.0, contact_area_cm2=0.5) == pytest.approx(1.02122, abs=1e-5)
    # Chest, A = 1 cm^2: 2 x 120 = 240 N < 2 x 140 = 280 N; mu = 1 / (1/40 + 1/2) = 1.904762 kg,
    # sqrt(mu 25000) = 218.218, v = 240 / 218.218 = 1.09982 m/s.
    assert pfl.transient_speed_limit("chest", 2.0) == pytest.approx(1.09982, abs=1e-5)


def test_no_transient_contact_with_skull_and_face_and_the_monitor_regions():
    for region in ("skull_forehead", "face", "head"):
        assert pfl.transient_speed_limit(region, 2.0) == 0.0
    # The neck has transient values in Table A.2 (2 x 150 N, 2 x 140 N/cm^2): mu = 1 / (1/1.2 + 1/2) = 0.75,
    # sqrt(0.75 * 50000) = 193.649, pressure governs: 280 / 193.649 = 1.44592 m/s.
    assert pfl.transient_speed_limit("neck", 2.0) == pytest.approx(1.44592, abs=1e-5)
    # The trunk is the lowest of chest, belly, back: the chest's 1.09982 (belly: 220 / sqrt(1.904762 * 10000)
    # = 1.59406; back: min(420, 320) / sqrt(1.904762 * 35000) = 1.24722).
    assert pfl.transient_speed_limit("trunk", 2.0) == pytest.approx(1.09982, abs=1e-5)
    assert pfl.transient_speed_limit("forearm", 2.0) == pfl.transient_speed_limit("lower_arm", 2.0)


def test_an_infinitely_heavy_robot_leaves_the_body_mass_alone():
    # mu = m_H: hand 280 / sqrt(0.6 * 75000) = 1.31993 m/s.
    assert pfl.transient_speed_limit("hand", math.inf) == pytest.approx(1.31993, abs=1e-5)


def test_bad_inputs_are_refused():
    with pytest.raises(InputError, match="unknown body region 'elbow'"):
        pfl.transient_speed_limit("elbow", 2.0)
    with pytest.raises(InputError, match="masses must be > 0 kg"):
        pfl.transient_speed_limit("hand", 0.0)
    with pytest.raises(InputError, match="contact_area_cm2 must be > 0"):
        pfl.transient_speed_limit("hand", 2.0, contact_area_cm2=0.0)
    with pytest.raises(InputError, match="q must be 6 finite joint positions"):
        pfl.robot_effective_mass([0.0] * 5)


def test_every_region_transient_limit_is_twice_its_quasi_static_one():
    for r in pfl.BODY_REGIONS.values():
        assert r.transient_force_n == (2.0 * r.force_n if r.transient else 0.0)
        assert r.transient_pressure_ncm2 == (2.0 * r.pressure_ncm2 if r.transient else 0.0)
    assert {n for n, r in pfl.BODY_REGIONS.items() if not r.transient} == {"skull_forehead", "face"}


# --- the robot's effective mass ---


def test_urdf_chain_equals_the_dh_model():
    model = pfl.load_mass_model()
    rng = np.random.default_rng(1)
    signs = np.array([row.sign for row in jaco2.JACO2.dh])
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 6)
        frames, dh = model.frames(q), jaco2.fk_all(q)
        np.testing.assert_allclose(frames[-1], dh[6], atol=1e-9)
        axes, points = model.joint_axes_points(frames)
        np.testing.assert_allclose(axes, signs[:, None] * dh[:6, :3, 2], atol=1e-9)
        np.testing.assert_allclose(points, dh[:6, :3, 3], atol=1e-9)


def test_simple_effective_mass_is_half_the_moving_links_plus_the_payload():
    assert pfl.robot_effective_mass(Q_SCENE_HOME) == pytest.approx(M_HALF, abs=1e-12)
    assert pfl.robot_effective_mass(Q_SCENE_HOME, payload_kg=0.5) == pytest.approx(M_HALF + 0.5, abs=1e-12)


def test_mass_matrix_equals_pybullets():
    pb = pytest.importorskip("pybullet")
    client = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(pfl.URDF_PATH), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=client)
        model = pfl.load_mass_model()
        for q in (Q_SCENE_HOME, np.array([4.80, 2.92, 1.0, 4.2, 1.44, 1.32])):
            M_pb = np.array(pb.calculateMassMatrix(body, [float(v) for v in q], physicsClientId=client))
            np.testing.assert_allclose(model.mass_matrix(q), M_pb, atol=1e-6)
    finally:
        pb.disconnect(client)


def test_reflected_mass_conservative_max_and_a_point_on_the_base_axis():
    ee = jaco2.fk(Q_SCENE_HOME)[:3, 3]
    down = pfl.reflected_mass(Q_SCENE_HOME, ee, (0.0, 0.0, -1.0), 5)
    side = pfl.reflected_mass(Q_SCENE_HOME, ee, (0.0, 1.0, 0.0), 5)
    assert 0.0 < side < down < M_HALF     # light sideways at the wrist, heavier along the arm's lift
    assert pfl.robot_effective_mass(Q_SCENE_HOME, ee, (0.0, 0.0, -1.0), 5) == pytest.approx(M_HALF, abs=1e-12)
    # A point on joint 1's axis cannot be moved by joint 1 alone: infinite mass, so the simple one is not the max.
    assert pfl.reflected_mass(Q_SCENE_HOME, (0.0, 0.0, 0.2), (1.0, 0.0, 0.0), 0) == math.inf
    # Heavier with a payload.
    assert pfl.reflected_mass(Q_SCENE_HOME, ee, (0.0, 1.0, 0.0), 5, payload_kg=1.0) > side


# --- body capsules and closest points ---


def _skeleton(**joints: tuple[float, float, float]) -> np.ndarray:
    out = np.full((N_JOINTS, 3), np.nan)
    for name, xyz in joints.items():
        out[JOINT_INDEX[name]] = xyz
    return out


def test_body_capsules_leave_out_untracked_joints():
    caps = body_capsules(_skeleton(right_hand=(1, 0, 0), right_elbow=(1, 0.3, 0), head=(1, 0, 1)), RegionRadii())
    assert caps.regions == ("hand", "forearm", "head")
    np.testing.assert_array_equal(caps.segments[1], [[1, 0.3, 0], [1, 0, 0]])
    assert caps.radii.tolist() == [0.06, 0.05, 0.12]
    full = body_capsules(_skeleton(neck=(1, 0, 0.8), torso=(1, 0, 0.5), left_hip=(1, 0.1, 0.2), right_hip=(1, -0.1, 0.2),
                                   right_hand=(0.5, 0, 0.1)), RegionRadii())
    assert full.regions == ("hand", "trunk", "trunk")
    np.testing.assert_allclose(full.segments[2], [[1, 0, 0.5], [1, 0, 0.2]])


def test_closest_points_match_the_scalar_distance():
    rng = np.random.default_rng(7)
    segs = rng.normal(size=(12, 2, 3))
    segs[2, 1] = segs[2, 0]            # a point
    segs[3] = segs[4] + 0.2            # parallel
    d, s, t = closest_points(segs[:, None, 0], segs[:, None, 1], segs[None, :, 0], segs[None, :, 1])
    for i in range(12):
        for j in range(12):
            assert d[i, j] == pytest.approx(segment_distance(segs[i, 0], segs[i, 1], segs[j, 0], segs[j, 1]), abs=1e-9)
            a = segs[i, 0] + s[i, j] * (segs[i, 1] - segs[i, 0])
            b = segs[j, 0] + t[i, j] * (segs[j, 1] - segs[j, 0])
            assert np.linalg.norm(a - b) == pytest.approx(d[i, j], abs=1e-9)


# --- the monitor's modes ---


FAR_HAND = (1.2, 0.6, 0.3)


def _monitor(mode: str, skeleton: np.ndarray, prev: np.ndarray | None = None, **params: float) -> SafetyMonitor:
    """At t = 1 s, the arm at the scene's home; ``prev`` (default: the same skeleton) 1/30 s before."""
    m = SafetyMonitor(SsmParams(safety_mode=mode, **params))
    m.set_joints(1.0, Q_SCENE_HOME)
    m.set_human(1.0 - 1.0 / 30.0, skeleton if prev is None else prev)
    m.set_human(1.0, skeleton)
    return m


def _below_ee(gap_m: float) -> tuple[float, float, float]:
    """A point straight below the EE (the last link points down) ``gap_m`` below its tip."""
    ee = arm_segments(Q_SCENE_HOME)[-1, 1]
    return (float(ee[0]), float(ee[1]), float(ee[2] - gap_m))


def test_pfl_lets_the_arm_work_next_to_a_still_hand_that_ssm_stops_for():
    # Hand sphere 0.11 m below the EE: capsule separation 0.11 - 0.05 - 0.06 = 0 (touching the PFL hand sphere);
    # SSM's forearm capsule: 0.11 - 0.05 - 0.05 = 0.01 m < S_0.
    sk = _skeleton(right_hand=_below_ee(0.11))
    cmd = np.array([0.0, 0.0, -0.2, 0.0, 0.0, 0.0])    # 0.2 m/s straight at the hand
    ssm = _monitor("ssm", sk)
    ssm.set_twist(1.0, cmd)
    assert ssm.step(1.0).reason is SafetyReason.PROTECTIVE_STOP
    m = _monitor("pfl", sk)
    m.set_twist(1.0, cmd)
    out = m.step(1.0)
    assert out.reason is SafetyReason.FREE and np.array_equal(out.twist, cmd) and out.mode == "pfl"
    # The nearest PFL region is the hand (its sphere touches the link): its cap with m_R = M/2 (the reflected
    # mass downwards, 1.98 kg, is lower): 280 / sqrt(0.6 * 2.166 / 2.766 * 75000) = 1.49159 m/s.
    assert out.pfl_limit_mps == pytest.approx(1.49159, abs=1e-5) and out.region == "" and not out.pfl_exceeded
    assert out.separation_m == math.inf    # no SSM region (head, neck) tracked


@pytest.mark.parametrize("hand_mps", [1.2, 1.4, 1.6])
def test_pfl_caps_the_relative_speed(hand_mps):
    """The hand rises at ``hand_mps`` towards the EE while the arm is commanded down at 0.2 m/s: arm speed
    towards it x scale + hand speed = the hand's cap (or zero when the hand alone exceeds it)."""
    gap = 0.2
    sk = _skeleton(right_hand=_below_ee(gap))
    prev = _skeleton(right_hand=_below_ee(gap + hand_mps / 30.0))
    m = _monitor("pfl", sk, prev)
    cmd = np.array([0.0, 0.0, -0.2, 0.0, 0.0, 0.0])
    m.set_twist(1.0, cmd)
    out = m.step(1.0)
    limit = pfl.transient_speed_limit("hand", pfl.robot_effective_mass(Q_SCENE_HOME, _below_ee(0.0), (0, 0, -1), 5))
    assert out.pfl_limit_mps == pytest.approx(limit, rel=1e-9)
    qdot = jaco2.dls_velocity(Q_SCENE_HOME, cmd, 0.02)
    arm_down = -float((jaco2.jacobian(Q_SCENE_HOME) @ qdot)[2])   # the EE's speed towards the hand
    if hand_mps + arm_down <= limit:
        assert out.reason is SafetyReason.FREE
    elif hand_mps < limit:
        assert out.reason is SafetyReason.PFL_LIMITED and out.region == "hand"
        assert out.scale * arm_down + hand_mps == pytest.approx(limit, rel=1e-6)
        np.testing.assert_allclose(out.twist, cmd * out.scale)
    else:
        assert out.reason is SafetyReason.PFL_LIMITED and out.scale == 0.0 and not np.any(out.twist)
        assert out.pfl_exceeded
    # Moving away from the rising hand is never capped.
    m.set_twist(1.0, -cmd)
    assert m.step(1.0).reason is SafetyReason.FREE


def test_one_sample_counts_as_an_approach_at_the_human_speed():
    m = SafetyMonitor(SsmParams(safety_mode="pfl"))
    m.set_joints(1.0, Q_SCENE_HOME)
    m.set_human(1.0, _skeleton(right_hand=_below_ee(0.2)))
    m.set_twist(1.0, np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0]))
    out = m.step(1.0)      # v_h = 1.6 m/s > the hand's 1.49: the arm may not close in
    assert out.reason is SafetyReason.PFL_LIMITED and out.scale == 0.0 and out.pfl_exceeded


def test_head_keeps_ssm_in_pfl_and_trunk_is_ssm_only_in_hybrid():
    head = _skeleton(right_hand=FAR_HAND, head=_below_ee(0.05 + 0.12 + 0.1))      # head sphere 0.1 m from the link
    cmd = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    for mode in ("pfl", "hybrid"):
        m = _monitor(mode, head)
        m.set_twist(1.0, cmd)
        out = m.step(1.0)
        assert out.reason is SafetyReason.PROTECTIVE_STOP and out.region == "head"
        assert out.separation_m == pytest.approx(0.1, abs=1e-9)
    trunk = _skeleton(right_hand=FAR_HAND, neck=_below_ee(0.05 + 0.15 + 0.2), torso=_below_ee(0.05 + 0.15 + 0.4))
    hybrid = _monitor("hybrid", trunk)
    hybrid.set_twist(1.0, cmd)
    assert hybrid.step(1.0).reason is SafetyReason.PROTECTIVE_STOP    # trunk 0.2 m < S_0 = 0.2372 m
    both = _monitor("pfl", trunk)
    both.set_twist(1.0, cmd)
    out = both.step(1.0)     # the neck-head capsule is not tracked (no head): the trunk is PFL here
    assert out.reason is SafetyReason.FREE


def test_clamp_guard_refuses_closing_and_lets_opening_pass():
    # A WP top 0.08 m under the EE link's underside (centre z = EE z - 0.05 - 0.08 - 0.02), the hand on it.
    ee = arm_segments(Q_SCENE_HOME)[-1, 1]
    wp = (float(ee[0]), float(ee[1]), float(ee[2] - 0.05 - 0.08 - 0.02))
    hand = (float(ee[0]), float(ee[1]), float(ee[2] - 0.05 - 0.04))
    sk = _skeleton(right_hand=hand, right_elbow=(float(ee[0]) + 0.25, float(ee[1]), hand[2]))
    for mode in ("pfl", "hybrid"):
        m = _monitor(mode, sk)
        m.set_workpieces([wp], [0.0])
        m.set_twist(1.0, np.array([0.0, 0.0, -0.02, 0.0, 0.0, 0.0]))
        out = m.step(1.0)
        assert out.reason is SafetyReason.CLAMP_GUARD and not np.any(out.twist) and out.region in ("hand", "forearm")
        m.set_twist(1.0, np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]))
        assert m.step(1.0).reason is SafetyReason.FREE
    # Without the WP the table (z = 0) is 0.3 m below the link: no clamping, the slow approach passes the cap.
    m = _monitor("pfl", sk)
    m.set_twist(1.0, np.array([0.0, 0.0, -0.02, 0.0, 0.0, 0.0]))
    assert m.step(1.0).reason is SafetyReason.FREE


def test_ssm_outputs_carry_the_defaults():
    m = _monitor("ssm", _skeleton(right_hand=FAR_HAND))
    m.set_twist(1.0, np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0]))
    out = m.step(1.0)
    assert out.reason is SafetyReason.FREE and out.mode == "ssm" and out.region == "" and out.pfl_limit_mps == math.inf


# --- directed robot speed in the collaborative modes' SSM (ssm_speed) ---


def _head_beside(gap_m: float) -> np.ndarray:
    """The head sphere ``gap_m`` (surface to surface) level with the EE link's tip, on the far side from the base (+x)."""
    tip = arm_segments(Q_SCENE_HOME)[-1, 1]
    return _skeleton(right_hand=FAR_HAND, head=(float(tip[0]) + 0.05 + 0.12 + gap_m, float(tip[1]), float(tip[2])))


def test_directed_ssm_lets_the_arm_recede_inside_s0_and_stops_an_approach():
    # Head 0.1 m beyond the tip: inside S_0 = 1.6 * (0.067 + 0.05) + 0.05 = 0.2372 m; "up" = back towards the base.
    up = np.array([-0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    m = _monitor("hybrid", _head_beside(0.1))
    m.set_twist(1.0, up)
    out = m.step(1.0)
    assert out.reason is SafetyReason.FREE and np.array_equal(out.twist, up)
    m.set_twist(1.0, -up)
    out = m.step(1.0)
    assert out.reason is SafetyReason.PROTECTIVE_STOP and out.region == "head" and not np.any(out.twist)
    # The formula's letter (ssm_speed: total) stops both.
    total = _monitor("hybrid", _head_beside(0.1), ssm_speed="total")
    total.set_twist(1.0, up)
    assert total.step(1.0).reason is SafetyReason.PROTECTIVE_STOP
    # Receding slower than retreat_min_mps inside S_0 is not enough.
    slow = _monitor("hybrid", _head_beside(0.1), retreat_min_mps=0.06)
    slow.set_twist(1.0, up)
    assert slow.step(1.0).reason is SafetyReason.PROTECTIVE_STOP


def test_directed_ssm_scales_to_the_speed_towards_the_head():
    """Outside S_0 the twist straight at the head is scaled so that the tip's speed towards it (plus what the last
    link's turning adds at its surface) is v_max(S); computed here from jaco2's Jacobian."""
    gap = 0.3
    params = SsmParams(safety_mode="hybrid")
    v_max = params.max_speed(gap, 0.0)
    assert 0.0 < v_max < 0.2
    cmd = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    m = _monitor("hybrid", _head_beside(gap))
    m.set_twist(1.0, cmd)
    out = m.step(1.0)
    jac = jaco2.jacobian(Q_SCENE_HOME)
    qdot = jaco2.dls_velocity(Q_SCENE_HOME, cmd, 0.02)
    towards = float((jac[:3] @ qdot)[0]) + 0.05 * float(np.linalg.norm(jac[3:] @ qdot))
    assert out.reason is SafetyReason.SCALED and out.region == "head"
    assert out.separation_m == pytest.approx(gap, abs=1e-6)
    v_max = params.max_speed(out.separation_m, 0.0)
    assert out.scale == pytest.approx(v_max / towards, rel=1e-5)
    np.testing.assert_allclose(out.twist, cmd * out.scale)
    # Sideways, the tip does not close on the head beside it: at most the turning term, far below v_max.
    side = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    m.set_twist(1.0, side)
    assert m.step(1.0).reason is SafetyReason.FREE
    # ssm_speed: total scales the whole twist's speed instead: v_max / 0.2.
    t = _monitor("hybrid", _head_beside(gap), ssm_speed="total")
    t.set_twist(1.0, cmd)
    assert t.step(1.0).scale == pytest.approx(v_max / 0.2, rel=1e-9)
    assert out.scale > v_max / 0.2     # the tip's speed towards the head is below the twist's 0.2 m/s


def test_ssm_speed_is_checked():
    with pytest.raises(ValueError, match="ssm_speed"):
        SsmParams(ssm_speed="projected")
