"""The robustness runs' ROS-free parts (hrc_tool.experiment.robustness): tool variants, tracker rates, and
the constraint breaks counted from a live session's summary."""

from __future__ import annotations

import pytest

from hrc_tool.experiment.robustness import CONFIG, VARIANTS, constraint_breaks, tool_variant, tracker_rate_hz
from hrc_tool.sim.layout import load_station_scene


def test_variants_and_tracker_rates() -> None:
    assert tool_variant("cumulative").goal.algorithm.timer_mode == "cumulative"
    assert tool_variant("default").goal.algorithm.timer_mode == "continuous"
    assert tool_variant("previous").prediction.beta == 20.0
    assert tool_variant("previous-cumulative").goal.algorithm.timer_mode == "cumulative"
    for name in VARIANTS:
        tool_variant(name)
    with pytest.raises(ValueError, match="unknown variant 'fast'"):
        tool_variant("fast")
    assert [tracker_rate_hz(s) for s in range(4)] == [20.0, 30.0, 20.0, 30.0]


def test_constraint_breaks_from_the_summary_times() -> None:
    scene = load_station_scene(CONFIG / "scenes/table1.yaml")
    codes = [w.constraint for w in scene.workpieces]
    robot, human = codes.index(1), codes.index(2)
    t_min = scene.workpieces[robot].human_task_time.min_s
    rows = [{"wp": j, "human_start_s": None, "robot_done_s": None} for j in range(len(codes))]
    assert constraint_breaks("table1", -1, {"workpieces": rows}) == 0
    rows[robot] = {"wp": robot, "human_start_s": 10.0, "robot_done_s": 10.0 + t_min - 0.1}    # robot before T_min
    rows[human] = {"wp": human, "human_start_s": 20.0, "robot_done_s": 25.0}                # human before the robot
    assert constraint_breaks("table1", -1, {"workpieces": rows}) == 2
    rows[robot]["robot_done_s"] = 10.0 + t_min
    rows[human]["human_start_s"] = 25.0
    assert constraint_breaks("table1", -1, {"workpieces": rows}) == 0
