"""The connection watch on a real roscore: a subscription with no connection to a publisher the master lists (what
rospy's registration race leaves behind: robot_goal never connected to /human/goal_belief in one test run) is
connected again within a few watch periods."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from hrc_tool.ros import connection_watch

HERE = Path(__file__).resolve().parent


def test_a_lost_subscription_is_connected_again(ros) -> None:
    ros.procs.append(subprocess.Popen(["rostopic", "pub", "-r", "20", "/probe", "std_msgs/Int32", "data: 1"], env=ros.env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT))
    out = ros.tmp / "watch.json"
    done = subprocess.run([sys.executable, str(HERE / "connection_watch_driver.py"), str(out)], env=ros.env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    r = json.loads(out.read_text())
    assert r["first"], "no /probe message before the break"
    assert r["connections_after_break"] == 0, "the injected fault left a connection"
    after = r["after_s"]
    # the drop is real: no message between 0.2 s after the break (what was in flight) and the watch's first check
    assert not [t for t in after if 0.2 < t < 0.9 * connection_watch.PERIOD_S], after
    resumed = [t for t in after if t > 0.6]
    assert resumed, f"/probe never came again after the break ({after})"
    # CHECKS misses PERIOD_S apart, up to one period of phase, then the reconnection
    bound = (connection_watch.CHECKS + 1) * connection_watch.PERIOD_S + 1.0
    assert resumed[0] < bound, (resumed[0], bound)
    assert "/probe, published by" in done.stderr and "asking for the connection again" in done.stderr, done.stderr
