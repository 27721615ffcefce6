"""hrc_common.geometry: hand-computed rotations and the matrix log map as a reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc_common.geometry import (
    limit_twist,
    quat_from_rotation_vector,
    quat_from_rpy,
    quat_to_matrix,
    rotation_vector_between,
    yaw_of_quats,
)


def _log_map_reference(q_from, q_to):
    """exp([e]) R_from = R_to solved with rotation matrices (the textbook log map)."""
    r = quat_to_matrix(np.asarray(q_to)) @ quat_to_matrix(np.asarray(q_from)).T
    angle = np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2.0 * np.sin(angle))
    return angle * axis


def test_hand_computed_rotation_vectors():
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(rotation_vector_between(identity, identity), np.zeros(3), atol=1e-15)
    z90 = np.array([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(rotation_vector_between(identity, z90), [0.0, 0.0, np.pi / 2], atol=1e-12)
    np.testing.assert_allclose(rotation_vector_between(z90, identity), [0.0, 0.0, -np.pi / 2], atol=1e-12)
    x180 = np.array([1.0, 0.0, 0.0, 0.0])
    assert np.linalg.norm(rotation_vector_between(identity, x180)) == pytest.approx(np.pi, abs=1e-12)
    # q and -q are the same rotation: the shorter way either way.
    np.testing.assert_allclose(rotation_vector_between(identity, -z90), [0.0, 0.0, np.pi / 2], atol=1e-12)


unit_quats = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: 0.1 < np.linalg.norm(q)).map(
    lambda q: np.asarray(q) / np.linalg.norm(q))


@settings(max_examples=300, deadline=None)
@given(unit_quats, unit_quats)
def test_rotation_vector_agrees_with_the_matrix_log_map_and_turns_from_onto_to(q_from, q_to):
    e = rotation_vector_between(q_from, q_to)
    if np.pi - np.linalg.norm(e) > 1e-4:  # away from the half turn, where the axis sign is free
        # arccos of the trace loses ~1e-8 rad near zero: the reference is the less precise of the two.
        np.testing.assert_allclose(e, _log_map_reference(q_from, q_to), atol=1e-7)
    turned = quat_to_matrix(quat_from_rotation_vector(e)) @ quat_to_matrix(q_from)
    np.testing.assert_allclose(turned, quat_to_matrix(q_to), atol=1e-9)


def test_yaw_of_quats():
    qs = np.array([quat_from_rpy(0.0, 0.0, y) for y in (-2.0, 0.0, 0.3, 3.0)])
    np.testing.assert_allclose(yaw_of_quats(qs), [-2.0, 0.0, 0.3, 3.0], atol=1e-12)
    # A WP lying tilted keeps the yaw of its x axis.
    np.testing.assert_allclose(yaw_of_quats(quat_from_rpy(0.2, -0.1, 1.0)[None]), [1.0], atol=1e-12)


def test_limit_twist_refuses_a_twist_that_is_not_six_values():
    with pytest.raises(ValueError, match="6 values"):
        limit_twist([0.1, 0.2, 0.3], 0.2, 1.0, jointly=False)
