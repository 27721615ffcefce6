table1_bad_inputs:
  holds: Table 1, the tool, participant 3; 20 s after the go a burst of bad inputs (NaN hand poses, a wrong-length WP array,
    an unknown constraint code, a negative T_min, goal_done of WP 99)
  command: scripts/record_session bags/table1_bad_inputs.bag --bad-inputs-at 20 -- seed:=3 hand_time_source:=stamp
  size_mb: 4.61
  dropped_topics:
  - /robot_twist/status
  session:
    complete: true
    total_s: 104.58
    robot_idle_pct: 63.2625741059476
    human_idle_pct: 30.037610760183597
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.01999999899999949
    stop_max_shift_s: 0.0
    twists_compared: 23724
    twists_matched: 23266
    first_divergence_s: 2.1
  live_replay:
    ok: true
    graph: four nodes
    rate: 0.5
    played_s: 106.78
    wall_s: 235.7
    belief_max_err: 0.0
    goal_max_shift_s: 0.012356841000000784
    stop_max_shift_s: 0.0
    twists_compared: 23648
    twists_matched: 23197
    first_divergence_s: 2.14
table1_crash:
  holds: Table 1, the tool, participant 4; kill -9 of perception 15 s after the go and of robot_twist 10 s later (both respawned)
  command: scripts/record_session bags/table1_crash.bag --kill perception@15 --kill robot_twist@25 -- seed:=4 hand_time_source:=stamp
  size_mb: 4.44
  dropped_topics:
  - /robot_twist/status
  session:
    complete: true
    total_s: 99.28999999999999
    robot_idle_pct: 57.36730788599053
    human_idle_pct: 28.32443683452513
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.01999999899999949
    stop_max_shift_s: 0.0
    twists_compared: 22295
    twists_matched: 21796
    first_divergence_s: 2.06
  live_replay:
    ok: true
    graph: four nodes
    rate: 0.5
    played_s: 101.57
    wall_s: 210.2
    belief_max_err: 0.0
    goal_max_shift_s: 0.02519528099999846
    stop_max_shift_s: 0.0
    twists_compared: 22295
    twists_matched: 22128
    first_divergence_s: 2.06
row6_tool:
  holds: row6 (six WPs), the tool, participant 1 on randomised layout 1
  command: scripts/record_session bags/row6_tool.bag -- scene_name:=row6 seed:=1 randomise_seed:=1 hand_time_source:=stamp
  size_mb: 4.84
  dropped_topics:
  - /robot_twist/status
  session:
    complete: true
    total_s: 111.76
    robot_idle_pct: 73.49677881173942
    human_idle_pct: 24.003817704903376
  offline_replay:
    ok: true
    belief_max_err: 5.551115123125783e-16
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.00999999899998727
    twists_compared: 25004
    twists_matched: 24119
    first_divergence_s: 2.109999999
  live_replay:
    ok: true
    graph: four nodes
    rate: 0.5
    played_s: 114.21
    wall_s: 241.4
    belief_max_err: 0.0
    goal_max_shift_s: 0.00883733599999914
    stop_max_shift_s: 0.008803436000007991
    twists_compared: 24989
    twists_matched: 24591
    first_divergence_s: 2.14
table1_tool:
  holds: Table 1, the tool (four nodes, default profile but hand_time_source:=stamp), participant 0, layout as in the file
  command: scripts/record_session bags/table1_tool.bag -- seed:=0 hand_time_source:=stamp
  size_mb: 4.57
  dropped_topics:
  - /robot_twist/status
  session:
    complete: true
    total_s: 103.47
    robot_idle_pct: 60.05605489513871
    human_idle_pct: 28.93270190973228
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.020000000000003126
    stop_max_shift_s: 0.020000000000010232
    twists_compared: 23300
    twists_matched: 22505
    first_divergence_s: 2.1
  live_replay:
    ok: true
    graph: four nodes
    rate: 0.5
    played_s: 105.92
    wall_s: 235.4
    belief_max_err: 0.0
    goal_max_shift_s: 0.02410025500000046
    stop_max_shift_s: 0.006345443000000728
    twists_compared: 23295
    twists_matched: 22922
    first_divergence_s: 2.1
table1_baseline:
  holds: Table 1, the Algorithm 2 baseline, participant 0
  command: scripts/record_session bags/table1_baseline.bag -- seed:=0 algorithm:=2
  size_mb: 4.9
  dropped_topics: []
  session:
    complete: true
    total_s: 112.26
    robot_idle_pct: 67.01407446998041
    human_idle_pct: 32.329710791020844
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.0
    twists_compared: 22093
    twists_matched: 22093
    first_divergence_s: null
  live_replay:
    ok: true
    graph: baseline node
    rate: 0.5
    played_s: 113.85
    wall_s: 234.5
    belief_max_err: 0.0
    goal_max_shift_s: 0.010921183999997197
    stop_max_shift_s: 0.0
    twists_compared: 22093
    twists_matched: 22091
    first_divergence_s: 67.069999999
table1_hard:
  holds: Table 1, the tool, the hard participant (tracking gaps, bursts, the hand moving while it works, real-shaped reaches),
    participant 2 on layout 2
  command: scripts/record_session bags/table1_hard.bag -- seed:=2 randomise_seed:=2 difficulty:=hard hand_time_source:=stamp
  size_mb: 4.31
  dropped_topics:
  - /robot_twist/status
  session:
    complete: true
    total_s: 105.67999999999999
    robot_idle_pct: 68.61279333838002
    human_idle_pct: 31.144335101249045
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.02999999999999936
    stop_max_shift_s: 0.019999999000006596
    twists_compared: 23484
    twists_matched: 22909
    first_divergence_s: 2.129999999
  live_replay:
    ok: true
    graph: four nodes
    rate: 0.5
    played_s: 107.47
    wall_s: 228.2
    belief_max_err: 0.0
    goal_max_shift_s: 0.02487262700000059
    stop_max_shift_s: 0.01823250900000062
    twists_compared: 23484
    twists_matched: 23237
    first_divergence_s: 2.229999999
table1_drivers:
  holds: Table 1 through hardware.launch (kinova_adapter, apriltag_ros_adapter, body_tracker_adapter on TF, the safety layer)
    against the simulator speaking kinova-ros, apriltag_ros and openni_tracker TF; participant 4
  command: 'scripts/make_reference_bags --driver-format   # hardware_sim.launch seed:=4 real_time_factor:=1.0 camera_rate:=2
    hand_time_source:=stamp'
  size_mb: 3.6
  dropped_topics:
  - /robot_twist/status
  - /human/skeleton
  - /tf (the simulated arm's link frames)
  - '/safety/status (thinned: every change of the held verdict, else one per 0.2 s)'
  session:
    complete: true
    total_s: 80.05
    robot_idle_pct: 68.15740162398504
    human_idle_pct: 6.433479076826973
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.01999999899999949
    stop_max_shift_s: 0.0
    twists_compared: 10886
    twists_matched: 10776
    first_divergence_s: 14.339999999
  hardware_replay:
    ok: true
    rate: 0.5
    played_s: 83.21
    wall_s: 174.8
    belief_max_err: 0.0
    goal_max_shift_s: 0.008505501000000137
    stop_max_shift_s: 0.0
    twists_compared: 10865
    twists_matched: 10681
