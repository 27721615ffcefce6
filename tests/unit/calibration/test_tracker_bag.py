"""The tracker calibration from a recording: a real ROS 1 bag (rosbags writer) of the robot's EE pose
(PoseStamped, 100 Hz) and the skeleton stream in the tracker frame (hrc_tool/Skeleton, 30 Hz), the simulated
tracker's holds (hrc_tool.sim.calibration: the sim tracker's true pose, its Kinect-like noise) with the arm
moving between them; ``calibrate_tracker --bag`` against the true pose, the holds it saves re-solved (what --samples runs),
and the bag without the streams / without a hold (exit 2, nothing written)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_calibration.extrinsics import load_extrinsics
from hrc_calibration.handeye import transform_error
from hrc_calibration.tracker import TrackerCalibrationError, hold_position, register
from hrc_calibration.tracker_holds import load_holds
from hrc_common.scene import load_scene
from hrc_tool.experiment.tracker_bag import hand_samples, series_from_bag
from hrc_tool.human.skeleton import JOINT_NAMES, RIGHT_HAND
from hrc_tool.sim import calibration as sc

REPO = Path(__file__).resolve().parents[3]
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"
HOLDS, APPROACH_S, HOLD_S, MOVE_S, RATE = 16, 0.5, 2.5, 1.0, 30.0


def write_bag(path: Path, T_base_tracker: np.ndarray | None, seed: int = 0, moving_only: bool = False,
              n: int = HOLDS) -> int:
    """16 stops of 3 s (the hand comes in from 0.3 m away in the first 0.5 s, then held at the tool point with
    the sim tracker's noise for 2.5 s), 1 s linear moves between them (the hand following 0.3 m off), and one
    0.8 s stop mid-way (too short). Returns the number of stops. ``moving_only``: the EE never stops.
    ``n``: fewer stops (the first n of the 16 positions)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg((CONFIG.parent / "msg/Skeleton.msg").read_text(), "hrc_tool/msg/Skeleton"))
    T = store.types
    Header, Time, Point = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"], T["geometry_msgs/msg/Point"]
    Pose, Quat, PoseStamped = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/PoseStamped"]
    Skeleton = T["hrc_tool/msg/Skeleton"]
    scene = load_scene(CONFIG / "scenes/table1.yaml")
    T_true = T_base_tracker if T_base_tracker is not None else np.eye(4)
    ee = sc.tracker_hold_positions(scene, HOLDS, seed)[:n]
    held = sc.simulate_tracker_holds(T_true, ee, seed, frames=int(HOLD_S * RATE))
    Ti = np.linalg.inv(T_true)
    off = np.array([0.0, 0.3, 0.1])                     # the hand away from the tool point (robot_base)

    # EE knots (time, position) and the hand samples (time, base point or None for the sim's tracker-frame ones)
    knots: list[tuple[float, np.ndarray]] = [(0.0, ee[0])]
    hand: list[tuple[float, np.ndarray]] = []          # (t, tracker-frame position)
    t = 0.0
    for k, p in enumerate(ee):
        for j in range(int(APPROACH_S * RATE)):         # hand coming in
            f = j / (APPROACH_S * RATE)
            hand.append((t + j / RATE, Ti[:3, :3] @ (p + (1 - f) * off) + Ti[:3, 3]))
        for j, xyz in enumerate(held[k]):
            hand.append((t + APPROACH_S + j / RATE, xyz))
        t += APPROACH_S + HOLD_S
        knots.append((t, p))
        if k + 1 < len(ee):
            nxt = ee[k + 1]
            if k == 7:                                  # a 0.8 s stop half-way: too short for a hold
                mid = 0.5 * (p + nxt)
                knots += [(t + 0.5 * MOVE_S, mid), (t + 0.5 * MOVE_S + 0.8, mid)]
                seg_end = t + MOVE_S + 0.8
            else:
                seg_end = t + MOVE_S
            for j in range(int((seg_end - t) * RATE)):
                f = j / ((seg_end - t) * RATE)
                hand.append((t + j / RATE, Ti[:3, :3] @ (p + f * (nxt - p) + off) + Ti[:3, 3]))
            t = seg_end
            knots.append((t, nxt))
    kt = np.array([k[0] for k in knots])
    kp = np.array([k[1] for k in knots])
    t_ee = np.arange(0.0, t + 1e-9, 0.01)
    p_ee = np.stack([np.interp(t_ee, kt, kp[:, a]) for a in range(3)], axis=1)
    if moving_only:
        p_ee = p_ee + np.outer(t_ee, [0.02, 0.0, 0.0])   # a 2 cm/s drift everywhere

    def stamp(s: float) -> object:
        ns = int(round(s * 1e9))
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    t0 = 100.0
    nan = float("nan")
    with Writer(path) as w:
        c_ee = w.add_connection("/robot/ee_pose_stamped", "geometry_msgs/msg/PoseStamped", typestore=store)
        c_sk = w.add_connection("/human/skeleton", "hrc_tool/msg/Skeleton", typestore=store)
        rows = [(t0 + s, 0, i) for i, s in enumerate(t_ee)] + [(t0 + s, 1, i) for i, (s, _) in enumerate(hand)]
        for s, kind, i in sorted(rows):
            if kind == 0:
                x, y, z = (float(v) for v in p_ee[i])
                msg = PoseStamped(header=Header(seq=i, stamp=stamp(s), frame_id="robot_base"),
                                  pose=Pose(position=Point(x=x, y=y, z=z), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)))
                w.write(c_ee, int(round(s * 1e9)), store.serialize_ros1(msg, "geometry_msgs/msg/PoseStamped"))
            else:
                xyz = hand[i][1]
                tracked = bool(np.all(np.isfinite(xyz)))
                pts = [Point(x=nan, y=nan, z=nan) for _ in JOINT_NAMES]
                pts[RIGHT_HAND] = Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
                states = np.zeros(len(JOINT_NAMES), dtype=np.uint8)
                states[RIGHT_HAND] = 2 if tracked else 0
                msg = Skeleton(header=Header(seq=i, stamp=stamp(s), frame_id="tracker"), body_id="1",
                               joint_names=list(JOINT_NAMES), positions=pts, tracking_state=states)
                w.write(c_sk, int(round(s * 1e9)), store.serialize_ros1(msg, "hrc_tool/msg/Skeleton"))
    return len(ee)


