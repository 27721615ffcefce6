"""skeleton_playback on a real roscore: playback timing and content, lost frames, bad files,
a participant that waits for goal_done, recording + identical playback, same seed -> same poses."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import stop_process

from hrc_calibration.extrinsics import load_extrinsics
from hrc_common.geometry import transform_points
from hrc_tool.human.session_file import SkeletonSession
from hrc_tool.human.skeleton import LEFT_HAND, RIGHT_HAND

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PKG = ROOT / "catkin_ws/src/hrc_tool"
SCENE = PKG / "config/scenes/table1.yaml"
EXTRINSICS = ROOT / "catkin_ws/src/hrc_tool/config/extrinsics/sim_tracker.yaml"
RECORDED = ROOT / "tests/data/participant_seed7_short.npz"
T_BASE_TRACKER = load_extrinsics(EXTRINSICS).T_parent_child
FAR_EE = [0.15, 0.0, 0.5]  # robot EE parked near its base, on no WP


def record(ros, name: str, launch_args: list[str], timeout_s: float = 90.0, **kw) -> dict:
    """Start the recorder, then human.launch with launch_args; returns what the recorder saw."""
    out, ready = ros.tmp / f"{name}.json", ros.tmp / f"{name}.ready"
    log = open(ros.tmp / f"{name}_driver.log", "w")
    driver = subprocess.Popen([sys.executable, str(HERE / "human_drivers.py"), str(out), str(ready), json.dumps(kw)],
                              env=ros.env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 30.0
    while not ready.exists():
        assert driver.poll() is None and time.monotonic() < deadline, (ros.tmp / f"{name}_driver.log").read_text()
        time.sleep(0.05)
    launch = ros.launch("hrc_tool", "human.launch", *launch_args)
    try:
        driver.wait(timeout=timeout_s)
    finally:
        stop_process(driver)
        stop_process(launch)
    assert driver.returncode == 0, (ros.tmp / f"{name}_driver.log").read_text()
    return json.loads(out.read_text())


def expected_hands(session: SkeletonSession) -> tuple[list[int], np.ndarray]:
    """Frames with a usable hand and the closest hand in robot_base (the paper's choice)."""
    idx, xyz = [], []
    for i in range(len(session)):
        cands = [transform_points(T_BASE_TRACKER, session.positions_m[i, j]) for j in (RIGHT_HAND, LEFT_HAND)
                 if session.tracking[i, j] >= 1 and np.all(np.isfinite(session.positions_m[i, j]))]
        if cands:
            idx.append(i)
            xyz.append(min(cands, key=np.linalg.norm))
    return idx, np.array(xyz)


def short_scene(tmp: Path, factor: float = 0.1) -> Path:
    doc = yaml.safe_load(SCENE.read_text())
    for wp in doc["workpieces"]:
        wp["human_task_time_s"] = {k: v * factor for k, v in wp["human_task_time_s"].items()}
    path = tmp / "short_scene.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_playback_timing_content_and_lost_frames(ros, tmp_path: Path) -> None:
    full = SkeletonSession.load(RECORDED)
    n = 90
    pos, tracking = full.positions_m[:n].copy(), full.tracking[:n].copy()
    pos[10:15, [LEFT_HAND, RIGHT_HAND]] = np.nan         # both hands NaN: tracking lost
    pos[20], tracking[20] = np.nan, 0                     # whole body lost
    session = SkeletonSession(full.times_s[:n], pos, tracking, full.frame_id, full.metadata)
    path = session.save(tmp_path / "cut.npz")
    idx, xyz = expected_hands(session)
    assert len(idx) <= n - 6

    got = record(ros, "playback", ["mode:=playback", f"session_file:={path}"], n_hand=len(idx), max_s=30.0)

    skel = got["skeleton"]
    assert len(skel) == n and all(s[1] == "tracker" and s[2] == 15 for s in skel)
    stamps = np.array([s[0] for s in skel])
    np.testing.assert_allclose(np.diff(stamps), np.diff(session.times_s), atol=1e-6)  # recorded timing
    hands = np.array(got["hand"])
    assert len(hands) == len(idx)                          # nothing published for the lost frames
    np.testing.assert_allclose(hands[:, 1:4], xyz, atol=1e-9)
    assert np.allclose(np.linalg.norm(hands[:, 4:8], axis=1), 1.0)
    hand_stamps = np.array([h[0] for h in got["hand_stamped"]])
    np.testing.assert_allclose(hand_stamps, stamps[idx], atol=1e-6)
    assert all(h[1] == "robot_base" for h in got["hand_stamped"])
    assert max(idx) == n - 1                               # playback continued after the lost frames
    lateness = hands[:, 0] - hand_stamps
    assert np.all(lateness > -1e-3) and np.median(lateness) < 0.1
    # a lost hand is an expected station event: logged (throttled) at INFO, not as a warning
    lines = [w for w in got["warnings"] if w[1] == "/skeleton_playback" and "no usable hand" in w[2]]
    assert lines and lines[0][0] == 2                     # rosgraph_msgs/Log.INFO
    assert got["tmin"] and got["tmin"][-1] == [12.0, 8.0, 10.0, 12.0]
    assert got["markers"] and len(got["sim_skeleton"]) == n


@pytest.mark.parametrize("damage", ["truncated_npz", "cut_csv", "garbage"])
def test_bad_session_file_gives_a_clear_error(ros, tmp_path: Path, damage: str) -> None:
    session = SkeletonSession.load(RECORDED)
    if damage == "truncated_npz":
        good = session.save(tmp_path / "good.npz").read_bytes()
        path = tmp_path / "bad.npz"
        path.write_bytes(good[: len(good) // 2])
        expected = "corrupt or truncated"
    elif damage == "cut_csv":
        text = session.save(tmp_path / "good.csv").read_text()
        path = tmp_path / "bad.csv"
        path.write_text(text[: len(text) * 2 // 3])
        expected = "truncated"
    else:
        path = tmp_path / "bad.npz"
        path.write_bytes(b"not a session at all")
        expected = "cannot read NPZ session"
    cmd = ["rosrun", "hrc_tool", "skeleton_playback", "_mode:=playback", f"_session_file:={path}",
           f"_scene:={SCENE}", f"_tracker_extrinsics:={EXTRINSICS}"]
    done = subprocess.run(cmd, env=ros.env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    output = done.stdout + done.stderr
    assert str(path) in output and expected in output


def test_participant_waits_for_goal_done_and_its_recording_plays_back_identically(ros, tmp_path: Path) -> None:
    scene = short_scene(tmp_path)
    rec = tmp_path / "participant.npz"
    human_wp = 2  # Table 1: WP3 has the human constraint
    live = record(ros, "participant", ["seed:=5", f"scene:={scene}", f"record_file:={rec}"],
                  ee_xyz=FAR_EE, goal_done_after_others={"wp": human_wp, "n_wp": 4, "delay_s": 2.5},
                  stop_event="finished", max_s=90.0)

    events = live["events"]
    started = {wp: t for t, wp, kind, _ in events if kind == "task_started"}
    completed = [wp for t, wp, kind, _ in events if kind == "task_completed"]
    sent = {wp: t for t, wp in live["goal_done_sent"]}
    assert sorted(completed) == [0, 1, 2, 3] and any(e[2] == "finished" for e in events)
    assert started[human_wp] > sent[human_wp]              # never before the robot's goal_done
    assert [wp for _, wp in live["task_done"]] == completed
    # The constraint binds: the robot's goal_done comes 2.5 s after the participant has done every other WP; it
    # waits meanwhile (wait_started after its last other task, before the goal_done) and starts WP3 after it.
    # 2.5 s > the 1.5 s clip of the return reach home (human.yaml reach_duration_s): the wait starts at home, so a
    # shorter delay (1 s before) can end before the hand is back and no wait is ever started.
    others_done = max(t for t, wp, kind, _ in events if kind == "task_completed" and wp != human_wp)
    assert others_done < sent[human_wp], "the setup must leave the participant only the constrained WP"
    assert any(others_done <= t < sent[human_wp] for t, _, kind, _ in events if kind == "wait_started")
    assert live["sim_skeleton"] and all(s[1] == "robot_base" for s in live["sim_skeleton"])
    assert live["tmin"][-1] == pytest.approx([1.2, 0.8, 1.0, 1.2])

    deadline = time.monotonic() + 10.0
    while not rec.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    session = SkeletonSession.load(rec)
    assert session.metadata["seed"] == 5
    idx, xyz = expected_hands(session)
    replay = record(ros, "replay", ["mode:=playback", f"session_file:={rec}", f"scene:={scene}"],
                    n_hand=len(idx), max_s=60.0)
    live_hands = np.array(live["hand"])[: len(idx), 1:4]
    np.testing.assert_array_equal(np.array(replay["hand"])[:, 1:4], live_hands)  # identical, bit for bit
    np.testing.assert_allclose(live_hands, xyz, atol=1e-12)


def test_same_seed_same_hand_poses(ros) -> None:
    runs = [record(ros, f"seed{i}", [f"seed:={seed}"], n_hand=75, max_s=30.0) for i, seed in enumerate((3, 3, 4))]
    a, b, c = (np.array(r["hand"])[:75, 1:8] for r in runs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_hard_participant_at_20_hz_gaps_and_bursts_keep_their_stamps(ros, tmp_path: Path) -> None:
    config = yaml.safe_load((PKG / "config/human.yaml").read_text())
    config["hard"]["base"]["hard"].update(gap_rate_per_s=0.4, burst_rate_per_s=0.4)  # several of each in ~20 s
    path = tmp_path / "human_hard.yaml"
    path.write_text(yaml.safe_dump(config))
    got = record(ros, "hard", ["seed:=2", "difficulty:=hard", "rate_hz:=20", f"config:={path}"],
                 ee_xyz=FAR_EE, n_hand=360, max_s=60.0)
    stamped = np.array([[h[0], h[5]] for h in got["hand_stamped"]])  # (stamp, receipt)
    stamps, receipt = stamped[:, 0], stamped[:, 1]
    steps = np.diff(stamps)
    np.testing.assert_allclose(steps / 0.05, np.round(steps / 0.05), atol=0.02)  # on the 20 Hz grid
    assert np.all(steps > 0)
    silent = steps[steps > 0.05 + 1e-3] - 0.05                         # time without a hand pose sample
    assert np.any((silent >= 0.3 - 1e-3) & (silent <= 1.0 + 1e-3))     # a tracking gap
    # a burst: consecutive samples received together (< 15 ms apart) whose stamps span >= 0.1 s
    clump = [i for i in range(3, len(stamps)) if receipt[i] - receipt[i - 3] < 0.015 and stamps[i] - stamps[i - 3] >= 0.15 - 1e-3]
    assert clump, "no clump of samples delivered together with their own stamps"
