# One PoseArray per workpiece, in scene order: the possible robot EE goal poses on that WP.
geometry_msgs/PoseArray[] arrays
