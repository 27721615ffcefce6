# Companion of every twist robot_twist publishes: why the twist is what it is.
# header.stamp equals the header.stamp of the TwistStamped published with it.
Header header
uint32 belief_hand_seq     # hand_seq of the belief used (0 if none)
int32 target_wp            # WP of the best target under the most likely hypothesis, -1 if none
bool zero                  # true when the twist was forced to zero
string reason              # why it is zero (stopped, stale input, invalid input, no goal)
