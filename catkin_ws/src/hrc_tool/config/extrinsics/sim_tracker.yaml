# Simulated Kinect-like body tracker: behind and left of the robot base, 0.95 m above the table,
# looking across the table at the participant's chest (participant stands at x ~ 1.1 m facing -x),
# 1.6 m away (the paper placed its Kinects ~1.5 m from the workspace). child frame 'tracker' uses the
# optical convention (z forward, x right, y down). Used by skeleton_playback (human.launch).
format: hrc_calibration.extrinsics
format_version: 1
parent_frame: robot_base
child_frame: tracker
translation_m:
- -0.35
- 0.45
- 0.95
rotation_xyzw:
- -0.49045923537733604
- 0.6657468783123098
- -0.45274794472602625
- 0.33354179797568473
method: sim_ground_truth (chosen pose, not calibrated)
