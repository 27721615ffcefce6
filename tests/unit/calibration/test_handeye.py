"""Eye-to-hand calibration core: every OpenCV method on synthetic pairs with a known ground truth, the
residuals, the pick, bad input, and the sample file."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from hrc_calibration import handeye as he
from hrc_calibration.extrinsics import load_extrinsics, look_at_optical, save_extrinsics


def rotation(rvec: np.ndarray) -> np.ndarray:
    return cv2.Rodrigues(np.asarray(rvec, dtype=float).reshape(3, 1))[0]


def random_rotation_vector(rng: np.random.Generator, angle_rad: float) -> np.ndarray:
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis) * angle_rad


def setup(rng: np.random.Generator, n: int = 20) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """(X = T_base_camera, Y = T_ee_target, T_base_ee list, noise-free T_camera_target list).

    A camera ~1.5 m from a random point above the table looking at it, a target 2-8 cm off the EE and
    tilted, EE poses spread over 0.4 x 0.3 x 0.3 m, each turned up to 35 deg about a random axis from
    pointing down."""
    look = np.array([0.45, -0.2, 0.2]) + rng.uniform(-0.1, 0.1, 3)
    eye = look + np.array([rng.uniform(-0.5, 0.5), -1.0, 1.0])
    X = look_at_optical(eye, look)
    Y = np.eye(4)
    Y[:3, :3] = rotation(random_rotation_vector(rng, np.radians(rng.uniform(10, 40))))
    Y[:3, 3] = rng.uniform(0.02, 0.08, 3) * rng.choice([-1, 1], 3)
    G, C = [], []
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = rotation(random_rotation_vector(rng, np.radians(rng.uniform(10, 35)))) @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = look + rng.uniform([-0.2, -0.15, -0.1], [0.2, 0.15, 0.2])
        G.append(T)
        C.append(np.linalg.inv(X) @ T @ Y)
    return X, Y, G, C


def perturb(rng: np.random.Generator, T: np.ndarray, deg: float, mm: float) -> np.ndarray:
    """T with a rotation of exactly ``deg`` about a random axis and a shift of exactly ``mm`` in a random
    direction, both in T's own frame."""
    N = np.eye(4)
    N[:3, :3] = rotation(random_rotation_vector(rng, np.radians(deg)))
    d = rng.normal(size=3)
    N[:3, 3] = d / np.linalg.norm(d) * mm / 1000.0
    return T @ N


# Noise: every T_camera_target turned by exactly 0.5 deg about a random axis and shifted by exactly 2 mm.
# Bounds: the worst over 30 seeds (0..29) was 37.3 mm (ANDREFF) / 0.73 deg (TSAI) for any method and
# 16.0 mm / 0.56 deg for the method picked by residual; 0.5 deg at ~1.5 m is ~13 mm, so these are the
# errors such noise implies with 20 samples. Bounds with some margin:
ANY_METHOD_BOUND = (45.0, 0.9)
PICKED_BOUND = (20.0, 0.65)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_method_recovers_the_ground_truth_without_noise(seed):
    X, Y, G, C = setup(np.random.default_rng(seed))
    result = he.solve(G, C)
    assert [m.method for m in result.results] == list(he.METHODS)
    for m in result.results:
        assert m.T_base_camera is not None and m.T_ee_target is not None, m.error
        np.testing.assert_allclose(m.T_base_camera, X, atol=1e-6, err_msg=m.method)
        np.testing.assert_allclose(m.T_ee_target, Y, atol=1e-6, err_msg=m.method)
        assert m.residual is not None and m.residual.rms_mm < 1e-3 and m.residual.rms_deg < 1e-4


@pytest.mark.parametrize("seed", [3, 4, 5, 6])
def test_methods_stay_within_the_stated_bounds_with_noise(seed):
    rng = np.random.default_rng(seed)
    X, _, G, C = setup(rng)
    result = he.solve(G, [perturb(rng, c, 0.5, 2.0) for c in C])
    for m in result.results:
        assert m.T_base_camera is not None
        mm, deg = he.transform_error(m.T_base_camera, X)
        assert mm < ANY_METHOD_BOUND[0] and deg < ANY_METHOD_BOUND[1], (m.method, mm, deg)
    assert result.best.T_base_camera is not None
    mm, deg = he.transform_error(result.best.T_base_camera, X)
    assert mm < PICKED_BOUND[0] and deg < PICKED_BOUND[1], (result.best.method, mm, deg)
    # the residual sees the noise: 0.5 deg per sample shows as ~0.5 deg RMS in every method's residual
    assert result.best.residual is not None and 0.2 < result.best.residual.rms_deg < 1.0


