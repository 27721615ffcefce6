# Scene 'row6' world camera, from scripts/sim_extrinsics (camera at [1.35, 0.0, 1.0] looking at [0.35, 0.0, 0.0]).
format: hrc_calibration.extrinsics
format_version: 1
parent_frame: robot_base
child_frame: camera_color_optical_frame
translation_m:
- 1.35
- 0.0
- 1.0
rotation_xyzw:
- -0.6532814824381882
- -0.6532814824381883
- 0.27059805007309845
- 0.27059805007309845
method: sim_ground_truth
