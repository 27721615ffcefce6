"""session_monitor on a real roscore (wall time): it listens to the participant before the operator's go, so the
first reach, sent right after it, is not lost while a subscriber made at the go would still be connecting."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

SCENE = Path(__file__).resolve().parents[2] / "catkin_ws/src/hrc_tool/config/scenes/table1.yaml"


def test_the_first_reach_right_after_the_go_counts(ros) -> None:
    summary = ros.tmp / "summary.json"
    log = open(ros.tmp / "monitor.log", "w")
    ros.procs.append(subprocess.Popen(
        ["rosrun", "hrc_tool", "session_monitor", f"_scene:={SCENE}", "_wait_for_ready:=true", "_timeout_s:=8",
         f"_summary_file:={summary}"], env=ros.env, stdout=log, stderr=subprocess.STDOUT))
    r = ros.drive("monitor_go", timeout_s=60.0)
    assert r["subscribed_before_go"], "session_monitor did not subscribe to human/task_events before tool/ready"
    deadline = time.monotonic() + 40.0     # timeout_s counts from the monitor's start (wall time here)
    while not summary.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    s = json.loads(summary.read_text())
    assert not s["complete"]
    idle = [iv for iv in s["intervals"] if iv["agent"] == "human" and iv["kind"] == "not_started"]
    # not started = [go, first reach]: 50 ms in the driver (+ its publish and the monitor's clock read)
    assert len(idle) == 1 and 0.0 <= idle[0]["end_s"] - idle[0]["start_s"] < 0.3, idle
    tasks = [iv for iv in s["intervals"] if iv["agent"] == "human" and iv["kind"] == "task"]
    assert [iv["wp"] for iv in tasks] == [0] and abs(tasks[0]["start_s"] - idle[0]["end_s"] - 0.45) < 0.2, tasks