def test_pick_is_the_smallest_score_and_the_yaml_carries_it(tmp_path):
    rng = np.random.default_rng(7)
    _, _, G, C = setup(rng)
    result = he.solve(G, [perturb(rng, c, 0.3, 1.0) for c in C])
    scores = {m.method: m.residual.score_m(result.lever_m) for m in result.results if m.residual}
    assert result.best.method == min(scores, key=lambda k: scores[k])
    path = save_extrinsics(result.extrinsics(), tmp_path / "cam.yaml")
    ext = load_extrinsics(path)
    assert ext.method == f"hand_eye_{result.best.method.lower()}"
    assert ext.residual["translation_m"] == pytest.approx(result.best.residual.rms_mm / 1000.0)
    assert ext.residual["samples"] == 20.0
    np.testing.assert_allclose(ext.T_parent_child, result.best.T_base_camera, atol=1e-9)
    assert "<- picked" in result.table().splitlines()[2 + he.METHODS.index(result.best.method)]


def test_inverted_robot_poses_are_caught_and_named():
    _, _, G, C = setup(np.random.default_rng(8))
    with pytest.raises(he.CalibrationError, match=r"inconsistent.*look like T_ee_base; pass T_base_ee"):
        he.solve([np.linalg.inv(g) for g in G], C)


def test_inverted_target_poses_are_caught():
    _, _, G, C = setup(np.random.default_rng(9))
    with pytest.raises(he.CalibrationError, match=r"pairs are inconsistent.*not inverted"):
        he.solve(G, [np.linalg.inv(c) for c in C])


def test_too_few_samples():
    _, _, G, C = setup(np.random.default_rng(10), n=2)
    with pytest.raises(he.CalibrationError, match=r"only 2 usable samples.*need at least 3.*add samples"):
        he.solve(G, C)


def test_unseen_samples_are_dropped_and_count_against_the_minimum():
    _, _, G, C = setup(np.random.default_rng(11), n=4)
    with pytest.raises(he.CalibrationError, match=r"only 2 usable samples"):
        he.solve(G, [C[0], None, C[2], None])


def test_target_never_seen():
    _, _, G, _ = setup(np.random.default_rng(12), n=5)
    with pytest.raises(he.CalibrationError, match=r"never seen in 5 poses.*in the camera view"):
        he.solve(G, [None] * 5)


def test_mismatched_counts():
    _, _, G, C = setup(np.random.default_rng(13), n=6)
    with pytest.raises(he.CalibrationError, match=r"mismatched counts: 6 robot poses but 5 target poses"):
        he.solve(G, C[:5])


def test_nan_names_the_sample():
    _, _, G, C = setup(np.random.default_rng(14), n=6)
    C[3] = C[3].copy()
    C[3][0, 3] = np.nan
    with pytest.raises(he.CalibrationError, match=r"sample 3: T_camera_target: contains NaN.*re-record"):
        he.solve(G, C)


def test_pure_translation_is_degenerate():
    X, Y, G, _ = setup(np.random.default_rng(15), n=8)
    G = [g.copy() for g in G]
    for g in G:
        g[:3, :3] = G[0][:3, :3]
    C = [np.linalg.inv(X) @ g @ Y for g in G]
    with pytest.raises(he.CalibrationError, match=r"pure translation.*two different axes"):
        he.solve(G, C)


def test_rotation_about_one_axis_is_degenerate():
    X, Y, G, _ = setup(np.random.default_rng(16), n=8)
    axis = np.array([0.3, -0.2, 0.9])
    axis /= np.linalg.norm(axis)
    G = [g.copy() for g in G]
    for k, g in enumerate(G):
        g[:3, :3] = rotation(axis * np.radians(12.0 * k)) @ G[0][:3, :3]
    C = [np.linalg.inv(X) @ g @ Y for g in G]
    with pytest.raises(he.CalibrationError, match=r"about \(nearly\) one axis.*move the arm about another axis"):
        he.solve(G, C)


def test_unknown_method():
    _, _, G, C = setup(np.random.default_rng(17), n=5)
    with pytest.raises(he.CalibrationError, match=r"unknown methods \['FOO'\]"):
        he.solve(G, C, methods=["TSAI", "FOO"])


