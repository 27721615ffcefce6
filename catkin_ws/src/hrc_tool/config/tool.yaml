# The default profile: parameters of the four tool nodes (SI units). tool.launch loads this file at the
# launch namespace, so each block becomes the private parameters of the node of the same name (and the
# single-process node `tool` reads the same blocks). config/tool_paper.yaml is the paper profile; the README
# compares the two and says why the default departs where it does.
probability_threshold: 0.9   # P^T, set once for robot_goal and robot_stop (must be in (0, 1))
human_goal_prediction:
  # Chosen on real Kinect v2 reaches (scripts/eval_prediction, actor A only) and checked on our simulated
  # sessions (scripts/tune_prediction); docs/design.md, section 6.
  beta: 40.0                 # 1/m, rationality
  cost: linear               # linear = Eq. 1 (beta x path length); squared = seed humpred.py (use beta 10, carry_belief false)
  carry_belief: true         # fold the evidence in sample by sample; keep it over tracking gaps (false = Eq. 1 from S)
  switch_rate_hz: 0.5        # 1/s, hazard of the human changing goal (bounds how sure the belief gets)
  heading_sd_rad: 0.2618     # rad (15 deg), heading term: hand displacement since S vs goal direction; 0 = off
  heading_outlier: 0.03      # heading likelihood floor: a hand heading to none of the WPs favours none
  curvature_bias_rad: 0.0    # rad, a person's initial heading minus goal direction seen from above (+ CCW)
  heading_min_m: 0.01        # m, heading term off until the hand is this far from S ...
  heading_full_m: 0.03       # m, ... and at full weight from here
  goal_half_extent_m: [0.15, 0.035]  # m, WP region (half length along / across its yaw): the paper's 0.3 x 0.07 m boxes
  time_cost_mps: 0.6         # m/s, dwell evidence kappa; 0 = pure path-length cost
  goal_radius_m: 0.15        # m, hand within this of its nearest WP region is "at" that WP
  work_speed_mps: 0.2        # m/s, at a WP and slower than this = working on it (dwell evidence)
  rest_speed_mps: 0.12       # m/s, filtered hand speed below this = slow / resting
  rest_time_s: 0.2           # s, slow this long = resting
  leave_radius_m: 0.05       # m, leaving the rest point by this much = new reach (not while over the same WP)
  filter_window: 5           # samples, component-wise median of the hand position (1 = raw); 3 let two-sample glitches re-anchor
  evidence_window: 5         # samples, median of the hand for the evidence (progress, heading) only; 0 = filter_window. 3 lags one sample less but stalled 3 of 10 full-stack study trials (docs/study, README)
  reach_window: 1            # samples, median of the hand for the evidence mid-reach on a reach from a rest away from every WP; 0 = evidence_window.
                             # 1 = the raw hand: ahead of the seed's formula on real Kinect reaches, no longer Table 1 sessions (docs/design.md, section 6)
  reach_radius_m: 0.15       # m, mid-reach = the hand farther than this from every WP region (near a WP the evidence keeps its median)
  reach_gate_m: 0.1          # m, mid-reach a raw sample farther than this from the filtered hand is a tracker outlier: the evidence keeps its median (0 = no gate)
  speed_window_s: 0.2        # s, window of the hand speed estimate
  max_gap_s: 0.5             # s, a longer gap in hand samples restarts the speed estimate (and, without carry_belief, the reach)
  max_step_s: 0.1            # s, a longer sample interval counts as this much for the hazard and dwell evidence
  hand_time_source: receipt  # receipt (paper: human/hand_pose, timed on arrival) | stamp (human/hand_pose_stamped, header.stamp)
  restart_warmup_s: 0.3      # s, after a respawn no belief until this much hand-sample time is folded in and some WP is
                             # above P^T (robot_goal holds its timers meanwhile: the prior's near-uniform first beliefs
                             # would restart them); 0 = at once
  restart_warmup_max_s: 1.0  # s, ... or this much, whatever the belief (a hand on no WP)
