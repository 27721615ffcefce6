# Parameters of the Algorithm 2 baseline node (hrc_tool.baseline.fixed_order; station.launch algorithm:=2).
# SI units. The twist values are the tool's robot_twist values (config/tool.yaml) so that both algorithms
# move the arm with the same gains and limits (tests/unit/test_baseline.py checks they agree).
baseline:
  rate_hz: 100.0                   # Hz, minimum output rate (also publishes on each EE pose)
  order: []                        # fixed WP sequence, scene indices; [] = by sequence
  sequence: planned                # planned: human-constraint WPs first, then scene order | scene: scene order
                                   # (the paper's Algorithm 2: config/baseline_paper.yaml)
  free_wp_rule: after_human        # after_human: a free WP waits for the announced completion of its human task
                                   # (no simultaneous work without tracking) | immediate: at once (only the
                                   # participant gives way, and only to a robot already on the WP)
  ee_pose_timeout_s: 0.2           # s, older EE pose -> zero twist
  translation_switch_m: 0.075      # m, Huber switch (seed)
  rotation_switch_rad: 0.0436332   # rad, pi/72 (seed)
  translation_cost: 15.0           # cost multipliers (seed): the cheapest goal pose of the WP is the target
  rotation_cost: 0.15
  cruise_linear_mps: 0.2           # m/s, speed in the linear Huber region
  cruise_angular_radps: 0.6        # rad/s
  max_linear_mps: 0.2              # m/s, JACO2 Cartesian limit (settable 0.04-0.2)
  max_angular_radps: 1.07          # rad/s, JACO2 (settable 0.16-1.07)
