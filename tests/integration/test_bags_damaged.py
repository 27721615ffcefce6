"""A reference bag as a user would bring it (ROS-free, rosbags only): under other topic names, replayed
offline with remaps; cut off mid-recording, its readable part still replays and matches."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hrc_tool.experiment.bag_io import BagError
from hrc_tool.experiment.bag_replay import compare, load, replay
from hrc_tool.tool.core import ToolParams

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "bags" / "table1_tool.bag"
# The tool's input topics under a real station's names (bags/README.md, "A bag of your own").
USER_NAMES = {
    "/human/hand_pose": "/kinect/right_hand",
    "/human/hand_pose_stamped": "/kinect/right_hand_stamped",
    "/workpieces/poses": "/wp/poses",
    "/robot/ee_pose": "/j2n6s300_driver/out/tool_pose",
    "/robot/ee_pose_stamped": "/j2n6s300_driver/out/tool_pose_stamped",
}
SPAN_S = 25.0   # of the session's first seconds: the first two possible-goal changes lie in it

pytestmark = [pytest.mark.skipif(not BAG.exists(), reason="bags/table1_tool.bag is not checked out"),
              pytest.mark.offline]   # no ROS graph: bags written and read in-process


def tool_params(recorded: dict[str, Any] | None) -> ToolParams:
    return ToolParams.from_config({k: v for k, v in (recorded or {}).items() if k != "baseline"})


def copy_renamed(src: Path, dst: Path, names: dict[str, str], until_s: float) -> None:
    """The messages of ``src`` up to ``until_s`` into ``dst`` (rosbags, byte for byte), topics renamed."""
    from rosbags.interfaces import ConnectionExtRosbag1
    from rosbags.rosbag1 import Reader, Writer

    with Reader(src) as r, Writer(dst) as w:
        out = {}
        for c in r.connections:
            assert isinstance(c.ext, ConnectionExtRosbag1)   # callerid: who published (tool or baseline)
            out[c.id] = w.add_connection(names.get(c.topic, c.topic), c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest,
                                         callerid=c.ext.callerid, latching=c.ext.latching)
        stop_ns = r.start_time + int(until_s * 1e9)
        for conn, t_ns, raw in r.messages():
            if t_ns <= stop_ns:
                w.write(out[conn.id], t_ns, raw)


def test_a_bag_with_other_topic_names_replays_with_remaps_as_the_original(tmp_path: Path) -> None:
    theirs = tmp_path / "station.bag"
    copy_renamed(BAG, theirs, USER_NAMES, SPAN_S)
    with pytest.raises(BagError, match=r"are not in the bag \(remap them") as err:
        load(str(theirs))
    assert "/workpieces/poses" in str(err.value) and "/kinect/right_hand" in str(err.value)   # what is missing, what is there

    # The command of the README: --remap TOOL_TOPIC:=BAG_TOPIC.
    cli = subprocess.run([sys.executable, str(REPO / "scripts/replay_bag"), str(theirs),
                          *[f"--remap={tool}:={bag}" for tool, bag in USER_NAMES.items()]],
                         capture_output=True, text=True, timeout=240)
    assert cli.returncode == 0 and "verdict: MATCH" in cli.stdout, cli.stdout + cli.stderr

    rec = load(str(theirs), remap=USER_NAMES)
    assert not rec.problems, rec.problems
    params = tool_params(rec.params)
    new = replay(rec, params)
    diff = compare(rec, new)
    assert diff.beliefs_compared > 400 and diff.goal_changes[0] >= 2, diff.report()

    same_names = tmp_path / "ours.bag"
    copy_renamed(BAG, same_names, {}, SPAN_S)
    ours = load(str(same_names))
    assert len(ours.inputs) == len(rec.inputs)
    base = replay(ours, params)
    assert sorted(base.beliefs) == sorted(new.beliefs)
    assert all(np.array_equal(base.beliefs[k][1], new.beliefs[k][1]) for k in base.beliefs)
    assert base.goals == new.goals and base.stops == new.stops


def test_a_cut_reference_bag_replays_its_readable_part(tmp_path: Path) -> None:
    """A recorder killed mid-session (no index, the last chunk half-written): read sequentially, what is there
    replays and matches; the report says what was lost."""
    raw = BAG.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(raw[: len(raw) * 2 // 5])
    rec = load(str(cut))
    assert any("read sequentially" in p for p in rec.problems) and any("cut off" in p for p in rec.problems), rec.problems
    from rosbags.rosbag1 import Reader

    with Reader(BAG) as r:
        full_end = r.end_time / 1e9
    assert 20.0 < rec.end_s < 0.6 * full_end, (rec.end_s, full_end)
    diff = compare(rec, replay(rec, tool_params(rec.params)))
    assert diff.ok, diff.report()
    assert diff.beliefs_compared > 500 and diff.goal_changes[0] >= 2, diff.report()
