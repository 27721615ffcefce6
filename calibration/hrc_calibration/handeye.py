"""Eye-to-hand calibration: ``T_base_camera`` of a fixed camera from (T_base_ee, T_camera_target) pairs.

A target (tag or board) is rigidly mounted on the end effector; the camera is fixed. For every
sample i the robot's kinematics give ``T_base_ee[i]`` and the camera gives ``T_camera_target[i]``.
The unknowns are ``X = T_base_camera`` and ``Y = T_ee_target``, with, for every i::

    T_base_ee[i] @ Y  ==  X @ T_camera_target[i]

Solvers (every OpenCV method, each run on the same samples):

- ``cv2.calibrateHandEye`` (TSAI, PARK, HORAUD, ANDREFF, DANIILIDIS) is written for a camera on the
  gripper. For eye-to-hand OpenCV's documentation says to pass the *inverted* robot poses
  (``T_ee_base`` in the ``gripper2base`` slot); its ``cam2gripper`` output is then ``T_base_camera``.
- ``cv2.calibrateRobotWorldHandEye`` (SHAH, LI) solves ``cTw @ wTb = cTg @ gTb``. Eye-to-hand maps onto
  it with c = target, w = camera, g = ee, b = base: pass ``T_target_camera[i]`` as world2cam and
  ``T_ee_base[i]`` as base2gripper; then base2world = ``T_camera_base`` and gripper2cam = ``T_target_ee``.

Consistency residual of a solution (X, Y): per sample, the target pose predicted by the robot
(``T_base_ee[i] @ Y``) against the one seen through the camera (``X @ T_camera_target[i]``): position
difference (mm) and rotation angle (deg), RMS and max over the samples. Y is the method's own (robot-world
methods) or the chordal mean of ``inv(T_base_ee[i]) @ X @ T_camera_target[i]`` (hand-eye methods). The
method with the smallest score ``rms_m + rms_rad * lever_m`` wins, where ``lever_m`` is the median
camera-to-target distance: the rotation error expressed as the displacement it causes at the target.

Everything here is ROS-free (numpy, cv2, hrc_common); the errors say what to do about bad input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml
from numpy.typing import ArrayLike

from hrc_calibration.extrinsics import Extrinsics, FloatArray
from hrc_common.errors import InputError
from hrc_common.geometry import check_transform, invert_transform, matrix_to_quat, quat_to_matrix
from hrc_common.yaml_io import read_yaml

HAND_EYE_METHODS: dict[str, int] = {
    "TSAI": cv2.CALIB_HAND_EYE_TSAI,
    "PARK": cv2.CALIB_HAND_EYE_PARK,
    "HORAUD": cv2.CALIB_HAND_EYE_HORAUD,
    "ANDREFF": cv2.CALIB_HAND_EYE_ANDREFF,
    "DANIILIDIS": cv2.CALIB_HAND_EYE_DANIILIDIS,
}
ROBOT_WORLD_METHODS: dict[str, int] = {
    "SHAH": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    "LI": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI,
}
METHODS: tuple[str, ...] = (*HAND_EYE_METHODS, *ROBOT_WORLD_METHODS)
MIN_SAMPLES = 3
MIN_ROTATION_DEG = 5.0
"""Degenerate motion: every relative EE rotation below this is 'pure translation'."""
MIN_AXIS_SPREAD = 0.15
"""Degenerate motion: the relative rotation axes must span more than one direction; this bounds the second
singular value of the (unit) axis matrix, relative to its first (0 = all axes parallel)."""
MAX_CONSISTENT_TRANSLATION_MM = 10.0
MAX_CONSISTENT_ROTATION_DEG = 1.0
"""A best solution worse than either bound means the pairs do not describe one rigid set-up."""
SAMPLES_FORMAT = "hrc_calibration.handeye_samples"
SAMPLES_FORMAT_VERSION = 1


class CalibrationError(InputError):
    """Calibration input that cannot give a calibration; the message says what to do."""


@dataclass(frozen=True)
class Residual:
    rms_mm: float
    max_mm: float
    rms_deg: float
    max_deg: float

    def score_m(self, lever_m: float) -> float:
        return self.rms_mm / 1000.0 + math.radians(self.rms_deg) * lever_m


@dataclass(frozen=True)
class MethodResult:
    method: str
    T_base_camera: FloatArray | None   # None if the method failed (non-finite or not a rotation)
    T_ee_target: FloatArray | None
    residual: Residual | None
    error: str = ""


@dataclass(frozen=True)
class HandEyeResult:
    results: tuple[MethodResult, ...]
    best: MethodResult
    lever_m: float
    n_samples: int

    def extrinsics(self, parent_frame: str = "robot_base",
                   child_frame: str = "camera_color_optical_frame") -> Extrinsics:
        assert self.best.T_base_camera is not None and self.best.residual is not None
        r = self.best.residual
        return Extrinsics(parent_frame, child_frame, self.best.T_base_camera.copy(),
                          method=f"hand_eye_{self.best.method.lower()}",
                          residual={"translation_m": r.rms_mm / 1000.0, "rotation_deg": r.rms_deg,
                                    "max_translation_m": r.max_mm / 1000.0, "max_rotation_deg": r.max_deg,
                                    "samples": float(self.n_samples)})

    def table(self) -> str:
        """The methods, their residuals and the pick, as a fixed-width text table."""
        lines = [f"{'method':<11} {'rms mm':>8} {'max mm':>8} {'rms deg':>8} {'max deg':>8}  ",
                 "-" * 50]
        for m in self.results:
            if m.residual is None:
                lines.append(f"{m.method:<11} failed: {m.error}")
                continue
            r = m.residual
            pick = "<- picked" if m.method == self.best.method else ""
            lines.append(f"{m.method:<11} {r.rms_mm:8.3f} {r.max_mm:8.3f} {r.rms_deg:8.4f} {r.max_deg:8.4f}  {pick}")
        return "\n".join(lines)


# --- small geometry ------------------------------------------------------------------------------------

def rotation_angle_deg(R: FloatArray) -> float:
    c = (float(np.trace(R)) - 1.0) / 2.0
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))


def project_rotation(M: FloatArray) -> FloatArray:
    """Closest rotation matrix (Frobenius) to ``M``."""
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U @ Vt)))])
    R: FloatArray = U @ D @ Vt
    return R


def mean_transform(Ts: Sequence[FloatArray]) -> FloatArray:
    """Chordal mean rotation and mean translation of rigid transforms."""
    T = np.eye(4)
    T[:3, :3] = project_rotation(np.mean([t[:3, :3] for t in Ts], axis=0))
    T[:3, 3] = np.mean([t[:3, 3] for t in Ts], axis=0)
    return T


def transform_error(T_a: FloatArray, T_b: FloatArray) -> tuple[float, float]:
    """(translation difference in mm, rotation angle in deg) between two poses."""
    return (float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])) * 1000.0,
            rotation_angle_deg(T_a[:3, :3].T @ T_b[:3, :3]))


def _from_rt(R: ArrayLike, t: ArrayLike) -> FloatArray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=float)
    T[:3, 3] = np.asarray(t, dtype=float).reshape(3)
    return T


# --- validation -------------------------------------------------------------------------------------------

def check_samples(T_base_ee: Sequence[ArrayLike], T_camera_target: Sequence[ArrayLike | None]
                  ) -> tuple[list[FloatArray], list[FloatArray]]:
    """Validated pairs; samples whose target was not seen (None) are dropped. Raises CalibrationError."""
    if len(T_base_ee) != len(T_camera_target):
        raise CalibrationError(f"mismatched counts: {len(T_base_ee)} robot poses but {len(T_camera_target)} "
                               "target poses; record one target pose (or None if unseen) per robot pose")
    seen = [i for i, t in enumerate(T_camera_target) if t is not None]
    if len(T_base_ee) > 0 and not seen:
        raise CalibrationError(f"the target was never seen in {len(T_base_ee)} poses: check that it is mounted, "
                               "its id and size match the detector's, and the poses keep it in the camera view")
    robot, camera = [], []
    for i in seen:
        target = T_camera_target[i]
        assert target is not None
        try:
            robot.append(check_transform(f"sample {i}: T_base_ee", T_base_ee[i]))
            camera.append(check_transform(f"sample {i}: T_camera_target", target))
        except InputError as exc:
            raise CalibrationError(f"{exc}; drop or re-record that sample") from exc
    if len(robot) < MIN_SAMPLES:
        raise CalibrationError(f"only {len(robot)} usable samples (target seen), need at least {MIN_SAMPLES}; "
                               "add samples at further arm poses (10 or more, rotated about several axes, "
                               "are recommended)")
    check_motion(robot)
    return robot, camera


def check_motion(T_base_ee: Sequence[FloatArray]) -> None:
    """Refuse motion that cannot determine the calibration: no rotation, or rotation about one axis only."""
    axes, angles = [], []
    n = len(T_base_ee)
    for i in range(n):
        for j in range(i + 1, n):
            R = T_base_ee[i][:3, :3].T @ T_base_ee[j][:3, :3]
            angle = rotation_angle_deg(R)
            angles.append(angle)
            if angle >= MIN_ROTATION_DEG:
                rvec, _ = cv2.Rodrigues(R)
                # express every axis in one frame (that of sample i is arbitrary): use the base frame
                axis = T_base_ee[i][:3, :3] @ rvec.reshape(3)
                axes.append(axis / np.linalg.norm(axis))
    if not axes:
        raise CalibrationError(f"degenerate motion: the EE rotates by at most {max(angles):.2f} deg between samples "
                               f"(pure translation); rotate the EE by {MIN_ROTATION_DEG:.0f} deg or more about "
                               "at least two different axes between samples")
    A = np.array(axes)
    s = np.linalg.svd(A, compute_uv=False)
    if s.size < 2 or s[1] / s[0] < MIN_AXIS_SPREAD:
        raise CalibrationError("degenerate motion: every EE rotation between samples is about (nearly) one axis "
                               f"(axis spread {0.0 if s.size < 2 else s[1] / s[0]:.3f} < {MIN_AXIS_SPREAD}); move the "
                               "arm about another axis (tilt the EE as well as turning it) and add samples")


# --- solving -----------------------------------------------------------------------------------------------

def residual_of(T_base_ee: Sequence[FloatArray], T_camera_target: Sequence[FloatArray],
                X: FloatArray, Y: FloatArray) -> Residual:
    errs = [transform_error(G @ Y, X @ C) for G, C in zip(T_base_ee, T_camera_target, strict=True)]
    mm = np.array([e[0] for e in errs])
    deg = np.array([e[1] for e in errs])
    return Residual(float(np.sqrt(np.mean(mm ** 2))), float(mm.max()),
                    float(np.sqrt(np.mean(deg ** 2))), float(deg.max()))


def _valid_rotation(R: FloatArray) -> bool:
    return bool(np.all(np.isfinite(R)) and np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0)


def _solve_one(method: str, robot: Sequence[FloatArray], camera: Sequence[FloatArray]
               ) -> tuple[FloatArray, FloatArray]:
    ee_base = [invert_transform(G) for G in robot]
    if method in HAND_EYE_METHODS:
        R, t = cv2.calibrateHandEye([T[:3, :3] for T in ee_base], [T[:3, 3] for T in ee_base],
                                    [C[:3, :3] for C in camera], [C[:3, 3] for C in camera],
                                    method=HAND_EYE_METHODS[method])
        X = _from_rt(R, t)
        if not _valid_rotation(X[:3, :3]):
            raise ValueError("no valid rotation")
        Y = mean_transform([invert_transform(G) @ X @ C for G, C in zip(robot, camera, strict=True)])
        return X, Y
    target_camera = [invert_transform(C) for C in camera]
    R_cb, t_cb, R_te, t_te = cv2.calibrateRobotWorldHandEye(
        [T[:3, :3] for T in target_camera], [T[:3, 3] for T in target_camera],
        [T[:3, :3] for T in ee_base], [T[:3, 3] for T in ee_base], method=ROBOT_WORLD_METHODS[method])
    T_cb, T_te = _from_rt(R_cb, t_cb), _from_rt(R_te, t_te)
    if not (_valid_rotation(T_cb[:3, :3]) and _valid_rotation(T_te[:3, :3])):
        raise ValueError("no valid rotation")
    return invert_transform(T_cb), invert_transform(T_te)


def solve(T_base_ee: Sequence[ArrayLike], T_camera_target: Sequence[ArrayLike | None],
          methods: Sequence[str] = METHODS, check_consistency: bool = True) -> HandEyeResult:
    """Every method on the pairs, its residual, and the best by residual. Raises CalibrationError on bad
    input, if every method fails, or (``check_consistency``) if even the best does not fit the pairs."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise CalibrationError(f"unknown methods {unknown}; choose from {', '.join(METHODS)}")
    robot, camera = check_samples(T_base_ee, T_camera_target)
    lever_m = float(np.median([np.linalg.norm(C[:3, 3]) for C in camera]))
    results = []
    for m in methods:
        try:
            X, Y = _solve_one(m, robot, camera)
        except (cv2.error, ValueError, np.linalg.LinAlgError) as exc:
            results.append(MethodResult(m, None, None, None, error=str(exc).strip().splitlines()[-1][:80]))
            continue
        results.append(MethodResult(m, X, Y, residual_of(robot, camera, X, Y)))
    ok = [r for r in results if r.residual is not None]
    if not ok:
        raise CalibrationError("every method failed on these samples: " + "; ".join(
            f"{r.method}: {r.error}" for r in results) + "; add samples with larger, more varied rotations")
    best = min(ok, key=lambda r: r.residual.score_m(lever_m) if r.residual else math.inf)
    result = HandEyeResult(tuple(results), best, lever_m, len(robot))
    assert best.residual is not None
    if check_consistency and (best.residual.rms_mm > MAX_CONSISTENT_TRANSLATION_MM
                              or best.residual.rms_deg > MAX_CONSISTENT_ROTATION_DEG):
        hint = ""
        try:
            inv = solve([invert_transform(G) for G in robot], camera, methods, check_consistency=False)
            assert inv.best.residual is not None
            if inv.best.residual.score_m(inv.lever_m) < 0.2 * best.residual.score_m(lever_m):
                hint = (f" Inverting the robot poses fits far better ({inv.best.residual.rms_mm:.2f} mm, "
                        f"{inv.best.residual.rms_deg:.3f} deg): the robot poses look like T_ee_base; pass T_base_ee.")
        except CalibrationError:
            pass
        raise CalibrationError(
            f"the pairs are inconsistent: the best method ({best.method}) leaves {best.residual.rms_mm:.1f} mm / "
            f"{best.residual.rms_deg:.2f} deg RMS (bounds {MAX_CONSISTENT_TRANSLATION_MM} mm, "
            f"{MAX_CONSISTENT_ROTATION_DEG} deg). Check that robot poses are T_base_ee and target poses "
            "T_camera_target (not inverted), that the two were taken at the same time with the arm still, and "
            f"that the target is rigidly mounted.{hint}\n{result.table()}")
    return result


