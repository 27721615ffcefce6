# Belief over the human's goal (one entry per WP, scene order), from human_goal_prediction.
# header.stamp: time the hand sample it was computed from was received.
Header header
float64[] probabilities    # sum to 1
int32 most_likely          # argmax of probabilities, -1 if none
uint32 hand_seq            # number of valid hand samples the predictor has used so far
bool new_reach             # true on the sample that re-anchored the start point S
geometry_msgs/Point start_point   # current start point S of the reach (robot_base, m)
