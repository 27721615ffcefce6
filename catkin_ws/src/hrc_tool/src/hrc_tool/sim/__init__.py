"""ROS-free simulation pieces of the station (arm kinematics and model generation)."""
