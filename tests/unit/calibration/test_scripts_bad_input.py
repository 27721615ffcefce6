"""Bad input through the calibration scripts themselves (issue 15 item 7): exit status 2, a message that says
what to do, and no YAML written -- neither a new output file, nor a half-written one, nor a change to a
calibration already at the output path."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from hrc_calibration import handeye as he
from hrc_calibration.extrinsics import look_at_optical

REPO = Path(__file__).resolve().parents[3]
PREVIOUS = "# a calibration from an earlier run: must survive a failed run\nformat: hrc_calibration.extrinsics\n"


def run(script: str, *args: str, home: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_HOME=str(home))          # the scripts' caches stay in the test's directory
    return subprocess.run([sys.executable, str(REPO / "scripts" / script), *args], capture_output=True, text=True,
                          timeout=120, env=env)


def assert_nothing_written(out: Path, previous: str | None) -> None:
    if previous is None:
        assert not out.exists()
    else:
        assert out.read_text() == previous
    assert not out.with_name(out.name + ".tmp").exists()


def handeye_samples(kind: str) -> he.SampleSet:
    """Noise-free pairs of a camera 1.5 m away, broken in one way."""
    rng = np.random.default_rng(0)
    X = look_at_optical([0.45, -1.0, 1.15], [0.45, 0.0, 0.0])
    Y = np.eye(4)
    Y[:3, 3] = [0.0, 0.05, 0.1]
    G = []
    for k in range(8):
        T = np.eye(4)
        rvec = np.zeros(3) if kind == "pure_translation" else rng.normal(size=3) * 0.3
        T[:3, :3] = cv2.Rodrigues(rvec)[0] @ np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = [0.45 + 0.02 * k, -0.2, 0.3 - 0.01 * k]
        G.append(T)
    C: list[np.ndarray | None] = [np.linalg.inv(X) @ g @ Y for g in G]
    if kind == "too_few":
        G, C = G[:2], C[:2]
    elif kind == "never_seen":
        C = [None] * len(G)
    elif kind == "inverted_robot":
        G = [np.linalg.inv(g) for g in G]
    return he.SampleSet(G, C)


@pytest.mark.parametrize(("kind", "message"), [
    ("too_few", r"only 2 usable samples.*need at least 3.*add samples"),
    ("pure_translation", r"degenerate motion.*pure translation.*two different axes"),
    ("never_seen", r"never seen in 8 poses.*in the camera view"),
    ("inverted_robot", r"inconsistent.*look like T_ee_base; pass T_base_ee"),
])
def test_calibrate_handeye_writes_nothing_on_bad_samples(tmp_path, kind, message):
    samples = he.save_samples(handeye_samples(kind), tmp_path / "samples.yaml")
    out = tmp_path / "camera.yaml"
    done = run("calibrate_handeye", str(samples), str(out), home=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert re.search(message, done.stderr, re.DOTALL), done.stderr
    assert "wrote" not in done.stdout
    assert_nothing_written(out, None)


def test_a_failed_run_leaves_the_previous_calibration_alone(tmp_path):
    samples = he.save_samples(handeye_samples("pure_translation"), tmp_path / "samples.yaml")
    out = tmp_path / "camera.yaml"
    out.write_text(PREVIOUS)
    done = run("calibrate_handeye", str(samples), str(out), home=tmp_path)
    assert done.returncode == 2 and "degenerate motion" in done.stderr, done.stderr
    assert_nothing_written(out, PREVIOUS)


def test_calibrate_station_writes_neither_extrinsics_nor_samples_on_too_few_poses(tmp_path):
    """In process (no ROS): 2 poses through the station's renderer and detector, refused before anything is
    written; the previous calibration and samples file at the output path stay as they were."""
    out = tmp_path / "table1_camera.yaml"
    samples = tmp_path / "table1_samples.yaml"
    out.write_text(PREVIOUS)
    samples.write_text("# earlier samples\n")
    done = run("calibrate_station", "table1", "--in-process", "--samples", "2", "--verify", "1", "--out", str(out),
               home=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert re.search(r"only 2 usable samples.*add samples", done.stderr), done.stderr
    assert "collecting [" in done.stderr                 # the progress bar ran before the refusal
    assert_nothing_written(out, PREVIOUS)
    assert samples.read_text() == "# earlier samples\n"


def test_calibrate_tracker_writes_nothing_on_holds_along_a_line(tmp_path):
    holds = {"holds": [{"ee_m": [0.4 + 0.05 * k, 0.1 * k, 0.2], "hand_tracker_m": [[0.1 * k, 0.2 * k, 1.5]] * 5}
                       for k in range(5)]}
    path = tmp_path / "holds.yaml"
    path.write_text(yaml.safe_dump(holds))
    out = tmp_path / "tracker.yaml"
    done = run("calibrate_tracker", str(out), "--samples", str(path), home=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert re.search(r"on one line.*add positions off that line", done.stderr), done.stderr
    assert_nothing_written(out, None)


def test_calibrate_intrinsics_writes_nothing_without_board_views(tmp_path):
    images = tmp_path / "images"
    images.mkdir()
    for k in range(3):                                  # grey photos: no board in any of them
        cv2.imwrite(str(images / f"view{k}.png"), np.full((480, 640), 128, np.uint8))
    out = tmp_path / "camera_info.yaml"
    done = run("calibrate_intrinsics", str(out), "--images", str(images), home=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert re.search(r"only 0 views with at least 8 board points.*show the board at more poses", done.stderr), \
        done.stderr
    assert_nothing_written(out, None)
