# Parameters of skeleton_playback (human.launch loads this file as the node's private parameters).
# SI units: metres, seconds, Hz. Frames: robot_base (REP 103); the tracker frame is the child frame
# of ~tracker_extrinsics (optical convention: z forward, x right, y down).
rate_hz: 30.0                  # Hz, tracker frame rate (participant mode; playback keeps the recorded times)
robot_xyz: [0.0, 0.0, 0.0]     # m, robot_base point the "closest hand" is measured from (the robot base)
min_tracking_state: 1          # 1 = accept inferred joints, 2 = tracked only (0 not tracked never counts)
marker_every_n: 3              # publish human/skeleton_markers every n-th frame (0 = never); 3 -> 10 Hz
publish_sim_skeleton: true     # publish sim/human/skeleton (robot_base, noise-free in participant mode)
publish_min_task_time: true    # publish the latched human/min_task_time (T_min per WP, from the scene)
start_delay_s: 1.0             # s (sim time), wait before the first frame so that subscribers are connected
ee_timeout_s: 0.5              # s, an older robot/ee_pose counts as unknown (robot on no WP)

# Simulated participants (mode participant). Each seed draws one participant from this population;
# keys are the fields of hrc_tool.human.participant_params.ParticipantPopulation / ParticipantParams / hrc_tool.human.motion.TrackerNoise.
population:
  speed_factor_range: [0.8, 1.25]     # reach speed multiplier, uniform (1 = reach durations below)
  left_handed_probability: 0.1        # working hand = left with this probability
  task_time_log_sd: 0.12              # per-WP task-time multiplier exp(N(0, sd)) on the scene's task times
  sequential_order_probability: 0.6   # prefers scene order or its reverse, else a random WP order
  order_noise: 0.1                    # probability of picking a random free WP instead of the preferred one
  height_scale_sd: 0.04               # body size spread (1.75 m adult = 1)
  latency_range_s: [0.05, 0.07]       # s, tracker latency, uniform (Kinect v2 ~60 ms)
  noise:                              # Kinect-like skeleton noise, per joint and frame
    sigma_m: 0.015                    # m, Gaussian jitter
    outlier_probability: 0.01         # probability of an outlier ...
    outlier_sigma_m: 0.15             # m, ... of this extra spread
    dropout_probability: 0.01         # probability a joint is not tracked (NaN, state 0)
  base:                               # what every participant shares
    reach_duration_s: [0.5, 1.5]      # s, clip of the reach duration
    reach_base_s: 0.45                # s, duration = (base + per_m * distance) / speed_factor ...
    reach_s_per_m: 0.9                # s/m
    reach_jitter: 0.1                 # ... times exp(N(0, jitter))
    frame_dropout_probability: 0.01   # probability the whole body is lost for one frame
    hover_m: 0.085                    # m, working hand above the WP centre
    work_jitter_m: 0.02               # m, horizontal spread of the work point
    start_delay_s: 1.0                # s, at rest before the first reach
    robot_near_radius_m: 0.10         # m, robot EE within this (horizontally) of a WP centre ...
    robot_near_height_m: 0.45         # m, ... and this high above it = robot is on the WP (human waits)