def test_verify_reports_the_error_of_a_wrong_calibration():
    X, Y, G, C = setup(np.random.default_rng(18), n=10)
    shifted = X.copy()
    shifted[:3, 3] += [0.003, 0.0, 0.004]           # 5 mm off
    r = he.verify(shifted, Y, G, C)
    assert r.rms_mm == pytest.approx(5.0, abs=1e-6) and r.max_mm == pytest.approx(5.0, abs=1e-6)
    assert r.rms_deg == pytest.approx(0.0, abs=1e-6)


def test_sample_file_round_trip_and_offline_solve(tmp_path):
    X, Y, G, C = setup(np.random.default_rng(19), n=8)
    C_seen: list[np.ndarray | None] = list(C)
    C_seen[2] = None
    path = he.save_samples(he.SampleSet(G, C_seen, target="tag36h11 id 100, 60 mm"), tmp_path / "s.yaml")
    loaded = he.load_samples(path)
    assert loaded.target == "tag36h11 id 100, 60 mm" and loaded.T_camera_target[2] is None
    result = he.solve(loaded.T_base_ee, loaded.T_camera_target)
    assert result.n_samples == 7
    np.testing.assert_allclose(result.best.T_base_camera, X, atol=1e-6)


def test_sample_file_errors_name_the_field(tmp_path):
    path = tmp_path / "bad.yaml"
    doc = {"format": he.SAMPLES_FORMAT, "format_version": 1,
           "samples": [{"T_base_ee": {"translation_m": [0, 0, ".nan"], "rotation_xyzw": [0, 0, 0, 1]},
                        "T_camera_target": None}]}
    path.write_text(yaml.safe_dump(doc).replace("'.nan'", ".nan"))
    with pytest.raises(he.CalibrationError, match=r"bad.yaml.samples\[0\].T_base_ee: contains NaN"):
        he.load_samples(path)
    path.write_text("format: something_else\n")
    with pytest.raises(he.CalibrationError, match=r"not a sample file"):
        he.load_samples(path)


def test_verify_a_loaded_calibration_estimates_the_mount():
    """A calibration file holds only T_base_camera: the target's mount comes from the fresh samples. A
    translation error d of T_base_camera then makes sample i's mount estimate Y shifted by R_base_ee[i]^T d, so
    the residual is the spread of those shifts (hand-derived: RMS of |e_i - mean e|, no rotation error)."""
    X, Y, G, C = setup(np.random.default_rng(20), n=10)
    exact = he.verify(X, None, G, C)
    assert exact.rms_mm < 1e-6 and exact.rms_deg < 1e-5
    d = np.array([0.003, 0.0, 0.004])
    shifted = X.copy()
    shifted[:3, 3] += d
    e = np.array([g[:3, :3].T @ d for g in G])
    expected_mm = 1000.0 * np.sqrt(np.mean(np.sum((e - e.mean(axis=0)) ** 2, axis=1)))
    r = he.verify(shifted, None, G, C)
    assert r.rms_mm == pytest.approx(expected_mm, rel=1e-6) and 0.5 < r.rms_mm < 5.0
    assert r.rms_deg == pytest.approx(0.0, abs=1e-6)
    with pytest.raises(he.CalibrationError, match=r"only 2 poses with the target seen, need at least 3.*add poses"):
        he.verify(X, None, G[:3], [C[0], None, C[2]])
    with pytest.raises(he.CalibrationError, match=r"verification: mismatched counts: 10 robot poses but 9"):
        he.verify(X, None, G, C[:9])
    bad = C[4].copy()
    bad[1, 3] = np.inf
    with pytest.raises(he.CalibrationError, match=r"verification: sample 4: T_camera_target"):
        he.verify(X, None, G, [*C[:4], bad, *C[5:]])


# --- cases added for mutation-test survivors (docs/mutation.md, handeye) --------------------------------------

def _turned(axis_xyz: tuple[float, float, float], deg: float) -> np.ndarray:
    T = np.eye(4)
    a = np.array(axis_xyz, dtype=float)
    T[:3, :3] = rotation(a / np.linalg.norm(a) * np.radians(deg))
    return T


