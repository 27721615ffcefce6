"""body_tracker_adapter on a real roscore: skeleton_playback plays a recorded participant and also publishes
it as a tracker would (openni_tracker TF frames; Azure Kinect body_tracking_data at the driver's 5 Hz); the
adapter's human/hand_pose_stamped equals skeleton_playback's own at the same stamps. And a hand-made ROS4HRI
body: its wrist in robot_base by hand while its id is on /humans/bodies/tracked, nothing once it is dropped."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import stop_process

from hrc_calibration.extrinsics import load_extrinsics

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PKG = ROOT / "catkin_ws/src/hrc_tool"
EXTRINSICS = PKG / "config/extrinsics/sim_tracker.yaml"
SCENE = PKG / "config/scenes/table1.yaml"
RECORDED = ROOT / "tests/data/participant_seed7_short.npz"   # 357 frames, 30 Hz, with joint dropouts


def run(ros, interface: str, duration_s: float) -> dict:
    out, ready = ros.tmp / f"{interface}.json", ros.tmp / f"{interface}.ready"
    log = open(ros.tmp / f"{interface}_driver.log", "w")
    driver = subprocess.Popen([sys.executable, str(HERE / "body_tracker_driver.py"), str(out), str(ready),
                               json.dumps({"duration_s": duration_s, "max_s": 40.0})],
                              env=ros.env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 30.0
    while not ready.exists():
        assert driver.poll() is None and time.monotonic() < deadline, (ros.tmp / f"{interface}_driver.log").read_text()
        time.sleep(0.05)
    kind = "tf" if interface == "tf" else "azure_markers"
    adapter = ros.session.popen(
        ["rosrun", "hrc_tool", "body_tracker_adapter", f"_tracker_kind:={kind}", f"_tracker_extrinsics:={EXTRINSICS}",
         "human/hand_pose:=adapter/human/hand_pose", "human/hand_pose_stamped:=adapter/human/hand_pose_stamped",
         "human/skeleton:=adapter/human/skeleton"], ros.tmp / f"{interface}_adapter.log")
    playback = ros.session.popen(
        ["rosrun", "hrc_tool", "skeleton_playback", "_mode:=playback", f"_session_file:={RECORDED}",
         f"_tracker_extrinsics:={EXTRINSICS}", f"_scene:={SCENE}", f"_tracker_interface:={interface}",
         "_start_delay_s:=2.0"], ros.tmp / f"{interface}_playback.log")
    try:
        driver.wait(timeout=60.0)
    finally:
        stop_process(driver)
        stop_process(playback)
        stop_process(adapter)
    assert driver.returncode == 0, (ros.tmp / f"{interface}_driver.log").read_text()
    return json.loads(out.read_text())


def check_equal_at_same_stamps(data: dict) -> tuple[int, int]:
    """Every adapter hand pose equals skeleton_playback's hand pose of the same stamp; (matched, playback's)."""
    playback = {round(r[0], 6): r for r in data["playback"]}
    assert data["adapter"], "the adapter sent no hand pose"
    for r in data["adapter"]:
        stamp, frame = round(r[0], 6), r[1]
        assert frame == "robot_base"
        assert stamp in playback, f"adapter hand at {stamp} s is no hand sample of skeleton_playback"
        np.testing.assert_allclose(r[2:], playback[stamp][2:], atol=1e-9, err_msg=f"hand at {stamp} s")
    first, last = data["adapter"][0][0], data["adapter"][-1][0]
    in_window = [s for s in playback if first <= s <= last]
    return len(data["adapter"]), len(in_window)


def test_openni_tf_frames_give_skeleton_playbacks_hand(ros) -> None:
    data = run(ros, "tf", duration_s=5.0)
    matched, sent = check_equal_at_same_stamps(data)
    # skeleton_playback publishes ~150 hand poses in the 5 s; a frame in which the nearer hand is lost gives
    # playback the other hand and the adapter nothing (the nearer hand's last TF sample is still fresh)
    assert sent >= 120 and matched >= 0.9 * sent, (matched, sent)
    # Every skeleton the adapter sends is body "1" with its 15 joints in the tracker frame, or a lost one (body id
    # ''): on a loaded machine the TF samples can come late enough that no body is fresh for a frame, and saying so
    # is the adapter's answer; those stay a small share.
    skeletons = data["adapter_skeleton"]
    tracked = [s for s in skeletons if s[2] != ""]
    assert len(tracked) >= 0.9 * len(skeletons) > 0, (len(tracked), len(skeletons))
    assert all(s[1] == "tracker" for s in skeletons), {s[1] for s in skeletons}
    assert all(s[2] == "1" and s[3] == 15 for s in tracked), [s for s in tracked if s[2] != "1" or s[3] != 15][:5]


def test_azure_markers_at_5_hz_give_skeleton_playbacks_hand(ros) -> None:
    data = run(ros, "azure_markers", duration_s=4.0)
    matched, sent = check_equal_at_same_stamps(data)
    stamps = np.array([r[0] for r in data["adapter"]])
    span = stamps[-1] - stamps[0]
    assert span >= 3.5 and matched == pytest.approx(span * 5.0 + 1, abs=2), (matched, span)   # every 6th 30 Hz frame
    assert np.all(np.diff(stamps) > 0.19)


def test_ros4hri_body_hand_by_hand_and_only_while_tracked(ros) -> None:
    out, ready = ros.tmp / "ros4hri.json", ros.tmp / "ros4hri.ready"
    adapter = ros.session.popen(
        ["rosrun", "hrc_tool", "body_tracker_adapter", "_tracker_kind:=ros4hri", f"_tracker_extrinsics:={EXTRINSICS}",
         "human/hand_pose:=adapter/human/hand_pose", "human/hand_pose_stamped:=adapter/human/hand_pose_stamped",
         "human/skeleton:=adapter/human/skeleton"], ros.tmp / "ros4hri_adapter.log")
    done = subprocess.run([sys.executable, str(HERE / "body_tracker_driver.py"), str(out), str(ready),
                           json.dumps({"duration_s": 3.0, "max_s": 30.0, "ros4hri": True})],
                          env=ros.env, capture_output=True, text=True, timeout=60)
    stop_process(adapter)
    assert done.returncode == 0, done.stdout + done.stderr
    data = json.loads(out.read_text())
    # wrist in body_b7 (0.3, 0.25, 0); +90 deg about x -> (0.3, 0, 0.25); + (0, 0, 2) -> (0.3, 0, 2.25) in the tracker frame
    T = load_extrinsics(EXTRINSICS).T_parent_child
    expected = T[:3, :3] @ [0.3, 0.0, 2.25] + T[:3, 3]
    hands = np.array([r[2:5] for r in data["adapter"]])
    assert len(hands) >= 45, len(hands)                 # ~30 Hz for ~2 s of the 3 s tracked (1 s to connect)
    np.testing.assert_allclose(hands, np.tile(expected, (len(hands), 1)), atol=1e-9)
    last_hand = data["adapter"][-1][0]
    lost = [s for s in data["adapter_skeleton"] if s[2] == ""]
    assert lost and lost[0][0] >= last_hand             # dropped from the list: one lost skeleton, no hand after it
