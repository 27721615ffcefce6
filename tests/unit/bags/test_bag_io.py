"""Bags without ROS (hrc_tool.experiment.bag_io, rosbags) against the real rosbag library: written by one,
read by the other, custom hrc_tool messages included; damaged bags read as far as they are readable."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hrc_tool.experiment.bag_io import BagError, read_topics
from hrc_tool.experiment.bag_replay import load

rosbag = pytest.importorskip("rosbag", reason="the ROS rosbag Python library (Debian python3-rosbag) is needed")
import rospy  # noqa: E402
from geometry_msgs.msg import Pose  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Int32MultiArray  # noqa: E402

from hrc_tool.msg import PossibleGoals  # noqa: E402

MSG_DIR = Path(__file__).resolve().parents[3] / "catkin_ws/src/hrc_tool/msg"


def _possible(seq: int, t: float) -> PossibleGoals:
    m = PossibleGoals(wp_indices=[seq % 4], constraints=[1, 3, 2, 1], timers_s=[0.5 * seq, 0.0, 0.0, 0.0],
                      done=[False, seq > 5, False, False], all_done=False, violations=0, stalled=[])
    m.header.stamp = rospy.Time.from_sec(t)
    return m


def write_with_rosbag(path: Path, n: int = 20, clock_back_at: int | None = None) -> None:
    with rosbag.Bag(str(path), "w", compression="lz4", chunk_threshold=2048) as bag:
        for i in range(n):
            t = rospy.Time.from_sec(1.0 + 0.1 * i)
            bag.write("/robot/possible_goals", _possible(i, t.to_sec()), t)
            p = Pose()
            p.position.x, p.position.y, p.position.z = 0.1 * i, 0.2, 0.3
            p.orientation.w = 1.0
            bag.write("/human/hand_pose", p, t)
            clock = t if clock_back_at is None or i < clock_back_at else rospy.Time.from_sec(t.to_sec() - 1.0)
            bag.write("/clock", Clock(clock=clock), t)
        bag.write("/workpieces/constraints", Int32MultiArray(data=[1, 3, 2, 1]), rospy.Time.from_sec(1.0))


def test_a_bag_written_by_rosbag_is_read_by_rosbags_custom_messages_included(tmp_path: Path) -> None:
    path = tmp_path / "a.bag"
    write_with_rosbag(path)
    d = read_topics(path, ["/robot/possible_goals", "/human/hand_pose"])
    assert d.indexed and not d.problems
    assert d.types["/robot/possible_goals"] == "hrc_tool/PossibleGoals"
    goals = d.messages["/robot/possible_goals"]
    assert len(goals) == 20 and [round(t, 6) for t, _ in goals[:2]] == [1.0, 1.1]
    m = goals[7][1]
    assert list(m.wp_indices) == [3] and list(m.constraints) == [1, 3, 2, 1] and list(m.done) == [False, True, False, False]
    assert m.timers_s[0] == pytest.approx(3.5) and m.header.stamp.sec == 1 and m.header.stamp.nanosec == 700000000
    assert d.messages["/human/hand_pose"][4][1].position.x == pytest.approx(0.4)


def test_a_bag_written_by_rosbags_is_read_by_rosbag_custom_messages_included(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg((MSG_DIR / "PossibleGoals.msg").read_text(), "hrc_tool/msg/PossibleGoals"))
    Goals = store.types["hrc_tool/msg/PossibleGoals"]
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    path = tmp_path / "b.bag"
    with Writer(path) as w:
        conn = w.add_connection("/robot/possible_goals", "hrc_tool/msg/PossibleGoals", typestore=store)
        for i in range(5):
            msg = Goals(header=Header(seq=i, stamp=Time(sec=2, nanosec=i * 1000), frame_id=""),
                        wp_indices=np.array([i], dtype=np.int32), constraints=np.array([1, 2], dtype=np.int32),
                        timers_s=np.array([0.25 * i, 0.0]), done=np.array([i > 2, False]), all_done=False, violations=i,
                        stalled=np.array([], dtype=np.int32))
            w.write(conn, 2_000_000_000 + i * 10_000_000, store.serialize_ros1(msg, "hrc_tool/msg/PossibleGoals"))
    with rosbag.Bag(str(path)) as bag:
        info = bag.get_type_and_topic_info().topics
        assert info["/robot/possible_goals"].msg_type == "hrc_tool/PossibleGoals"
        rows = list(bag.read_messages(topics=["/robot/possible_goals"]))
    assert len(rows) == 5
    _, m, t = rows[3]
    assert list(m.wp_indices) == [3] and m.timers_s[0] == pytest.approx(0.75) and list(m.done) == [True, False]
    assert m.violations == 3 and m.header.stamp.nsecs == 3000 and t.to_sec() == pytest.approx(2.03)
    assert PossibleGoals._md5sum == rows[3][1]._md5sum   # the same type as the catkin-built one


def test_a_cut_bag_is_read_up_to_the_cut_and_says_so(tmp_path: Path) -> None:
    path = tmp_path / "a.bag"
    write_with_rosbag(path, n=200)
    data = path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    d = read_topics(cut, ["/robot/possible_goals"])
    assert not d.indexed
    assert any("sequentially" in p for p in d.problems) and any("cut off" in p for p in d.problems)
    goals = d.messages["/robot/possible_goals"]
    assert 50 < len(goals) < 200
    assert [list(m.wp_indices) for _, m in goals[:5]] == [[0], [1], [2], [3], [0]]   # the readable part, in order


def test_an_unindexed_bag_is_read_whole(tmp_path: Path) -> None:
    """A recorder killed before closing the bag leaves no index (as rosbag record's .bag.active)."""
    path = tmp_path / "a.bag"
    write_with_rosbag(path, n=50)
    with rosbag.Bag(str(path)) as bag:
        index_pos = bag._index_data_pos   # where the index (connections and chunk infos) begins
    raw = path.read_bytes()
    unindexed = tmp_path / "unindexed.bag"
    unindexed.write_bytes(raw[:index_pos])
    d = read_topics(unindexed, ["/robot/possible_goals", "/human/hand_pose"])
    assert not d.indexed and len(d.messages["/robot/possible_goals"]) == 50 and len(d.messages["/human/hand_pose"]) == 50


def test_not_a_bag_and_a_bag_without_the_tool_inputs_are_errors_naming_the_problem(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"hello")
    with pytest.raises(BagError, match="not a ROS 1 bag"):
        read_topics(junk, [])
    with pytest.raises(BagError, match="no such file"):
        read_topics(tmp_path / "missing.bag", [])
    path = tmp_path / "a.bag"
    write_with_rosbag(path)
    with pytest.raises(BagError, match="are not in the bag") as err:
        load(str(path))
    for missing in ("/workpieces/poses", "/workpieces/robot_goal_poses", "/human/min_task_time", "/robot/ee_pose"):
        assert missing in str(err.value)
    assert "/workpieces/constraints" not in str(err.value).split("its topics")[0]


def test_a_tool_topic_of_another_type_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "a.bag"
    with rosbag.Bag(str(path), "w") as bag:
        bag.write("/human/hand_pose", Int32MultiArray(data=[1]), rospy.Time.from_sec(1.0))
    with pytest.raises(BagError, match="/human/hand_pose is std_msgs/Int32MultiArray"):
        load(str(path))


def test_an_unknown_message_type_is_skipped_with_a_problem(tmp_path: Path) -> None:
    """A connection whose definition cannot be parsed (a user's own type, damaged): skipped, said, the rest read."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "u.bag"
    with Writer(path) as w:
        good = w.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=store)
        bad = w.add_connection("/their/thing", "their_pkg/msg/Thing", msgdef="int32 x\nNotAType y\n", md5sum="0" * 32)
        Clock_ = store.types["rosgraph_msgs/msg/Clock"]
        Time = store.types["builtin_interfaces/msg/Time"]
        w.write(good, 1_000_000_000, store.serialize_ros1(Clock_(clock=Time(sec=1, nanosec=0)), "rosgraph_msgs/msg/Clock"))
        w.write(bad, 1_000_000_000, b"\x01\x00\x00\x00")
    d = read_topics(path, ["/clock", "/their/thing"])
    assert len(d.messages["/clock"]) == 1 and "/their/thing" not in d.messages
    assert any("their_pkg/msg/Thing" in p for p in d.problems)


def test_time_going_back_is_reported_and_the_replay_stops_there(tmp_path: Path) -> None:
    from geometry_msgs.msg import PoseArray
    from std_msgs.msg import Float32MultiArray

    from hrc_tool.msg import PoseArrays

    path = tmp_path / "a.bag"
    write_with_rosbag(path, n=20, clock_back_at=12)
    with rosbag.Bag(str(path), "a") as bag:
        t = rospy.Time.from_sec(1.0)
        pa = PoseArray()
        pa.poses = [Pose()]
        pa.poses[0].orientation.w = 1.0
        bag.write("/workpieces/poses", pa, t)
        bag.write("/workpieces/robot_goal_poses", PoseArrays(arrays=[pa]), t)
        bag.write("/human/min_task_time", Float32MultiArray(data=[1.0]), t)
        bag.write("/robot/ee_pose", pa.poses[0], t)
    rec = load(str(path))
    assert any("time goes back" in p for p in rec.problems)
    assert rec.end_s == pytest.approx(1.0 + 0.1 * 12)
    assert max(t for t, _, _ in rec.inputs) <= rec.end_s + 1e-9
    assert not math.isnan(rec.end_s)
