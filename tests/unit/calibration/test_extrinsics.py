"""Extrinsics YAML format and the look-at optical frame (checked against pybullet's view matrix)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from hrc_calibration.extrinsics import (
    Extrinsics,
    ExtrinsicsError,
    extrinsics_from_dict,
    load_extrinsics,
    look_at_optical,
    matrix_to_quat,
    quat_to_matrix,
    save_extrinsics,
)
from hrc_tool.sim.render import CameraSpec, T_world_camera_from_view, view_matrix


def test_look_at_matches_pybullet_view_matrix():
    cam = CameraSpec(eye_m=(0.45, -1.0, 1.15), target_m=(0.45, 0.0, 0.0))
    expected = T_world_camera_from_view(view_matrix(cam))
    np.testing.assert_allclose(look_at_optical(cam.eye_m, cam.target_m), expected, atol=1e-6)


def test_look_at_axes_by_hand():
    # Camera at the origin looking along +x with z up: optical z = +x, x (right) = -y, y (down) = -z.
    T = look_at_optical((0, 0, 0), (2, 0, 0))
    np.testing.assert_allclose(T[:3, :3], [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)


def test_look_at_rejects_degenerate():
    with pytest.raises(ExtrinsicsError, match="parallel"):
        look_at_optical((0, 0, 1), (0, 0, 0))


@pytest.mark.parametrize("q", [(0, 0, 0, 1), (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0.5, -0.5, 0.5, 0.5), (0.1, 0.7, -0.2, 0.3)])
def test_quaternion_round_trip(q):
    q = np.asarray(q, float) / np.linalg.norm(q)
    back = matrix_to_quat(quat_to_matrix(q))
    assert np.isclose(abs(np.dot(back, q)), 1.0)
    assert back[3] >= 0


def test_save_load_round_trip(tmp_path):
    T = look_at_optical((0.45, -1.0, 1.15), (0.45, 0.0, 0.0))
    ext = Extrinsics("robot_base", "camera_color_optical_frame", T, "sim_ground_truth", {"translation_m": 0.001})
    path = save_extrinsics(ext, tmp_path / "cam.yaml", comment="test")
    assert path.read_text().startswith("# test\n")
    back = load_extrinsics(path)
    np.testing.assert_allclose(back.T_parent_child, T, atol=1e-12)
    assert (back.parent_frame, back.child_frame, back.method) == ("robot_base", "camera_color_optical_frame", "sim_ground_truth")
    assert back.residual == {"translation_m": 0.001}


@pytest.mark.parametrize(("field", "value", "message"), [
    ("format", "other", "format"),
    ("format_version", 2, "format_version"),
    ("parent_frame", "", "parent_frame"),
    ("translation_m", [0, 0], "translation_m"),
    ("translation_m", [0, float("nan"), 0], "translation_m"),
    ("rotation_xyzw", [0, 0, 0, 2], "unit quaternion"),
    ("rotation_xyzw", "x", "rotation_xyzw"),
])
def test_bad_fields_are_named(field, value, message):
    doc = Extrinsics("robot_base", "cam", np.eye(4)).to_dict()
    doc[field] = value
    with pytest.raises(ExtrinsicsError, match=message):
        extrinsics_from_dict(doc, "cam.yaml")


def test_unreadable_and_bad_yaml(tmp_path):
    with pytest.raises(ExtrinsicsError, match="cannot read"):
        load_extrinsics(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [1, 2\n")
    with pytest.raises(ExtrinsicsError, match="not valid YAML"):
        load_extrinsics(bad)
    bad.write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ExtrinsicsError, match="mapping"):
        load_extrinsics(bad)
