# The paper's Algorithm 2 (seed paper, Pulikottil et al., Section 5): "a control algorithm without human motion
# tracking executing a fixed sequence of tasks that considers task precedence constraint (hence, takes into
# account the human goal completion)". Where the paper is silent, the authors' own code (repository
# terrinbabu/ROS) decides; where both are silent, the project's choice, marked "(ours)".
# Load with station.launch algorithm:=2 baseline_config:=$(find hrc_tool)/config/baseline_paper.yaml; the study's
# "alg2_paper" arm. Same keys as config/baseline.yaml (the default: the planned-order variant).
baseline:
  rate_hz: 100.0                   # Hz; (ours, as the tool's cycle)
  order: []                        # [] = by sequence
  sequence: scene                  # "a fixed sequence of tasks": the paper names no order other than its WP numbers
                                   # (Table 1, WP No 1-4); the authors' fixed-sequence mover move_like_pomdp.cpp
                                   # visits its objects 1, 2, 3 in their numbering. Scene order = the WP numbers.
  free_wp_rule: immediate          # "considers task precedence constraint": only a robot constraint makes the robot
                                   # wait (for the human's announced completion, "takes into account the human goal
                                   # completion"); on a human-constraint WP it goes first; a free WP has no
                                   # constraint, so it goes at once. "The robot and the human were not allowed to
                                   # perform their tasks simultaneously on the same workpiece" (Sec. 5.1) is kept
                                   # by the participant, who gives way to a robot already on the WP.
  ee_pose_timeout_s: 0.2           # s; (ours) older EE pose -> zero twist
  # Motion: a straight descent to the one goal pose of the next WP, i.e. always the "planned move" the authors'
  # robot switched to within 0.03 m of its target (FACTS; the paper profile's commit_radius_m 0.03): the
  # baseline has a single target, so there is nothing to blend. Gains, speeds and limits as the paper profile's
  # robot_twist (config/tool_paper.yaml), so that both algorithms of the paper pair move the arm alike.
  translation_switch_m: 0.075      # m; authors' itia_hindsight_assistance_policy Huber translation switch
  rotation_switch_rad: 0.0436332   # rad; same file: pi/72
  translation_cost: 15.0           # same file: robot translation cost multiplier (the cheapest goal pose of the WP)
  rotation_cost: 0.15              # same file: robot rotation cost multiplier
  cruise_linear_mps: 0.2           # m/s; paper silent: the JACO2 limit (ours)
  cruise_angular_radps: 0.6        # rad/s; (ours)
  max_linear_mps: 0.2              # m/s; JACO2 Cartesian limit (Kinova spec, settable 0.04-0.2)
  max_angular_radps: 1.07          # rad/s; JACO2 (settable 0.16-1.07)
