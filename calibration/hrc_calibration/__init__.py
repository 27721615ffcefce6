"""Calibration of the world camera and the skeleton tracker against robot_base."""
