"""Thinning a recorded bag's /safety/status to what the tool reads of it (scripts/make_reference_bags)."""

from __future__ import annotations

from pathlib import Path

import rosbag

from hrc_tool.safety.ssm import holds_arm


def thin_safety_status(bag: Path, topic: str = "/safety/status", keep_s: float = 0.2) -> int:
    """Keep of ``topic`` every change of the held verdict (enabled and ``holds_arm``) and one message per ``keep_s``
    of header time otherwise, so that an offline replay sees the same verdicts at the same times and never a stale
    one (robot_twist's verdict timeout is 0.5 s); every other topic is copied. Rewrites the bag (lz4) and returns the
    number of messages dropped."""
    tmp = bag.with_name(bag.stem + ".thinned.bag")
    dropped, last_held, last_t = 0, None, -1e9
    with rosbag.Bag(str(bag)) as src, rosbag.Bag(str(tmp), "w", compression=rosbag.Compression.LZ4) as dst:
        for name, msg, t in src.read_messages():
            if name == topic:
                held = bool(msg.enabled) and holds_arm(float(msg.scale), msg.reason)
                stamp = msg.header.stamp.to_sec()
                if held == last_held and stamp - last_t < keep_s:
                    dropped += 1
                    continue
                last_held, last_t = held, stamp
            dst.write(name, msg, t)
    tmp.replace(bag)
    return dropped