def _tilted_z(about_x_deg: float) -> tuple[float, float, float]:
    """The z axis turned by ``about_x_deg`` about x (a unit vector in the y-z plane)."""
    a = np.radians(about_x_deg)
    return (0.0, -np.sin(a), np.cos(a))


def test_two_axes_50_deg_apart_are_enough_motion():
    """Poses I, 5.5 deg about z, 5.5 deg about z turned 50 deg about x: the two turns differ by
    2 * 5.5 * sin(25 deg) = 4.65 deg < 5 deg, so exactly two axes count; their spread tan(25 deg) = 0.47 > 0.15."""
    poses = [np.eye(4), _turned((0, 0, 1), 5.5), _turned(_tilted_z(50.0), 5.5)]
    assert he.rotation_angle_deg(poses[1][:3, :3].T @ poses[2][:3, :3]) < he.MIN_ROTATION_DEG
    he.check_motion(poses)   # does not raise


def test_axis_spread_in_the_message_is_the_measured_one():
    """Three 10-deg turns about z, z tilted +8 deg and z tilted -8 deg about x (pairwise turns <= 2.8 deg, so
    three axes count): A^T A = diag(0, 2 sin^2 8, 1 + 2 cos^2 8), spread sqrt(2) sin 8 / sqrt(1 + 2 cos^2 8) = 0.114."""
    poses = [np.eye(4), _turned((0, 0, 1), 10.0), _turned(_tilted_z(8.0), 10.0), _turned(_tilted_z(-8.0), 10.0)]
    with pytest.raises(he.CalibrationError, match=r"axis spread 0\.114 < 0\.15"):
        he.check_motion(poses)


def test_the_spread_counts_unit_axes_not_angles():
    """Turns of 90 deg about x and 10 deg about y from the first pose: as unit axes they spread well (a turn's
    size does not weigh its axis); weighted by angle (or shifted by it) they would look like one axis."""
    he.check_motion([np.eye(4), _turned((1, 0, 0), 90.0), _turned((0, 1, 0), 10.0)])   # does not raise


def test_a_reflection_is_not_a_rotation():
    """det -(1 - 1e-9): orthonormal within the 1e-6 tolerance, but a mirror."""
    assert not he._valid_rotation(np.diag([1.0, 1.0, -(1.0 - 1e-9)]))
    assert he._valid_rotation(rotation(np.array([0.1, 0.2, 0.3])))


def test_lever_is_the_median_camera_to_target_distance():
    _, _, G, C = setup(np.random.default_rng(21), n=9)
    result = he.solve(G, C)
    assert result.lever_m == pytest.approx(sorted(float(np.linalg.norm(c[:3, 3])) for c in C)[4], rel=1e-12)


def test_verify_estimates_the_mount_from_exactly_three_poses():
    X, Y, G, C = setup(np.random.default_rng(22), n=3)
    r = he.verify(X, None, G, C)
    assert r.rms_mm < 1e-6 and r.rms_deg < 1e-5


def test_results_are_frozen():
    _, _, G, C = setup(np.random.default_rng(23), n=6)
    best = he.solve(G, C).best
    with pytest.raises(AttributeError, match="cannot assign to field 'method'"):
        best.method = "TSAI"  # type: ignore[misc]
    with pytest.raises(AttributeError, match="cannot assign to field 'rms_mm'"):
        best.residual.rms_mm = 0.0  # type: ignore[misc, union-attr]


def test_sample_file_refuses_a_three_number_quaternion_and_another_format(tmp_path):
    path = tmp_path / "bad.yaml"
    doc = {"format": he.SAMPLES_FORMAT, "format_version": 1,
           "samples": [{"T_base_ee": {"translation_m": [0, 0, 0], "rotation_xyzw": [0, 0, 1]}, "T_camera_target": None}]}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(he.CalibrationError, match=r"samples\[0\].T_base_ee: expected translation_m \(3 numbers\) and "
                                                   r"rotation_xyzw \(4 numbers\)"):
        he.load_samples(path)
    path.write_text("format: hrc_calibration.extrinsics\n")       # sorts before the sample format
    with pytest.raises(he.CalibrationError, match=r"not a sample file"):
        he.load_samples(path)
    path.write_text("format_version: 1\n")                          # no format at all
    with pytest.raises(he.CalibrationError, match=r"not a sample file"):
        he.load_samples(path)


