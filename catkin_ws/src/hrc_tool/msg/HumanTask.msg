# A human task event from the (simulated) participant: for Algorithm 2 and the session metrics.
Header header
int32 wp                 # WP index (scene order)
string event             # reach_started | reach_abandoned (gave way to the robot) | task_started | task_completed | wait_started | finished
