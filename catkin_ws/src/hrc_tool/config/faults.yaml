# Fault campaign (scripts/fault_campaign): the injector node (hrc_tool/ros/fault_injector.py), the kill-plan
# watcher node (hrc_tool/ros/crash_watcher.py) and the verdict (hrc_tool/experiment/faults.py). The consumers'
# input timeouts the injector measures staleness against are not repeated here: they are read from
# safety.yaml (safety: hand/joints/twist_timeout_s) and tool.yaml (robot_twist: ee_pose/belief/goals/stop_timeout_s).
faults:
  respawn_wait_s: 60.0           # s wall, a killed node's first message after the kill is waited for this long (then: not respawned)
  respawn_min_s: 0.1             # s wall, a message sooner than this after the kill is still the killed process's
  master_restart_delay_s: 1.0    # s wall, between SIGKILL of the master and the new one on the same port
  clock_back_s: 5.0              # s, how far the one /clock message of "/clock back" is behind the current time
  clock_back_wait_s: 30.0        # s wall, longest wait for sim time to pass that fault's end after the jump
  twist_status_after_s: 1.0      # s sim, robot_twist's status is counted from this long after the fault's end
  log_tail_s: 0.5                # s wall, rosout lines are kept this long past one throttle period after the fault
  write_period_s: 1.0            # s wall, the injector and the watcher rewrite their JSON this often
  poll_s: 0.005                  # s wall, the injector's poll of sim time while it waits for a window
  malformed_rate_hz: 30.0        # Hz sim, bursts of malformed messages (one on every input per burst)
  freeze_rate_hz: 30.0           # Hz sim, the frozen hand pose and skeleton re-published at this rate
  speed_min_dt_s: 0.05           # s sim, EE speed by finite differences over at least this step (100 Hz poses carry rounding)
  stopping_grace_s: 0.5          # s sim, stopping time allowed at the start of a stale period (0.2 m/s at 0.64 m/s^2 = 0.31 s)
  still_mps: 0.001               # m/s, the robot counts as still at or below this (ISO/TS 15066 "still")
  crash_loop_restarts: 3         # restarts of one node beyond the kills the fault made = a crash loop
  watcher_period_s: 0.02         # s wall, the watcher's check of its kill plan
  goal_sample_s: 0.1             # s sim, the watcher samples /robot/possible_goals (timers) this often
  respawn_assumed_s: 3.0         # s sim, a kill whose node never came back is analysed as if back after this
  timer_restart_drop_s: 1.5      # s, a robot-constraint timer lower than before the kill by more than this was restarted
