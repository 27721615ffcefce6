# Scene 'table1' world camera, from scripts/sim_extrinsics (camera at [0.45, -1.0, 1.15] looking at [0.45, 0.0, 0.0]).
format: hrc_calibration.extrinsics
format_version: 1
parent_frame: robot_base
child_frame: camera_color_optical_frame
translation_m:
- 0.45
- -1.0
- 1.15
rotation_xyzw:
- -0.936644415497019
- -0.0
- -0.0
- 0.3502816565540475
method: sim_ground_truth
