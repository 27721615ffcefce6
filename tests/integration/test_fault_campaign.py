"""The fault campaign's compact live subset: scripts/fault_campaign on this test's roscore, one station
session cut short (oracle WPs, no camera, 20 s of sim time at 1.5x) with a burst of malformed messages on
every tool and safety input: each node must refuse every malformed message with a throttled line, keep the task
definition it had (a short latched array must not replace it) and go on deciding on the real inputs. Whether whole
sessions complete under each fault is the README's table (scripts/fault_campaign, minutes per fault)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
STATION = ["camera:=false", "workpieces_source:=oracle"]


def test_malformed_burst_is_refused_logged_bounded_and_the_tool_goes_on(ros):
    out = ros.tmp / "campaign.json"
    cmd = [sys.executable, str(REPO / "scripts/fault_campaign"), "--existing-master", "--faults", "malformed burst",
           "--start", "2", "--duration", "3", "--timeout", "20", "--real-time-factor", "1.5", "--json", str(out),
           "--keep", str(ros.tmp / "campaign"), "--", *STATION]
    done = subprocess.run(cmd, env=ros.env, capture_output=True, text=True, timeout=120)
    assert out.exists(), done.stdout + done.stderr
    (row,) = json.loads(out.read_text())
    v, inj = row["verdict"], row["inject"]
    why = f"{done.stdout}\n{json.dumps(v)}\nafter: {inj['after']}\nrespawns: {row['respawns']}"
    # held = [first burst, the window's end at ready + 5 s]: the injector starts on its 5 ms wall-time poll, which a
    # loaded machine delays by a few hundredths of a second of sim time: 2.8 s of the 3 s asked
    assert inj["t_ready"] is not None and len(inj["held"]) == 1 and inj["held"][0][1] - inj["held"][0][0] >= 2.8, why
    # 3 s x 30 Hz x 14 topics, at least half of it: the injector shares a core with the station and a loaded machine
    # delays its bursts; what is asserted is the tool's reaction to a burst of hundreds, not the injector's rate
    assert inj["published"] >= 3 * 30 * 14 * 0.5, why
    assert row["respawns"] == {} and v["violations"] == 0, why   # no node died, no precedence broken
    # each node refused them with a logged line, each class at most once per throttle period (+ 1 summary)
    assert v["log_lines"] >= 10 and v["log_max_per_class"] <= v["log_bound"], why
    assert v["max_speed_stale"] is None or v["max_speed_stale"] <= 0.001, why
    # after the burst robot_twist still decides on the real inputs: its status keeps coming and is never
    # "invalid input" (a malformed latched input kept would make every later belief "invalid input")
    assert sum(inj["after"].values()) > 100, why
    assert not [k for k in inj["after"] if "invalid" in k], why
    assert not any(p[2] == "/robot/possible_goals" for p in inj["stale"]), why   # robot_goal kept publishing
    assert not v["completed"] and row["summary"]["total_s"] >= 15.0, why   # cut short by the timeout (20 s from start, total from ready)
