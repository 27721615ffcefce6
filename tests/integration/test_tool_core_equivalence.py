"""The same recorded input stream through the paper's four live nodes (on a roscore, sim time), through the
single-process tool node, and through ToolCore in lockstep gives the same possible-goal timeline and twists.

Both paths run the default profile with tracker-stamped hand timing, so the beliefs are computed from
identical inputs; what may differ is only *when* each node's 100 Hz cycle sees them (timer phases,
transport): an event may move by one 10 ms cycle (+2 ms: the driver's 1 ms clock ticks and the hop).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from tool_stream import changes, lockstep_timeline, make_stream, save, tool_config

HERE = Path(__file__).resolve().parent
EVENT_SLACK_S = 0.012
# (scene, layout seed, participant seed, single_process): the paper's four nodes on two streams (both scenes) and
# the single-process node on the shortest (table1 seed 0: ~37 s against row6's ~47 s). HRC_TEST_LONG=1 adds a third
# four-node stream (table1, layout and participant 2: the same paths, ~36 s of the suite), reported as skipped otherwise.
LONG = pytest.mark.skipif(not os.environ.get("HRC_TEST_LONG"), reason="a further stream of the same check: set HRC_TEST_LONG=1 to run it")
STREAMS = [("table1", -1, 0, False), pytest.param("table1", 2, 2, False, marks=LONG), ("row6", 3, 3, False),
           ("table1", -1, 0, True)]


@pytest.mark.solo  # the driver publishes /clock at half real time: a starved node's cycle lands late
# (2026-12-17, alone on the machine: at 0.75x real time every event within 10-11 ms, but with one core kept busy
# by another process, one event 185 ms late; at 1x the possible-goal sequence differed. Half real time it stays.)
@pytest.mark.timeout(240)
@pytest.mark.parametrize(("scene", "layout", "seed", "single"), STREAMS)
def test_live_tool_nodes_and_lockstep_toolcore_agree(ros, scene: str, layout: int, seed: int, single: bool) -> None:
    stream = make_stream(scene, layout, seed)
    lock = lockstep_timeline(stream)
    lock_changes = changes(lock["goals"])
    assert len(lock_changes) >= 4, "the stream must exercise Algorithm I (constraints freed, goals done)"
    assert any(row[2] != lock_changes[0][2] for row in lock_changes), "no robot constraint was freed"
    path = save(stream, ros.tmp / "stream.json")
    config = ros.tmp / "tool.yaml"
    config.write_text(yaml.safe_dump(tool_config()))
    subprocess.run(["rosparam", "set", "/use_sim_time", "true"], env=ros.env, check=True)
    ros.launch("hrc_tool", "tool.launch", f"config:={config}", f"single_process:={str(single).lower()}")
    out = ros.tmp / "live.json"
    subprocess.run([sys.executable, str(HERE / "core_stream_driver.py"), str(path), str(out), "0.5"], env=ros.env,
                   check=True, timeout=200)
    live = yaml.safe_load(out.read_text())
    live_changes = changes([g for g in live["goals"] if g[0] > 0.05])
    # Same sequence of states (possible goals, constraints, done) ...
    assert [c[1:] for c in live_changes] == [c[1:] for c in lock_changes[-len(live_changes):]], (live_changes, lock_changes)
    # ... at the same times, within one cycle.
    pairs = list(zip(live_changes[1:], lock_changes[-len(live_changes) + 1:], strict=True))
    print(f"largest event shift {max(abs(a[0] - b[0]) for a, b in pairs) * 1e3:.1f} ms of {len(pairs)} events", flush=True)
    for (t_live, *_), (t_lock, *_) in pairs:
        # Stamps are whole milliseconds of sim time: 1.322 - 1.31 is 0.012 plus a rounding bit, so compare in ms.
        assert round(abs(t_live - t_lock) * 1e3) <= round(EVENT_SLACK_S * 1e3), (t_live, t_lock)
    # Twists: each live twist equals a lockstep twist of the same or a neighbouring cycle (1e-9 m/s, rad/s).
    lock_t = np.array([t for t, _ in lock["twist"]])
    lock_w = np.array([w for _, w in lock["twist"]])
    live_tw = [(t, np.array(w)) for t, w in live["twist"] if 0.05 < t < lock_t[-1]]
    assert len(live_tw) > 100
    matched = 0
    for t, w in live_tw:
        k = int(np.searchsorted(lock_t, t))
        near = lock_w[max(0, k - 2): k + 2]
        if np.min(np.abs(near - w).max(axis=1)) < 1e-9:
            matched += 1
    assert matched / len(live_tw) >= 0.99, f"{matched} of {len(live_tw)} live twists match a lockstep twist"
    assert any(np.any(w) for _, w in live_tw), "the robot never moved: the comparison would be vacuous"
