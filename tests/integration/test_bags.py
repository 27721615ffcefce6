"""The reference bags of bags/ as regression tests: the tool's core replayed offline on each recorded
session reproduces the recorded outputs (beliefs exactly, possible goals / stop / twists within one or
two 10 ms ticks); a changed parameter is caught; a short live replay through the four nodes
(replay.launch: rosbag play + rosbag record) reproduces them too; rosbag accepts every bag."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hrc_tool.baseline.fixed_order import BaselineParams
from hrc_tool.experiment.bag_replay import compare, load, replay
from hrc_tool.tool.core import ToolParams

REPO = Path(__file__).resolve().parents[2]
BAGS = REPO / "bags"
MANIFEST = yaml.safe_load((BAGS / "manifest.yaml").read_text()) if (BAGS / "manifest.yaml").exists() else {}
CONFIG = REPO / "catkin_ws/src/hrc_tool/config"


def params_of(rec, changes: dict | None = None):
    config = {k: v for k, v in (rec.params or {}).items()}
    for key, value in (changes or {}).items():
        *blocks, leaf = key.split(".")
        node = config
        for b in blocks:
            node = node.setdefault(b, {})
        node[leaf] = value
    if rec.controller == "baseline":
        block = config.get("baseline") or yaml.safe_load((CONFIG / "baseline.yaml").read_text())["baseline"]
        return BaselineParams.from_config(block)
    return ToolParams.from_config({k: v for k, v in config.items() if k != "baseline"})


@pytest.mark.offline
def test_every_reference_bag_is_in_the_manifest_and_small() -> None:
    bags = sorted(p.stem for p in BAGS.glob("*.bag"))
    assert len(bags) >= 6, bags
    assert bags == sorted(MANIFEST), (bags, sorted(MANIFEST))
    for name in bags:
        assert (BAGS / f"{name}.bag").stat().st_size <= 5_000_000, name
        info = subprocess.run(["rosbag", "info", "--yaml", str(BAGS / f"{name}.bag")], capture_output=True, text=True)
        assert info.returncode == 0, info.stderr
        doc = yaml.safe_load(info.stdout)
        assert doc["version"] == 2.0 and doc["compression"] == "lz4" and doc["indexed"], doc


@pytest.mark.offline
@pytest.mark.parametrize("name", sorted(MANIFEST))
def test_offline_replay_reproduces_the_recorded_outputs(name: str) -> None:
    rec = load(str(BAGS / f"{name}.bag"))
    assert rec.params, "the bag holds the tool's parameters (session/params)"
    params = params_of(rec)
    new = replay(rec, params)
    diff = compare(rec, new)
    assert diff.ok, diff.report()
    if rec.controller == "tool":
        assert diff.beliefs_compared > 500 and diff.belief_max_err < 1e-9, diff.report()
        assert diff.goal_changes[0] >= 4, diff.report()   # the session exercised Algorithm I
    assert diff.twists_compared > 1000


@pytest.mark.offline
@pytest.mark.parametrize(("name", "change"), [
    ("table1_tool", {"probability_threshold": 0.6}),
    # A session whose dwells never dip below P^T cannot tell the timer modes apart (table1_tool recorded with the
    # safety layer on: none does); the bad-input session has dips, where cumulative frees a WP earlier.
    ("table1_bad_inputs", {"robot_goal.timer_mode": "cumulative"}),
    ("row6_tool", {"human_goal_prediction.beta": 20.0}),
    ("table1_baseline", {"baseline.max_linear_mps": 0.1}),
])
def test_a_changed_parameter_makes_the_comparison_fail(name: str, change: dict) -> None:
    rec = load(str(BAGS / f"{name}.bag"))
    diff = compare(rec, replay(rec, params_of(rec, change)))
    assert not diff.ok, f"{change} went unnoticed:\n{diff.report()}"
    assert diff.first_divergence_s is not None


@pytest.mark.timeout(300)
@pytest.mark.solo   # rosbag play's clock does not wait: beside a station session the nodes' cycles landed 59 ms late
def test_a_short_live_replay_through_the_four_nodes_reproduces_the_recorded_outputs() -> None:
    # At half speed (the tool runs on the bag's clock): on a loaded machine a full-speed replay fell behind and
    # Algorithm I held its timers (possible goals 0.5 s late); the bag's sim time is what the tool sees either way.
    # 20 s of the bag (was 30: 20 s less of the suite's solo chain): ~540 beliefs, ~3900 twists, the stop, and the
    # first two possible-goal changes (Algorithm I freeing WPs).
    done = subprocess.run([sys.executable, str(REPO / "scripts/replay_live"), str(BAGS / "table1_tool.bag"),
                           "--duration", "20", "--rate", "0.5"], capture_output=True, text=True, timeout=280)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "verdict: MATCH" in done.stdout
    goals = re.search(r"possible goals: (\d+) recorded / (\d+) recomputed changes", done.stdout)
    assert goals and int(goals[1]) >= 2 and goals[1] == goals[2], done.stdout
