"""Verification of a calibration already written (issue 15 item 3): its T_base_camera on a fresh pose set,
reported in mm and degrees, nothing written. calibrate_handeye --check on recorded pairs (any set-up);
calibrate_station --check --in-process on the sim station (the renderer and detector, no ROS)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_calibration import handeye as he
from hrc_calibration.extrinsics import Extrinsics, load_extrinsics, look_at_optical, save_extrinsics

REPO = Path(__file__).resolve().parents[3]
SIM_TABLE1 = REPO / "catkin_ws/src/hrc_tool/config/extrinsics/sim_table1_camera.yaml"


def run(script: str, *args: str, home: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(REPO / "scripts" / script), *args], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, ROS_HOME=str(home)))


def rms_line(stdout: str, what: str) -> tuple[float, float]:
    m = re.search(what + r".*? ([0-9.]+) mm RMS \(max [0-9.]+\), ([0-9.]+) deg RMS", stdout)
    assert m, stdout
    return float(m.group(1)), float(m.group(2))


def test_calibrate_handeye_check_reports_mm_and_deg_and_writes_nothing(tmp_path):
    import cv2

    rng = np.random.default_rng(3)
    X = look_at_optical([0.45, -1.0, 1.15], [0.45, 0.0, 0.0])
    Y = np.eye(4)
    Y[:3, 3] = [0.0, 0.05, 0.1]
    G = []
    for _ in range(8):
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rng.normal(size=3) * 0.3)[0] @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = [0.45, -0.2, 0.3] + rng.uniform(-0.1, 0.1, 3)
        G.append(T)
    samples = he.save_samples(he.SampleSet(G, [np.linalg.inv(X) @ g @ Y for g in G]), tmp_path / "fresh.yaml")
    d = np.array([0.004, -0.003, 0.0])
    off = X.copy()
    off[:3, 3] += d
    good = save_extrinsics(Extrinsics("robot_base", "cam", X), tmp_path / "good.yaml")
    bad = save_extrinsics(Extrinsics("robot_base", "cam", off), tmp_path / "off.yaml")
    before = sorted(p.name for p in tmp_path.iterdir())

    done = run("calibrate_handeye", "--check", str(good), str(samples), home=tmp_path / "home")
    assert done.returncode == 0, done.stderr
    assert rms_line(done.stdout, "on 8 poses") == (0.0, 0.0)
    done = run("calibrate_handeye", "--check", str(bad), str(samples), home=tmp_path / "home")
    assert done.returncode == 0, done.stderr
    e = np.array([g[:3, :3].T @ d for g in G])          # the mount estimate's shift per pose (see he.verify)
    expected = 1000.0 * np.sqrt(np.mean(np.sum((e - e.mean(axis=0)) ** 2, axis=1)))
    mm, deg = rms_line(done.stdout, "on 8 poses")
    assert mm == pytest.approx(expected, abs=0.006) and mm > 1.0 and deg == 0.0
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "home") == before


def test_calibrate_station_check_finds_a_5_mm_error_in_a_loaded_file(tmp_path):
    """The sim's ground-truth file passes; the same shifted by 5 mm shows 5 mm with the sim's exact board
    mount (the renderer and detector add ~0.2-0.5 mm). 6 fresh poses, ~4 s each run."""
    truth = load_extrinsics(SIM_TABLE1)
    T = truth.T_parent_child.copy()
    T[:3, 3] += [0.003, 0.0, 0.004]
    shifted = save_extrinsics(Extrinsics(truth.parent_frame, truth.child_frame, T, "test: 5 mm off"),
                              tmp_path / "off.yaml")
    results = {}
    for path in (SIM_TABLE1, shifted):
        done = run("calibrate_station", "table1", "--in-process", "--check", str(path), "--verify", "6",
                   home=tmp_path / "home")
        assert done.returncode == 0, done.stdout + done.stderr
        results[path] = (rms_line(done.stdout, "the sim's exact board mount"),
                         rms_line(done.stdout, "the board's mount estimated from them"))
        assert not (tmp_path / "home/hrc_tool_calibration").exists()          # nothing written
    (good_known, good_est), (off_known, off_est) = results[SIM_TABLE1], results[shifted]
    assert good_known[0] < 1.0 and good_known[1] < 0.1 and good_est[0] < 1.0
    assert 4.0 < off_known[0] < 6.0 and off_known[1] < 0.1
    assert off_est[0] > good_est[0]          # with the mount estimated only the error's spread over poses shows