robot_goal:
  rate_hz: 100.0             # Hz, Algorithm I cycle (delta t)
  timer_mode: continuous     # continuous (paper: restart below P^T) | cumulative
  belief_timeout_s: 0.5      # s, older belief -> timers held
  stall_after_s: 10.0        # s, report a robot constraint the human left before T_min after this (status + rosout)
  stall_min_dwell_s: 1.0     # s, ... when the human's presence had counted at least this much of T_min
  accept_task_done: false    # human/task_done (std_msgs/Int32 WP) frees a robot constraint: a recovery, not in the paper
robot_stop:
  rate_hz: 100.0             # Hz
  belief_timeout_s: 0.5      # s, older belief -> stop
  goals_timeout_s: 0.5       # s, older possible goals -> stop
  rule: threshold            # only possible goal = the human's WP: threshold (argmax with P > P^T, the paper's text) | argmax
                             # (the authors' pomdp_stop.cpp); docs/safety.md, "The stop rule between P = 0.5 and P^T"
robot_twist:
  rate_hz: 100.0             # Hz, minimum output rate (also publishes on each EE pose / belief)
  translation_switch_m: 0.075      # m, Huber switch (seed)
  rotation_switch_rad: 0.0436332   # rad, pi/72 (seed)
  translation_cost: 15.0           # robot translation cost multiplier (seed)
  rotation_cost: 0.15              # robot rotation cost multiplier (seed)
  cruise_linear_mps: 0.2           # m/s, speed in the linear Huber region
  cruise_angular_radps: 0.6        # rad/s
  max_linear_mps: 0.2              # m/s, JACO2 Cartesian limit (settable 0.04-0.2)
  max_angular_radps: 1.07          # rad/s, JACO2 (settable 0.16-1.07)
  commit_radius_m: 0.075           # m, within this of the best target descend to it alone (0 = paper's pure mixture)
  commit_max_probability: 0.5      # ... unless P(human on that WP) is at least this
  hold_without_target: true        # most likely hypothesis leaves no target -> zero twist (paper: false, creeps on)
  human_aware: false               # goal choice: no target within hand_clearance_m of the hand, open human constraints first. Off: measured
                                   # worse (lockstep, participants 0-12 or 0-13, Table 1 and row6, ssm and hybrid: sessions +0.7 to +4.3 s, human
                                   # idle +0.3 to +2.9 points on average; docs/design.md, section 9)
  hand_clearance_m: 0.35           # m, EE goal pose to tracked hand: S_p(0) 0.237 m + both capsule radii 0.1 m, inside which the safety layer lets the arm no motion (docs/design.md, section 9)
  hand_timeout_s: 0.5              # s, older hand (human/hand_pose) -> the paper's cheapest-goal choice, logged once
  retreat: waiting                 # nothing to do -> home_pose: off (stay) | done (once every robot goal is done) | waiting (whenever it waits)
  home_pose: [0.30, 0.0, 0.35, 0.7071068, -0.7071068, 0.0, 0.0]   # m and unit quaternion (x y z, qx qy qz qw), robot_base: the station's home EE pose; [] = the first EE pose received
  held_switch_s: 1.0               # s, the safety layer holds the arm this long on its way to a goal (protective stop, PFL cap or clamp guard at zero, from /safety/status) -> that goal is set aside while another is possible; 0 = off
  held_avoid_s: 5.0                # s, how long a goal stays set aside
  retreat_level_first: true        # to home_pose from below it: first level at the current height to above it, then up (leaves the person's side before rising towards a head over the WPs)
  ee_pose_timeout_s: 0.2           # s, older EE pose -> zero twist
  belief_timeout_s: 0.5            # s
  goals_timeout_s: 0.5             # s
  stop_timeout_s: 0.5              # s
