#!/usr/bin/env python3
"""A node started as the project's nodes are (hrc_tool.ros.node_utils.init_node, with the connection watch),
subscribed to /probe (std_msgs/Int32, published by another process). Once messages flow, it puts its own
subscription into the state rospy's registration race leaves behind: the master lists the publisher, the node
has no connection to it (the fault injected through rospy internals: its transports closed, which rospy does not
redial; in the race the connection was never made). Then it records whether and when messages come again.

Usage: connection_watch_driver.py OUT.json
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import rospy
from std_msgs.msg import Int32

from hrc_tool.ros.node_utils import init_node


def main() -> None:
    init_node("watch_probe")
    lock = threading.Lock()
    got: list[float] = []

    def on_probe(_msg: Int32) -> None:
        with lock:
            got.append(time.monotonic())

    sub = rospy.Subscriber("/probe", Int32, on_probe, queue_size=10)
    deadline = time.monotonic() + 30.0
    while not got and time.monotonic() < deadline:
        time.sleep(0.05)
    first = bool(got)
    for conn in list(sub.impl.connections):
        conn.close()
    t_break = time.monotonic()
    time.sleep(0.5)
    connections_after_break = sub.get_num_connections()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        with lock:
            if got[-1] > t_break + 0.6:
                break
        time.sleep(0.05)
    with lock:
        after = [t - t_break for t in got if t > t_break]
    Path(sys.argv[1]).write_text(json.dumps({"first": first, "connections_after_break": connections_after_break,
                                             "after_s": after}))


if __name__ == "__main__":
    main()
