"""HRC tool: ROS-free cores (prediction, Algorithm I, stop, policy) and thin ROS nodes."""
