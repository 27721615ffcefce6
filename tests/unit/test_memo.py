"""The per-step shortcuts of the station's hot path (issue 12): the one-entry memo (a hit on equal input bytes,
a miss on any change, results the caller cannot spoil), the memoised matrix_to_quat and arm_segments equal to
their uncached functions, and min_distance's scalar path equal to segment_distances + argmin."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_common import geometry
from hrc_common.distance import min_distance, segment_distances
from hrc_common.geometry import matrix_to_quat, quat_normalize, quat_to_matrix
from hrc_common.memo import LastCall
from hrc_tool.human.skeleton import JOINT_INDEX, N_JOINTS
from hrc_tool.robot import jaco2
from hrc_tool.safety import ssm


def test_last_call_hits_on_equal_bytes_and_misses_on_any_change():
    calls = []

    @LastCall
    def doubled(x):
        calls.append(x.copy())
        return 2.0 * x

    a = np.array([1.0, 2.0, 3.0])
    np.testing.assert_array_equal(doubled(a), [2.0, 4.0, 6.0])
    np.testing.assert_array_equal(doubled(a.copy()), [2.0, 4.0, 6.0])     # equal values, another array: a hit
    np.testing.assert_array_equal(doubled([1, 2, 3]), [2.0, 4.0, 6.0])     # ints as float64: the same bytes
    assert (doubled.hits, doubled.misses, len(calls)) == (2, 1, 1)
    np.testing.assert_array_equal(doubled(np.array([1.0, 2.0, 3.0 + 1e-15])), [2.0, 4.0, 6.0 + 2e-15])
    assert (doubled.hits, doubled.misses) == (2, 2)
    doubled(np.array([[1.0, 2.0, 3.0]]))                                    # same bytes, other shape: a miss
    assert doubled.misses == 3
    doubled(np.array([0.0]))
    doubled(np.array([-0.0]))                                               # -0.0 is other bytes: a miss
    assert doubled.misses == 5


def test_last_call_result_cannot_be_changed_through_a_caller():
    memo = LastCall(lambda x: x + 1.0)
    out = memo(np.zeros(2))
    out[:] = 99.0
    again = memo(np.zeros(2))
    assert memo.hits == 1
    np.testing.assert_array_equal(again, [1.0, 1.0])
    again[0] = -5.0
    np.testing.assert_array_equal(memo(np.zeros(2)), [1.0, 1.0])
    memo.clear()
    assert (memo.hits, memo.misses) == (0, 0)
    memo(np.zeros(2))
    assert memo.misses == 1


def test_memoised_matrix_to_quat_equals_the_eigendecomposition_bit_for_bit():
    rng = np.random.default_rng(12)
    quats = quat_normalize(rng.normal(size=(200, 4)))
    mats = quat_to_matrix(quats)
    for R in mats:
        first = matrix_to_quat(R)
        np.testing.assert_array_equal(first, geometry._matrix_to_quat(R))
        np.testing.assert_array_equal(matrix_to_quat(R.copy()), first)             # the hit returns the same bits
    T = np.eye(4)
    T[:3, :3] = mats[0]
    np.testing.assert_array_equal(matrix_to_quat(T[:3, :3]), geometry._matrix_to_quat(mats[0]))   # a view
    with pytest.raises(IndexError, match="index"):
        matrix_to_quat(np.zeros(3))


def test_memoised_arm_segments_follow_the_joints():
    q0 = np.array([4.80, 2.92, 1.0, 4.2, 1.44, 1.32])
    q1 = q0 + np.array([0.0, 1e-9, 0.0, 0.0, 0.0, 0.0])
    s0, s1 = ssm.arm_segments(q0), ssm.arm_segments(q1)
    frames = jaco2.fk_all(q1)
    np.testing.assert_array_equal(s1[:, 1], frames[1:, :3, 3])
    np.testing.assert_array_equal(s0, ssm._arm_segments(q0))
    assert not np.array_equal(s0, s1)                       # a 1 nrad change of the shoulder: another answer
    np.testing.assert_array_equal(ssm.arm_segments(q0), s0)


def _reference(robot, human):
    d = segment_distances(robot[:, None, 0], robot[:, None, 1], human[None, :, 0], human[None, :, 1])
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    return float(d[i, j]), int(i), int(j)


def test_min_distance_scalar_path_equals_the_vectorised_rule():
    # Bit-identical on this machine (the same operations in the same order); a tolerance across CPUs.
    rng = np.random.default_rng(7)
    for k in range(1200):
        robot = rng.normal(size=(int(rng.integers(1, 8)), 2, 3)) * rng.choice([0.01, 0.3, 1.0])
        human = rng.normal(size=(int(rng.integers(1, 3)), 2, 3)) * 0.5
        if k % 6 == 1:
            human[:, 1] = human[:, 0]                                    # hands as points
        elif k % 6 == 2:
            robot[0, 1] = robot[0, 0]                                    # a degenerate link
        elif k % 6 == 3:
            human[0] = robot[0] + 0.05                                   # parallel to a link
        elif k % 6 == 4:
            robot[-1], human = robot[0], np.concatenate([human, human])  # exact ties: the first pair wins
        elif k % 6 == 5:
            robot, human = np.round(robot, 1), np.round(human, 1)       # on a grid: many equal distances
        d, i, j = min_distance(robot, human)
        d_ref, i_ref, j_ref = _reference(robot, human)
        assert d == pytest.approx(d_ref, rel=1e-12, abs=1e-15)
        assert (i, j) == (i_ref, j_ref)


def test_min_distance_tie_goes_to_the_first_pair_and_nan_is_reported():
    link = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    robot = np.concatenate([link, link, link + [0.0, 0.0, 5.0]])
    hand = np.array([[[0.5, 1.0, 0.0], [0.5, 1.0, 0.0]]])
    assert min_distance(robot, hand) == (1.0, 0, 0)
    bad = hand.copy()
    bad[0, 0, 0] = np.nan
    d, i, j = min_distance(robot, np.concatenate([hand, bad]))
    assert np.isnan(d) and (i, j) == (0, 1)


def test_photo_guard_equals_footprint_distance_on_yawed_wps():
    rng = np.random.default_rng(3)
    p = ssm.SsmParams()
    xyz = np.column_stack([rng.uniform(0.3, 0.6, 5), rng.uniform(-0.4, 0.4, 5), np.full(5, 0.02)])
    yaw = rng.uniform(-np.pi, np.pi, 5)
    m = ssm.SafetyMonitor(p)
    m.set_workpieces(xyz, yaw)
    n_blocked = 0
    for k in range(300):
        joints = np.full((N_JOINTS, 3), np.nan)
        hands = rng.uniform([0.25, -0.45, 0.0], [0.65, 0.45, 0.4], size=(2, 3))
        joints[JOINT_INDEX["left_hand"]], joints[JOINT_INDEX["right_hand"]] = hands
        m.set_human(float(k), joints)
        expected = tuple(j for j in range(5) if any(
            h[2] - xyz[j, 2] <= p.photo_clearance_height_m
            and ssm.footprint_distance(h[:2], xyz[j, :2], float(yaw[j]), p.wp_half_extent_m) <= p.photo_clearance_m
            for h in hands))
        assert m.blocked(float(k)) == expected
        n_blocked += len(expected)
    assert 30 < n_blocked < 1200                    # both outcomes exercised