def test_score_is_metres_plus_radians_times_the_lever():
    # 2 mm + radians(0.5 deg) * 1.5 m = 0.002 + 0.0130900 m
    assert he.Residual(2.0, 3.0, 0.5, 1.0).score_m(1.5) == pytest.approx(0.002 + np.pi / 360.0 * 1.5, rel=1e-12)


def test_not_a_rotation_when_scaled():
    assert not he._valid_rotation(2.0 * np.eye(3))      # det 8 > 0, but not orthonormal


def test_one_pose_never_seen_is_named_as_such():
    _, _, G, _ = setup(np.random.default_rng(24), n=1)
    with pytest.raises(he.CalibrationError, match=r"never seen in 1 poses"):
        he.solve(G, [None])


def test_exactly_three_samples_solve():
    X, _, G, C = setup(np.random.default_rng(25), n=3)
    np.testing.assert_allclose(he.solve(G, C).best.T_base_camera, X, atol=1e-6)


def test_translation_only_inconsistency_is_caught_at_the_10_mm_bound():
    """Every target pose shifted by exactly ``mm`` in a random direction, rotations exact: no rotation error,
    and (translations solved by linear least squares) the best residual is proportional to ``mm``: 0.9246 mm per
    mm on these poses. 10 mm -> 9.25 mm RMS passes; 11.36 mm -> 10.50 mm RMS exceeds the 10 mm bound alone."""
    def shifted(mm: float) -> tuple[list[np.ndarray], list[np.ndarray]]:
        rng = np.random.default_rng(30)
        _, _, G, C = setup(rng, n=8)
        return G, [perturb(rng, c, 0.0, mm) for c in C]

    ok = he.solve(*shifted(10.0)).best.residual
    assert ok is not None and ok.rms_mm == pytest.approx(9.2457, abs=1e-3) and ok.rms_deg < 1e-6
    with pytest.raises(he.CalibrationError, match=r"pairs are inconsistent.* leaves 10\.5 mm / 0\.00 deg RMS"):
        he.solve(*shifted(11.36))


def test_no_inversion_hint_when_inverting_does_not_fit_five_times_better():
    """Every other robot pose inverted: inconsistent either way (inverting all of them fits only ~1.2x better
    here, short of the 5x that earns the hint)."""
    _, _, G, C = setup(np.random.default_rng(44), n=8)
    mixed = [np.linalg.inv(g) if k % 2 else g for k, g in enumerate(G)]
    with pytest.raises(he.CalibrationError, match=r"pairs are inconsistent") as caught:
        he.solve(mixed, C)
    assert "Inverting the robot poses" not in str(caught.value)


def test_sample_file_refuses_a_non_unit_quaternion_and_another_version(tmp_path):
    path = tmp_path / "bad.yaml"
    doc = {"format": he.SAMPLES_FORMAT, "format_version": 1,
           "samples": [{"T_base_ee": {"translation_m": [0, 0, 0], "rotation_xyzw": [0, 0, 0, 2]}, "T_camera_target": None}]}
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(he.CalibrationError, match=r"T_base_ee.rotation_xyzw: not a unit quaternion \(norm 2\.000000\)"):
        he.load_samples(path)
    path.write_text(yaml.safe_dump({**doc, "format_version": 0}))
    with pytest.raises(he.CalibrationError, match=r"bad.yaml.format_version: expected 1"):
        he.load_samples(path)


def test_every_method_failing_is_one_error_naming_each(monkeypatch):
    """No recorded input makes every OpenCV method fail after the sample checks, so the solver is replaced
    (only here) by one that fails: the error names each method with its (last line of) message."""
    def failing(method, robot, camera):
        raise ValueError(f"first line\n{method} gave no valid rotation")

    monkeypatch.setattr(he, "_solve_one", failing)
    _, _, G, C = setup(np.random.default_rng(26), n=5)
    with pytest.raises(he.CalibrationError, match=r"every method failed on these samples: TSAI: TSAI gave no valid "
                                                   r"rotation; PARK: .*; LI: LI gave no valid rotation; add samples"):
        he.solve(G, C)


def test_a_single_counted_turn_is_one_axis_with_spread_zero():
    """Turns of 6 and 3 deg about z: only the 6 deg pair counts (>= 5 deg), one axis, spread reported as 0."""
    with pytest.raises(he.CalibrationError, match=r"axis spread 0\.000 < 0\.15"):
        he.check_motion([np.eye(4), _turned((0, 0, 1), 6.0), _turned((0, 0, 1), 3.0)])
