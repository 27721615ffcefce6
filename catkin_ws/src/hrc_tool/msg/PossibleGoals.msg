# Output of Algorithm I (robot_goal), published every cycle.
Header header
int32[] wp_indices         # WPs whose robot goal may be performed now (scene order)
int32[] constraints        # current TPC per WP: 1 robot, 2 human, 3 free
float64[] timers_s         # Algorithm I timer per WP (s), 0 where no timer runs
bool[] done                # robot goal performed, per WP
bool all_done
uint32 violations          # goal_done reports so far for a WP whose TPC was still a robot constraint (errors)
int32[] stalled            # robot-constraint WPs the human worked on and left before T_min: Algorithm I waits for them