def run(*args: str, home: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_HOME=str(home))
    return subprocess.run([sys.executable, str(REPO / "scripts/calibrate_tracker"), *args], capture_output=True,
                          text=True, timeout=120, env=env)


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bag") / "cal.bag"
    assert write_bag(path, load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child) == HOLDS
    return path


def test_bag_of_the_sim_tracker_holds_recovers_the_true_pose(tmp_path, sim_bag):
    """Same bounds as the in-memory sim test (test_tracker.py): < 1.5 deg, < 8 mm RMS on workspace points
    (measured, seeds 0-2: 0.27 / 0.17 / 0.27 deg, 3.0-4.0 mm residual)."""
    T_true = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    out, holds = tmp_path / "tracker.yaml", tmp_path / "holds.yaml"
    done = run(str(out), "--bag", str(sim_bag), "--save-holds", str(holds), home=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "(timed by stamp); 16 holds kept of 17 still intervals; rejected: 1 still < 1.5 s, 0 with < 15" in done.stdout
    ext = load_extrinsics(out)
    assert (ext.parent_frame, ext.child_frame, ext.method) == ("robot_base", "tracker", "hand_at_ee_point_registration")
    _, deg = transform_error(ext.T_parent_child, T_true)
    assert deg < 1.5
    grid = np.random.default_rng(99).uniform([0.3, -0.5, 0.0], [0.9, 0.5, 0.5], (200, 3))
    Ti = np.linalg.inv(T_true)
    mapped = (grid @ Ti[:3, :3].T + Ti[:3, 3]) @ ext.T_parent_child[:3, :3].T + ext.T_parent_child[:3, 3]
    assert 1000.0 * np.sqrt(np.mean(np.sum((mapped - grid) ** 2, axis=1))) < 8.0
    assert 2.0e-3 < ext.residual["translation_m"] < 8.0e-3
    # the saved holds: one per stop, ~66 hand samples each (2.2 s trimmed at 30 Hz, all but the approach), the
    # EE positions of the sim; re-solved offline to the same transform
    ee, hand = load_holds(holds)
    scene = load_scene(CONFIG / "scenes/table1.yaml")
    np.testing.assert_allclose(ee, sc.tracker_hold_positions(scene, HOLDS, 0), atol=1e-6)
    assert all(64 <= len(h) <= 68 for h in hand)
    again = register(ee, [hold_position(h, i) for i, h in enumerate(hand)])     # what --samples HOLDS runs
    np.testing.assert_allclose(again.T_base_tracker, ext.T_parent_child, atol=1e-5)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"hand_topic": "/kinect/skeleton"}, r"no messages on /kinect/skeleton \(the tracker's hand stream\); pass "
                                         r"--hand-topic \(topics in the bag: /human/skeleton, /robot/ee_pose_stamped\)"),
    ({"ee_topic": "/robot/ee_pose"}, r"no messages on /robot/ee_pose \(the EE pose stream\); pass --ee-topic"),
    ({"hand_joint": "right_wrist"}, r"skeleton message without a joint 'right_wrist'"),
])
def test_missing_streams_are_named(sim_bag, kwargs, message):
    with pytest.raises(TrackerCalibrationError, match=message):
        series_from_bag(sim_bag, **kwargs)


