# Table 1 of the seed paper: four WPs in a row within reach of the JACO2, a Kinect-like camera
# ~1.5 m from the workspace. Frame: robot_base (REP 103: x forward, y left, z up; metres).
# The robot base stands on the table top (z = 0).
# The WPs are the paper's 0.04 x 0.3 x 0.07 m boxes lying flat (0.07 m wide face up), so that a
# 50 mm tag (62.5 mm printed, with its white border) fits on the top: a 30 mm tag on a 0.04 m top
# is unreadable from 1.5 m at 1280x720 (measured, perception/README.md).
name: table1
table:
  size_m: [1.4, 1.2, 0.75]        # x, y, z extents
  top_z_m: 0.0
  center_xy_m: [0.45, 0.0]        # the robot stands near one edge, the human opposite
robot:
  home_joints_deg: [168.8, 184.3, 73.5, -23.5, 82.0, 145.3]   # EE at (0.30, 0, 0.35), camera looking down
  photo_standoff_m: 0.15          # EE camera height above the WP top for "take WP photo"
human:
  home_hand_m: [0.9, 0.0, 0.15]   # hand at rest on the human's side of the table
camera:
  width: 1280
  height: 720
  vfov_deg: 45.0
  position_m: [0.45, -1.0, 1.15]  # ~1.5 m from the WP row, looking down at it from the side
  target_m: [0.45, 0.0, 0.0]
  rate_hz: 5.0
randomise:                         # per-trial layout jitter, used when the station runs with randomise_seed >= 0
  xy_jitter_m: 0.03                # uniform in [-0.03, 0.03] m on x and y of each WP centre
  yaw_jitter_deg: 5.0              # uniform in [-5, 5] deg
  min_gap_m: 0.02                  # smallest gap between two WP footprints, m
workpieces:                        # scene order = index order on every WP topic
  - name: wp1
    size_m: [0.3, 0.07, 0.04]      # 0.3 m long across the row, 0.07 m wide, 0.04 m tall
    position_m: [0.45, -0.3, 0.02]
    yaw_deg: 0.0
    tag: {id: 0, size_m: 0.05}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot              # robot | human | free
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
  - name: wp2
    size_m: [0.3, 0.07, 0.04]
    position_m: [0.45, -0.1, 0.02]
    yaw_deg: 0.0
    tag: {id: 1, size_m: 0.05}
    human_task: measure WP width and thickness
    robot_task: take WP photo
    constraint: free
    human_task_time_s: {mean: 12.0, std: 2.0, min: 8.0}
  - name: wp3
    size_m: [0.3, 0.07, 0.04]
    position_m: [0.45, 0.1, 0.02]
    yaw_deg: 0.0
    tag: {id: 2, size_m: 0.05}
    human_task: unfasten 4 screws
    robot_task: take WP photo
    constraint: human
    human_task_time_s: {mean: 15.0, std: 3.0, min: 10.0}
  - name: wp4
    size_m: [0.3, 0.07, 0.04]
    position_m: [0.45, 0.3, 0.02]
    yaw_deg: 0.0
    tag: {id: 3, size_m: 0.05}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
