"""A WP moved in a running station (sim + camera + perception, tool off): robot_sim's sim/move_workpiece,
perception re-publishing the WP and goal poses together within 3 camera frames of rest, nothing in between."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STATION = ("tool:=false", "human:=none", "monitor:=false", "output:=screen", "camera_rate:=5",
           "real_time_factor:=0", "wait_for_perception:=true")


def test_explore(ros) -> None:
    ros.launch("hrc_tool", "station.launch", *STATION)
    r = ros.drive("move_wp", 120.0, script="wp_move_driver.py")
    (ros.tmp / "r.json").write_text(json.dumps(r))
    print(ros.tmp)
    Path("/tmp/wpmove_r.json").write_text(json.dumps(r))
    assert np.asarray(r["images"]).size