def test_not_a_bag(tmp_path):
    (tmp_path / "x.bag").write_text("not a bag")
    with pytest.raises(TrackerCalibrationError, match=r"cannot read the bag: .*x.bag: not a ROS 1 bag"):
        series_from_bag(tmp_path / "x.bag")


def test_no_hold_and_a_missing_topic_write_nothing(tmp_path, sim_bag):
    write_bag(tmp_path / "moving.bag", None, moving_only=True, n=4)
    for bag, extra, message in ((tmp_path / "moving.bag", [], r"no hold found: the EE was never still \(speed < 5 mm/s\)"),
                                (sim_bag, ["--hand-topic", "/kinect/skeleton"], r"no messages on /kinect/skeleton")):
        done = run(str(tmp_path / "tracker.yaml"), "--bag", str(bag), "--save-holds", str(tmp_path / "holds.yaml"),
                   *extra, home=tmp_path)
        assert done.returncode == 2 and re.search(message, done.stderr), done.stderr
        assert list(tmp_path.glob("*.yaml*")) == []


def test_hand_samples_of_a_kinect_tf_stream_and_a_point_stream():
    """openni_tracker's /tf (one transform per joint, child ``<joint>_<user>``) and a PointStamped wrapper."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    if "tf2_msgs/msg/TFMessage" not in store.types:       # as bag_io does: from the definition a bag carries
        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    T = store.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    V, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]

    def tf(child: str, x: float) -> object:
        return T["geometry_msgs/msg/TransformStamped"](
            header=Header(seq=0, stamp=Time(sec=5, nanosec=250_000_000), frame_id="openni_depth_frame"),
            child_frame_id=child, transform=T["geometry_msgs/msg/Transform"](
                translation=V(x=x, y=0.1, z=0.2), rotation=Q(x=0.0, y=0.0, z=0.0, w=1.0)))
    msg = T["tf2_msgs/msg/TFMessage"](transforms=[tf("head_1", 1.0), tf("right_hand_1", 2.0), tf("left_hand_1", 3.0)])
    assert hand_samples(msg, hand_frame="right_hand_1") == [(5.25, (2.0, 0.1, 0.2), "openni_depth_frame")]
    assert hand_samples(msg, hand_frame="right_hand_2") == []
    with pytest.raises(TrackerCalibrationError, match=r"a tf hand stream needs the hand's frame name: pass --hand-frame"):
        hand_samples(msg)
    pt = T["geometry_msgs/msg/PointStamped"](header=Header(seq=0, stamp=Time(sec=1, nanosec=0), frame_id="kinect"),
                                             point=T["geometry_msgs/msg/Point"](x=0.5, y=0.6, z=0.7))
    assert hand_samples(pt) == [(1.0, (0.5, 0.6, 0.7), "kinect")]


def test_sim_operator_holds_the_hand_at_the_ee_once_it_is_still():
    T_true = load_extrinsics(CONFIG / "extrinsics/sim_tracker.yaml").T_parent_child
    op = sc.TrackerOperator(T_true, approach_s=0.3)
    ee = np.array([0.5, 0.0, 0.2])
    np.testing.assert_allclose(op.hand_base(0.0, ee), ee + [0.0, 0.3, 0.1])           # just stopped: at rest
    np.testing.assert_allclose(op.hand_base(0.2, ee), ee + [0.0, 0.3, 0.1])
    np.testing.assert_allclose(op.hand_base(0.3, ee), ee)                             # still for 0.3 s: at the EE
    np.testing.assert_allclose(op.hand_base(0.4, ee + [0.01, 0, 0]), ee + [0.01, 0.3, 0.1])   # moving again
    seen = [op.step(1.0 + k / 30, ee) for k in range(300)]
    xyz = np.array([s for s in seen if s is not None])
    Ti = np.linalg.inv(T_true)
    np.testing.assert_allclose(np.median(xyz, axis=0), Ti[:3, :3] @ ee + Ti[:3, 3], atol=0.004)   # 15 mm jitter / sqrt(300)
