# One body-tracker frame: the 15 landmarks of hrc_tool.human.skeleton.JOINT_NAMES (OpenNI/NiTE set,
# REP 155-like snake_case names), in header.frame_id (the tracker frame, or robot_base after the
# calibrated extrinsics). header.stamp: when the tracker delivered the frame.
Header header
string body_id
string[] joint_names               # always the 15 names, in hrc_tool.human.skeleton.JOINT_NAMES order
geometry_msgs/Point[] positions    # m; NaN where the tracker has no position
uint8[] tracking_state             # per joint: 0 not tracked, 1 inferred, 2 tracked
