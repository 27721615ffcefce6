"""Disturb a running station session, for recording the hard reference bags: at given sim times publish a
burst of bad tool inputs and/or kill -9 a node (roslaunch respawns it). Runs as one more node on the
session's master; started by scripts/record_session --bad-inputs-at / --kill (as
``python -m hrc_tool.ros.disturb_session``; scripts/disturb_session is the same command).

Usage: scripts/disturb_session [--bad-inputs-at S] [--kill NODE@S ...]
The bad inputs (each must be refused with a logged reason, nothing already done lost, the robot safe):
5 hand poses with a NaN, a /workpieces/poses of the wrong length, /workpieces/constraints with an
unknown code (7), a /human/min_task_time with a negative time, a /robot/goal_done for a WP that does
not exist. Times are s of sim time since the tool was ready (/tool/ready true).
"""

from __future__ import annotations

import argparse
import os
import signal

import rosgraph
import rospy
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from std_msgs.msg import Bool, Float32MultiArray, Int32, Int32MultiArray

from hrc_tool.experiment.harness import node_pid


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="disturb_session", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bad-inputs-at", type=float, help="s after the tool was ready")
    ap.add_argument("--kill", action="append", default=[], metavar="NODE@S", help="kill -9 /NODE at S s")
    args = ap.parse_args(rospy.myargv()[1:] if argv is None else argv)
    rospy.init_node("disturb_session")
    plan: list[tuple[float, str]] = []
    if args.bad_inputs_at is not None:
        plan.append((args.bad_inputs_at, "bad"))
    for k in args.kill:
        node, _, at = k.partition("@")
        plan.append((float(at), "kill:" + node))
    plan.sort()
    ready: list[float] = []
    rospy.Subscriber("tool/ready", Bool, lambda m: ready.append(rospy.get_time()) if m.data and not ready else None)
    hand = rospy.Publisher("human/hand_pose", Pose, queue_size=10)
    hand_st = rospy.Publisher("human/hand_pose_stamped", PoseStamped, queue_size=10)
    wps = rospy.Publisher("workpieces/poses", PoseArray, queue_size=1)
    codes = rospy.Publisher("workpieces/constraints", Int32MultiArray, queue_size=1)
    tmin = rospy.Publisher("human/min_task_time", Float32MultiArray, queue_size=1)
    done = rospy.Publisher("robot/goal_done", Int32, queue_size=1)
    master = rosgraph.Master(rospy.get_name())
    rate = rospy.Rate(50)
    while not rospy.is_shutdown() and plan:
        if ready and rospy.get_time() - ready[0] >= plan[0][0]:
            _, what = plan.pop(0)
            if what == "bad":
                for _ in range(5):
                    p = Pose()
                    p.position.x, p.position.y, p.position.z = float("nan"), 0.0, 0.1
                    p.orientation.w = 1.0
                    hand.publish(p)
                    st = PoseStamped(pose=p)
                    st.header.stamp, st.header.frame_id = rospy.Time.now(), "robot_base"
                    hand_st.publish(st)
                    rospy.sleep(0.01)
                bad = PoseArray()
                bad.header.frame_id = "robot_base"
                bad.poses = [Pose()] * 3
                for q in bad.poses:
                    q.orientation.w = 1.0
                wps.publish(bad)
                codes.publish(Int32MultiArray(data=[1, 7, 2, 1]))
                tmin.publish(Float32MultiArray(data=[12.0, -1.0, 12.0, 12.0]))
                done.publish(Int32(data=99))
                rospy.logwarn(f"{rospy.get_name()}: published a burst of bad tool inputs")
            else:
                node = what.split(":", 1)[1]
                try:
                    uri = master.lookupNode("/" + node)
                    pid = node_pid(uri, rospy.get_name())
                    os.kill(pid, signal.SIGKILL)
                    rospy.logwarn(f"{rospy.get_name()}: kill -9 /{node} (pid {pid})")
                except Exception as exc:  # noqa: BLE001 - reported, the session goes on
                    rospy.logerr(f"{rospy.get_name()}: could not kill /{node}: {exc}")
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    rospy.spin()


if __name__ == "__main__":
    main()
