"""The tool's ROS-free cores: goal prediction, Algorithm I, robot stop, twist policy."""
