"""The robot: JACO2 kinematics and the photo goal-pose generator."""
