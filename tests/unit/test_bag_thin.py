"""The driver-format bag's /safety/status thinning keeps every change of the held verdict and a message per keep_s."""

from pathlib import Path

import rosbag
import rospy
from std_msgs.msg import Int32

from hrc_tool.msg import SafetyStatus
from hrc_tool.ros.bag_thin import thin_safety_status


def _status(t: float, held: bool) -> SafetyStatus:
    msg = SafetyStatus()
    msg.header.stamp = rospy.Time.from_sec(t)
    msg.enabled = True
    msg.scale = 0.0 if held else 1.0
    msg.reason = "protective_stop:head" if held else "free"
    return msg


def test_thinning_keeps_each_change_and_one_per_period(tmp_path: Path) -> None:
    bag = tmp_path / "s.bag"
    with rosbag.Bag(str(bag), "w") as b:
        for k in range(100):                       # 100 Hz for 1 s: free until 0.5 s, then held
            t = 1.0 + k / 100.0
            b.write("/safety/status", _status(t, k >= 50), rospy.Time.from_sec(t))
            b.write("/robot/goal_done", Int32(k), rospy.Time.from_sec(t))
    assert thin_safety_status(bag, keep_s=0.195) == 100 - 6   # 0.195: the 0.01 s steps sum to just under 0.2
    with rosbag.Bag(str(bag)) as b:
        kept = [(round(m.header.stamp.to_sec(), 2), m.scale) for _, m, _ in b.read_messages(topics=["/safety/status"])]
        others = sum(1 for _ in b.read_messages(topics=["/robot/goal_done"]))
    # 1.0 (first), 1.2, 1.4 (a period on), 1.5 (the hold starts), 1.7, 1.9.
    assert kept == [(1.0, 1.0), (1.2, 1.0), (1.4, 1.0), (1.5, 0.0), (1.7, 0.0), (1.9, 0.0)]
    assert others == 100
