# A human task event from the (simulated) participant: for Algorithm 2 and the session metrics.
Header header
int32 wp                 # WP index (scene order)
string event             # reach_started | task_started | task_completed | wait_started | finished