def verify(T_base_camera: FloatArray, T_ee_target: FloatArray | None, T_base_ee: Sequence[ArrayLike],
           T_camera_target: Sequence[ArrayLike | None]) -> Residual:
    """Residual of a calibration on (fresh) samples: where the camera puts the target against the kinematics.

    ``T_ee_target`` None (a calibration loaded from its file, which holds only ``T_base_camera``): the target's
    mount is estimated from these samples (chordal mean of ``T_base_ee[i]^-1 @ T_base_camera @ T_camera_target[i]``)
    and at least ``MIN_SAMPLES`` are needed. An error of ``T_base_camera`` then shows only as far as it differs
    between the poses (a translation error ``d`` as the spread of ``R_base_ee[i]^T d``): rotate the EE between
    the poses, as for the calibration, or give the mount if it is known."""
    if len(T_base_ee) != len(T_camera_target):
        raise CalibrationError(f"verification: mismatched counts: {len(T_base_ee)} robot poses but "
                               f"{len(T_camera_target)} target poses")
    robot, camera = [], []
    try:
        for i, (G, C) in enumerate(zip(T_base_ee, T_camera_target, strict=True)):
            if C is not None:
                robot.append(check_transform(f"sample {i}: T_base_ee", G))
                camera.append(check_transform(f"sample {i}: T_camera_target", C))
        X = check_transform("T_base_camera", T_base_camera)
        Y_given = None if T_ee_target is None else check_transform("T_ee_target", T_ee_target)
    except InputError as exc:
        raise CalibrationError(f"verification: {exc}") from exc
    if not robot:
        raise CalibrationError("verification: the target was never seen; check the poses keep it in view")
    if Y_given is not None:
        Y = Y_given
    else:
        if len(robot) < MIN_SAMPLES:
            raise CalibrationError(f"verification: only {len(robot)} poses with the target seen, need at least "
                                   f"{MIN_SAMPLES} to estimate its mount; add poses")
        Y = mean_transform([invert_transform(G) @ X @ C for G, C in zip(robot, camera, strict=True)])
    return residual_of(robot, camera, X, Y)


