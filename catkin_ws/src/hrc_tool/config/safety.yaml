# Safety layer (hrc_tool/safety/ssm.py and pfl.py, node `safety`): the ISO/TS 15066 collaborative modes between
# the controller's robot/twist and robot_sim, and the photo guard. station.launch loads this file (arg
# safety_config) unless ssm:=false. Speed and separation monitoring (SSM): every term of the protective distance
#   S_p(v) = v_h (T_r + v/a) + v T_r + v^2/(2a) + C + Z_d + Z_r,  T_r = sample age + sensing_latency_s + reaction_time_s
# is a parameter here; the separation is measured capsule to capsule (arm links, body capsules). Power and force
# limiting (PFL): per body region v_rel,max = min(F_max, p_max A) / sqrt(mu k), mu = (1/m_H + 1/m_R)^-1, with
# ISO/TS 15066 Tables A.2/A.3 (hrc_tool/safety/pfl.py) and the JACO2's effective mass m_R (docs/safety.md).
safety:
  # Default hybrid, measured (docs/safety.md, docs/fluency.md; lockstep, 15 participants per scene): Table 1 73.5 s / human
  # idle 8.0 % against ssm's 104.8 s / 34.6 % and 72.7 s / 6.8 % without a safety layer (row6 94.1 s / 4.5 %, ssm 123.0 s /
  # 26.2 %), 0 PFL exceedances; pfl gains 0.3-1.1 s more but leaves the trunk, which the clamping guard does not cover, to PFL.
  safety_mode: hybrid            # ssm | pfl | hybrid | off (off = the paper's station: twist unchanged, no photo guard)
  human_speed_mps: 1.6           # v_h, m/s: ISO 13855 approach speed (2.0 = arm alone)
  reaction_time_s: 0.05          # s, monitor + transport + one 10 ms control cycle until the arm acts
  sensing_latency_s: 0.067       # s, tracker latency before a skeleton's stamp (Kinect v2: 50-100 ms)
  decel_mps2: 0.64               # a, m/s^2, the arm's Cartesian deceleration (JACO2 controller limit)
  intrusion_m: 0.0               # C, m, body beyond the tracked forearm capsule (fingers: in forearm_radius_m)
  sensing_uncertainty_m: 0.04    # Z_d, m, tracker joint error (~1-2 cm Gaussian plus outliers)
  robot_uncertainty_m: 0.01      # Z_r, m, arm position error
  link_radius_m: 0.05            # m, arm links as capsules around the DH frame origins' chain
  forearm_radius_m: 0.05         # m, forearm and hand capsule (elbow to hand joint)
  lever_m: 0.15                  # m, the robot speed v_r = |v| + |w| * lever_m
  stop_speed_mps: 0.001          # m/s, an allowed speed below this is zero
  hand_timeout_s: 0.2            # s, no usable forearm for longer -> zero twist, every photo blocked
  joints_timeout_s: 0.2          # s, joint_states older -> zero twist
  twist_timeout_s: 0.2           # s, no robot/twist for longer -> zero twist (robot_sim's own watchdog: 0.1 s)
  photo_clearance_m: 0.1         # m, a hand this close (horizontally) to a WP's footprint blocks its photo ...
  photo_clearance_height_m: 0.3  # m, ... unless it is higher than this above the WP's centre
  wp_half_extent_m: [0.15, 0.035]   # m, WP footprint half-size along / across its yaw
  pfl_zone_m: 0.3                # m, a PFL body region this close to the arm (capsule to capsule) gets its speed cap
  payload_kg: 0.0                # m_L, kg, carried beyond link 6 (the hand is in its mass; the robot's task is a photo)
  contact_area_cm2: 1.0          # A, cm^2, arm-to-body contact area of the pressure limit (Table A.3's probe: ~1.4 x 1.4 cm)
  hand_radius_m: 0.06            # m, hand sphere around the hand joint (PFL regions)
  upper_arm_radius_m: 0.06       # m, shoulder-elbow capsule (the forearm's is forearm_radius_m)
  head_radius_m: 0.12            # m, head sphere around the head joint
  neck_radius_m: 0.06            # m, neck-head capsule
  trunk_radius_m: 0.15           # m, neck-torso and torso-hips capsules
  clamp_gap_m: 0.12              # m, pfl/hybrid: link-to-surface gap over a hand/forearm below which closing it is refused
  clamp_margin_m: 0.05           # m, horizontal margin beyond the link and body radii for "under the link"
  table_top_z_m: 0.0             # m, table top in robot_base (the scenes' table.top_z_m)
  wp_half_height_m: 0.02         # m, WP half-height: its top is its centre z plus this (the scenes' WPs are 0.04 m tall)
  ssm_speed: directed            # pfl/hybrid SSM robot speed v_r: directed (each link's closest point towards the region, ISO/TS 15066's directed speed) | total (|v| + |w| lever_m of the twist)
  retreat_min_mps: 0.005         # m/s, directed: inside S_0 a link receding from the region at least this fast may move (a still link may stay)
  status_rate_hz: 20.0           # Hz (sim time), safety/status and a zero twist when no command arrives
