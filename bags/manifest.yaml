table1_bad_inputs:
  holds: Table 1, the tool, participant 3; 20 s after the go a burst of bad inputs (NaN hand poses, a wrong-length WP array,
    an unknown constraint code, a negative T_min, goal_done of WP 99)
  command: scripts/record_session bags/table1_bad_inputs.bag --bad-inputs-at 20 -- seed:=3 hand_time_source:=stamp
  size_mb: 3.36
  session:
    complete: true
    total_s: 68.26
    robot_idle_pct: 80.4863756226194
    human_idle_pct: 9.317316142689714
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.029999998999999278
    stop_max_shift_s: 0.019999999999999574
    twists_compared: 15415
    twists_matched: 15232
    first_divergence_s: 2.08
table1_crash:
  holds: Table 1, the tool, participant 4; kill -9 of perception 15 s after the go and of robot_twist 10 s later (both respawned)
  command: scripts/record_session bags/table1_crash.bag --kill perception@15 --kill robot_twist@25 -- seed:=4 hand_time_source:=stamp
  size_mb: 3.39
  session:
    complete: true
    total_s: 70.263333333
    robot_idle_pct: 82.69367617051422
    human_idle_pct: 1.4659139427936143
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.01999999899999949
    stop_max_shift_s: 0.020000000000003126
    twists_compared: 15638
    twists_matched: 15476
    first_divergence_s: 2.1
row6_tool:
  holds: row6 (six WPs), the tool, participant 1 on randomised layout 1
  command: scripts/record_session bags/row6_tool.bag -- scene_name:=row6 seed:=1 randomise_seed:=1 hand_time_source:=stamp
  size_mb: 4.62
  session:
    complete: true
    total_s: 93.82000000000001
    robot_idle_pct: 76.56150074610956
    human_idle_pct: 7.642293752931145
  offline_replay:
    ok: true
    belief_max_err: 5.551115123125783e-16
    goal_max_shift_s: 0.019999999999999574
    stop_max_shift_s: 0.020000000000003126
    twists_compared: 21243
    twists_matched: 20893
    first_divergence_s: 2.1
table1_tool:
  holds: Table 1, the tool (four nodes, default profile), participant 0, layout as in the file
  command: scripts/record_session bags/table1_tool.bag -- seed:=0 hand_time_source:=stamp
  size_mb: 4.02
  session:
    complete: true
    total_s: 75.61999999999999
    robot_idle_pct: 82.04178788680244
    human_idle_pct: 8.489817508595594
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000000675
    stop_max_shift_s: 0.020000000000000462
    twists_compared: 17051
    twists_matched: 16836
    first_divergence_s: 2.0899999989999998
table1_baseline:
  holds: Table 1, the Algorithm 2 baseline, participant 0
  command: scripts/record_session bags/table1_baseline.bag -- seed:=0 algorithm:=2
  size_mb: 3.47
  session:
    complete: true
    total_s: 74.02
    robot_idle_pct: 83.95028370710617
    human_idle_pct: 6.511753580113475
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.0
    twists_compared: 14433
    twists_matched: 14433
    first_divergence_s: null
table1_hard:
  holds: Table 1, the tool, the hard participant (tracking gaps, bursts, the hand moving while it works, real-shaped reaches),
    participant 2 on layout 2
  command: scripts/record_session bags/table1_hard.bag -- seed:=2 randomise_seed:=2 difficulty:=hard hand_time_source:=stamp
  size_mb: 3.96
  session:
    complete: true
    total_s: 75.50999999999999
    robot_idle_pct: 83.4459012051384
    human_idle_pct: 8.974528759104755
  offline_replay:
    ok: true
    belief_max_err: 6.106226635438361e-16
    goal_max_shift_s: 0.020000000000003126
    stop_max_shift_s: 0.029999999000001054
    twists_compared: 16992
    twists_matched: 16845
    first_divergence_s: 3.99
