table1_bad_inputs:
  holds: Table 1, the tool, participant 3; 20 s after the go a burst of bad inputs (NaN hand poses, a wrong-length WP array,
    an unknown constraint code, a negative T_min, goal_done of WP 99)
  command: scripts/record_session bags/table1_bad_inputs.bag --bad-inputs-at 20 -- seed:=3 hand_time_source:=stamp
  size_mb: 4.43
  session:
    complete: true
    total_s: 101.22999999999999
    robot_idle_pct: 59.18206065395637
    human_idle_pct: 29.63219072014224
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.020000000000003126
    stop_max_shift_s: 0.020000000000010232
    twists_compared: 22742
    twists_matched: 22133
    first_divergence_s: 2.049999999
table1_crash:
  holds: Table 1, the tool, participant 4; kill -9 of perception 15 s after the go and of robot_twist 10 s later (both respawned)
  command: scripts/record_session bags/table1_crash.bag --kill perception@15 --kill robot_twist@25 -- seed:=4 hand_time_source:=stamp
  size_mb: 4.91
  session:
    complete: true
    total_s: 97.41
    robot_idle_pct: 58.65927522841603
    human_idle_pct: 31.971392398111067
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.019999999000006596
    twists_compared: 21628
    twists_matched: 20805
    first_divergence_s: 2.1
row6_tool:
  holds: row6 (six WPs), the tool, participant 1 on randomised layout 1
  command: scripts/record_session bags/row6_tool.bag -- scene_name:=row6 seed:=1 randomise_seed:=1 hand_time_source:=stamp
  size_mb: 4.88
  session:
    complete: true
    total_s: 113.03
    robot_idle_pct: 73.44952667433424
    human_idle_pct: 23.91400513138105
  offline_replay:
    ok: true
    belief_max_err: 2.3314683517128287e-15
    goal_max_shift_s: 0.010000001000008751
    stop_max_shift_s: 0.0
    twists_compared: 25142
    twists_matched: 23860
    first_divergence_s: 2.04
table1_tool:
  holds: Table 1, the tool (four nodes, default profile), participant 0, layout as in the file
  command: scripts/record_session bags/table1_tool.bag -- seed:=0 hand_time_source:=stamp
  size_mb: 4.9
  session:
    complete: true
    total_s: 96.35000000000001
    robot_idle_pct: 57.54021795537105
    human_idle_pct: 30.219685176959008
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.01999999999999602
    twists_compared: 21466
    twists_matched: 20728
    first_divergence_s: 2.02
table1_baseline:
  holds: Table 1, the Algorithm 2 baseline, participant 0
  command: scripts/record_session bags/table1_baseline.bag -- seed:=0 algorithm:=2
  size_mb: 4.6
  session:
    complete: true
    total_s: 105.34
    robot_idle_pct: 65.6445794569964
    human_idle_pct: 32.94728181792292
  offline_replay:
    ok: true
    belief_max_err: 0.0
    goal_max_shift_s: 0.010000000000005116
    stop_max_shift_s: 0.0
    twists_compared: 20460
    twists_matched: 20419
    first_divergence_s: 98.379999999
table1_hard:
  holds: Table 1, the tool, the hard participant (tracking gaps, bursts, the hand moving while it works, real-shaped reaches),
    participant 2 on layout 2
  command: scripts/record_session bags/table1_hard.bag -- seed:=2 randomise_seed:=2 difficulty:=hard hand_time_source:=stamp
  size_mb: 4.83
  session:
    complete: true
    total_s: 99.71000000000001
    robot_idle_pct: 66.3925383612476
    human_idle_pct: 34.54350951158359
  offline_replay:
    ok: true
    belief_max_err: 2.220446049250313e-16
    goal_max_shift_s: 0.020000000000003126
    stop_max_shift_s: 0.019999998999992386
    twists_compared: 21519
    twists_matched: 20638
    first_divergence_s: 2.049999999
