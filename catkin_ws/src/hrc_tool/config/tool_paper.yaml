# The paper profile: the tool exactly as the seed paper (Pulikottil et al.) describes it; where the paper
# is silent, as the authors' own code (repository terrinbabu/ROS) does; where both are silent,
# the project's choice, marked "(ours)". Load it with `roslaunch hrc_tool tool.launch profile:=paper`.
# Same keys as config/tool.yaml (the default profile); docs/design.md, section 12, compares them.
probability_threshold: 0.9   # P^T: Algorithm I line 2 "P^T(G^h) <- 0.9"; Sec. 2.2 "(set at 0.9)"
human_goal_prediction:
  cost: squared              # Sec. 2.1 defers the likelihood to Dragan & Srinivasa [21] (quadratic cost); the authors'
                             # humpred.py squares it: P_i ~ exp(-(C_sofar + C(Q,g_i))^2) / exp(-C(S,g_i)^2). The linear
                             # cost never holds P > P^T through T_min on a dwell (0/15 trials complete, filter_window 1 or 5)
  beta: 10.0                 # 1/m; paper silent; authors' humpred.py: cost = 10 x Euclidean distance
  time_cost_mps: 0.0         # m/s; Eq. 1 has no time term (kappa = 0: exactly the observed path length)
  filter_window: 5           # samples, median of the hand: (ours, the default profile's). humpred.py takes each raw
                             # sample, but its tf_to_hand.cpp follows one named hand and re-sends its last pose when the
                             # tracker misses it; our closest-hand tracker takes the resting hand when the working
                             # hand drops out (1.5 % of frames), and under the squared cost one such sample sends P(WP)
                             # from 1 to 0 and restarts the continuous timer. Swept (Table 1, 15 participants): 1: 0/15
                             # trials complete, 3: 12/15, 5: 15/15
  evidence_window: 0         # samples; unused without carry_belief (0 = filter_window)
  max_gap_s: 0.5             # s; humpred.py restarts the prediction when the hand is lost (NaN) = a gap
  goal_radius_m: 0.15        # m; unused with time_cost_mps 0 (the at-goal test only feeds the time term)
  rest_speed_mps: 0.12       # m/s; Eq. 1 "from the initial position p0" of the reach: paper and humpred.py
  rest_time_s: 0.2           # s;   silent on when a reach starts; S is re-anchored at each new reach: (ours)
  leave_radius_m: 0.05       # m;   the default profile's rule, unchanged
  rest_away_is_start: true   # Eq. 1 runs "from the initial position p0" of a reach; a hand resting away from every WP
                             # (home, waiting) is on no reach, so p0 is where it rests and the belief the prior: (ours;
                             # humpred.py resets S only when its float exp underflows). Without it the squared path
                             # term, grown by tracker noise while the hand waits at home, gives the WP nearest home
                             # P = 1, the stop rule holds the robot off it, and a human waiting for that WP (a human
                             # constraint) waits for ever: 13/15 trials at a 30 s photo hold; with it 15/15 at 1, 15, 30 s
  speed_window_s: 0.2        # s;   (ours, as above)
  carry_belief: false        # Eq. 1 evaluated from the reach's start S (ours: the recursive filter)
  switch_rate_hz: 0.0        # 1/s; Eq. 1 has no goal switching (ours)
  heading_sd_rad: 0.0        # rad; Eq. 1 has no heading term (0 = off)
  goal_half_extent_m: [0.0, 0.0]  # m; Eq. 1's goals are points (the WP poses)
  restart_warmup_s: 0.3      # s; paper and humpred.py silent on node restarts: (ours, as the default profile)
  restart_warmup_max_s: 1.0  # s; (ours)
  hand_time_source: receipt  # humpred.py subscribes to a geometry_msgs/Pose and uses it on arrival
robot_goal:
  rate_hz: 100.0             # Hz; delta t of Algorithm I; paper silent: (ours, a 100 Hz cycle)
  timer_mode: continuous     # Algorithm I lines 9-11 "Timer start" / "Timer stop"; Sec. 2.2 "The timer stops
                             # once P is lower than the threshold": restart from zero at the next rise
  belief_timeout_s: 0.5      # s; paper silent: (ours) a stale belief holds the timers
  stall_after_s: 10.0        # s; (ours) only reports a constraint Algorithm I will wait on; changes nothing
  stall_min_dwell_s: 1.0     # s; (ours) as above
  accept_task_done: false    # Algorithm I frees robot constraints by T_min only
robot_stop:
  rate_hz: 100.0             # Hz; (ours)
  belief_timeout_s: 0.5      # s; (ours) missing/stale inputs stop the robot
  goals_timeout_s: 0.5       # s; (ours)
  # The paper's rule (its text): stop when no possible goal, or when the only one left is the
  # human's most likely WP with P > P^T. The authors' pomdp_stop.cpp drops "P > P^T" (argmax alone): rule: argmax.
  rule: threshold
robot_twist:
  rate_hz: 100.0                   # Hz; (ours)
  translation_switch_m: 0.075      # m; authors' itia_hindsight_assistance_policy Huber translation switch
  rotation_switch_rad: 0.0436332   # rad; same file: pi/72
  translation_cost: 15.0           # same file: robot translation cost multiplier
  rotation_cost: 0.15              # same file: robot rotation cost multiplier
  cruise_linear_mps: 0.2           # m/s; paper silent: the JACO2 limit (ours)
  cruise_angular_radps: 0.6        # rad/s; (ours)
  max_linear_mps: 0.2              # m/s; JACO2 Cartesian limit (Kinova spec, settable 0.04-0.2)
  max_angular_radps: 1.07          # rad/s; JACO2 (settable 0.16-1.07)
  commit_radius_m: 0.03            # m; the authors' robot switched to a planned move within 0.03 m of the target
  commit_max_probability: 0.5      # (ours) no commitment to a WP the human is as likely as not to be on
  hold_without_target: false       # the QMDP formula: a hypothesis without a target contributes zero, the
                                   # others still move the robot
  human_aware: false               # the paper: the cheapest possible goal pose, whatever the hand
  hand_clearance_m: 0.35           # m; unused with human_aware false
  hand_timeout_s: 0.5              # s; unused with human_aware false
  retreat: done                    # (ours) the paper is silent on an arm with nothing left to do; holding it over its last
                                   # WP, a human-constraint WP whose human task is still to come, keeps the human off it
                                   # and the session never completes: home once every robot goal is done, nothing else
  home_pose: [0.30, 0.0, 0.35, 0.7071068, -0.7071068, 0.0, 0.0]   # m and unit quaternion (x y z, qx qy qz qw), robot_base: (ours) the station's home EE pose
  held_switch_s: 0.0               # s; (ours, off: the paper's twist does not hear the safety layer, which its station had not)
  held_avoid_s: 5.0                # s; (ours) unused while held_switch_s is 0
  retreat_level_first: false       # (ours, off) the retreat goes straight to home_pose
  ee_pose_timeout_s: 0.2           # s; (ours) stale EE pose -> zero twist
  belief_timeout_s: 0.5            # s; (ours)
  goals_timeout_s: 0.5             # s; (ours)
  stop_timeout_s: 0.5              # s; (ours)
