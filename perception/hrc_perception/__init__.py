"""ROS-free AprilTag perception: tag textures, pybullet test renders, detector core."""