# --- sample files -----------------------------------------------------------------------------------------

def _pose_doc(T: FloatArray) -> dict[str, list[float]]:
    return {"translation_m": [float(v) for v in T[:3, 3]],
            "rotation_xyzw": [float(v) for v in matrix_to_quat(T[:3, :3])]}


def _pose_from_doc(doc: Any, where: str) -> FloatArray:
    if not isinstance(doc, dict):
        raise CalibrationError(f"{where}: expected a mapping with translation_m and rotation_xyzw")
    try:
        t = np.asarray(doc["translation_m"], dtype=float)
        q = np.asarray(doc["rotation_xyzw"], dtype=float)
    except (KeyError, TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: expected translation_m (3 numbers) and rotation_xyzw (4 numbers)") from exc
    if t.shape != (3,) or q.shape != (4,):
        raise CalibrationError(f"{where}: expected translation_m (3 numbers) and rotation_xyzw (4 numbers)")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise CalibrationError(f"{where}: contains NaN or infinite values; drop or re-record that sample")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise CalibrationError(f"{where}.rotation_xyzw: not a unit quaternion (norm {norm:.6f})")
    return _from_rt(quat_to_matrix(q / norm), t)


@dataclass(frozen=True)
class SampleSet:
    """Recorded pairs; ``T_camera_target[i]`` is None where the target was not seen."""

    T_base_ee: list[FloatArray]
    T_camera_target: list[FloatArray | None]
    base_frame: str = "robot_base"
    ee_frame: str = "ee_link"
    camera_frame: str = "camera_color_optical_frame"
    target: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"format": SAMPLES_FORMAT, "format_version": SAMPLES_FORMAT_VERSION,
                "base_frame": self.base_frame, "ee_frame": self.ee_frame, "camera_frame": self.camera_frame,
                "target": self.target,
                "samples": [{"T_base_ee": _pose_doc(G), "T_camera_target": None if C is None else _pose_doc(C)}
                            for G, C in zip(self.T_base_ee, self.T_camera_target, strict=True)]}


