# What perception knows of one WP (one entry per WP, scene order, in PerceptionStatus).
string name
int32 tag_id
bool seen                   # has a pose: detected at least once since start, or restored
bool stale                  # seen, but not for longer than the node's stale_after_s
float64 age_s               # s since last seen; -1 when never seen
uint32 n_samples            # detections in the smoothing window
string method               # "planar", "6dof", "restored", or "" (never seen)
bool restored               # pose restored from before a node restart, not measured since
string stale_cause          # why a stale WP is not seen (perception/README.md), "" when not stale
geometry_msgs/Point position   # smoothed WP centre, robot_base, m; NaN when never seen
