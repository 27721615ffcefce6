"""A command-line tool's own process as a ROS node: scripts (calibrate_station, calibrate_tracker,
bench_tool) import rospy only through the node layer, so that the layering rule (no rospy outside
hrc_tool.ros) holds for scripts too (tests/unit/test_layering.py)."""

from __future__ import annotations

import rospy


def init_process_node(name: str, anonymous: bool = False) -> None:
    """``rospy.init_node`` for a tool that keeps its own signal handling (Ctrl-C ends the tool, which then
    stops what it started); ``anonymous`` appends a unique suffix (several copies on one master)."""
    rospy.init_node(name, anonymous=anonymous, disable_signals=True)


def shutdown_process_node(reason: str) -> None:
    """End the node (its subscriptions and publications) with ``reason`` in the log; the process goes on."""
    rospy.signal_shutdown(reason)