def save_samples(samples: SampleSet, path: str | Path) -> Path:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(samples.to_dict(), sort_keys=False))
    tmp.replace(path)
    return path


def load_samples(path: str | Path) -> SampleSet:
    path = Path(path)
    doc = read_yaml(path, CalibrationError)
    if not isinstance(doc, dict) or doc.get("format") != SAMPLES_FORMAT:
        raise CalibrationError(f"{path.name}: not a sample file (format: {SAMPLES_FORMAT!r} expected)")
    if doc.get("format_version") != SAMPLES_FORMAT_VERSION:
        raise CalibrationError(f"{path.name}.format_version: expected {SAMPLES_FORMAT_VERSION}")
    raw = doc.get("samples")
    if not isinstance(raw, list):
        raise CalibrationError(f"{path.name}.samples: expected a list of samples")
    robot: list[FloatArray] = []
    camera: list[FloatArray | None] = []
    for i, s in enumerate(raw):
        if not isinstance(s, dict) or "T_base_ee" not in s or "T_camera_target" not in s:
            raise CalibrationError(f"{path.name}.samples[{i}]: expected T_base_ee and T_camera_target")
        robot.append(_pose_from_doc(s["T_base_ee"], f"{path.name}.samples[{i}].T_base_ee"))
        c = s["T_camera_target"]
        camera.append(None if c is None else _pose_from_doc(c, f"{path.name}.samples[{i}].T_camera_target"))
    return SampleSet(robot, camera, str(doc.get("base_frame", "robot_base")), str(doc.get("ee_frame", "ee_link")),
                     str(doc.get("camera_frame", "camera_color_optical_frame")), str(doc.get("target", "")))
