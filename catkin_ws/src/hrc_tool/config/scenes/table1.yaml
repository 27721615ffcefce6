# Table 1 of the seed paper: four WPs in a row within reach of the JACO2, a Kinect-like camera
# ~1.5 m from the workspace. Frame: robot_base (REP 103: x forward, y left, z up; metres).
# The robot base stands on the table top (z = 0).
name: table1
table:
  size_m: [1.4, 1.2, 0.75]        # x, y, z extents
  top_z_m: 0.0
robot:
  home_joints_deg: [180.0, 180.0, 60.0, 180.0, 180.0, 0.0]   # placeholder until the sim fixes it
  photo_standoff_m: 0.15          # EE camera height above the WP top for "take WP photo"
human:
  home_hand_m: [0.9, 0.0, 0.15]   # hand at rest on the human's side of the table
camera:
  width: 1280
  height: 720
  vfov_deg: 45.0
  position_m: [0.45, -1.3, 0.75]  # ~1.5 m from the WP row
  target_m: [0.45, 0.0, 0.0]
  rate_hz: 5.0
workpieces:                        # scene order = index order on every WP topic
  - name: wp1
    size_m: [0.3, 0.04, 0.07]      # 0.3 m long across the row, 0.04 m wide, 0.07 m tall
    position_m: [0.45, -0.3, 0.035]
    yaw_deg: 0.0
    tag: {id: 0, size_m: 0.03}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot              # robot | human | free
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
  - name: wp2
    size_m: [0.3, 0.04, 0.07]
    position_m: [0.45, -0.1, 0.035]
    yaw_deg: 0.0
    tag: {id: 1, size_m: 0.03}
    human_task: measure WP width and thickness
    robot_task: take WP photo
    constraint: free
    human_task_time_s: {mean: 12.0, std: 2.0, min: 8.0}
  - name: wp3
    size_m: [0.3, 0.04, 0.07]
    position_m: [0.45, 0.1, 0.035]
    yaw_deg: 0.0
    tag: {id: 2, size_m: 0.03}
    human_task: unfasten 4 screws
    robot_task: take WP photo
    constraint: human
    human_task_time_s: {mean: 15.0, std: 3.0, min: 10.0}
  - name: wp4
    size_m: [0.3, 0.04, 0.07]
    position_m: [0.45, 0.3, 0.035]
    yaw_deg: 0.0
    tag: {id: 3, size_m: 0.03}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
