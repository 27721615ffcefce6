# Six WPs on an arc around the robot, turned towards it, with other constraints and tasks than
# Table 1 and a camera on the human's side: proves that nothing is hard-coded to Table 1.
# Frame: robot_base (REP 103, metres); the robot base stands on the table top (z = 0).
name: row6
table:
  size_m: [1.5, 1.6, 0.75]
  top_z_m: 0.0
  center_xy_m: [0.5, 0.0]         # the robot stands near the table edge, the human opposite
robot:
  home_joints_deg: [168.8, 184.3, 73.5, -23.5, 82.0, 145.3]
  photo_standoff_m: 0.12
human:
  home_hand_m: [1.0, 0.0, 0.15]
camera:
  width: 1280
  height: 720
  vfov_deg: 50.0
  position_m: [1.35, 0.0, 1.0]    # behind the human's side of the table, ~1.2 m from the arc
  target_m: [0.35, 0.0, 0.0]
  rate_hz: 5.0
randomise:                         # used when the station runs with a seed
  xy_jitter_m: 0.03
  yaw_jitter_deg: 10.0
  min_gap_m: 0.02
workpieces:
  - name: wp1
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.231, -0.444, 0.02]
    yaw_deg: -62.5
    tag: {id: 10, size_m: 0.05}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
  - name: wp2
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.397, -0.304, 0.02]
    yaw_deg: -37.5
    tag: {id: 11, size_m: 0.05}
    human_task: measure WP width and thickness
    robot_task: take WP photo
    constraint: free
    human_task_time_s: {mean: 12.0, std: 2.0, min: 8.0}
  - name: wp3
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.488, -0.108, 0.02]
    yaw_deg: -12.5
    tag: {id: 12, size_m: 0.05}
    human_task: unfasten 4 screws
    robot_task: take WP photo
    constraint: human
    human_task_time_s: {mean: 15.0, std: 3.0, min: 10.0}
  - name: wp4
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.488, 0.108, 0.02]
    yaw_deg: 12.5
    tag: {id: 13, size_m: 0.05}
    human_task: insert 2 pins
    robot_task: take WP photo
    constraint: human
    human_task_time_s: {mean: 10.0, std: 2.0, min: 6.0}
  - name: wp5
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.397, 0.304, 0.02]
    yaw_deg: 37.5
    tag: {id: 14, size_m: 0.05}
    human_task: fasten 4 screws
    robot_task: take WP photo
    constraint: robot
    human_task_time_s: {mean: 18.0, std: 3.0, min: 12.0}
  - name: wp6
    size_m: [0.2, 0.08, 0.04]
    position_m: [0.231, 0.444, 0.02]
    yaw_deg: 62.5
    tag: {id: 15, size_m: 0.05}
    human_task: inspect the surface
    robot_task: take WP photo
    constraint: free
    human_task_time_s: {mean: 8.0, std: 1.5, min: 5.0}
