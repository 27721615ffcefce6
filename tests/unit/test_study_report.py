"""The study report's idle breakdown (hrc_tool.experiment.study_report.idle_causes) on a hand-made trial."""

from __future__ import annotations

import pytest

from hrc_tool.experiment.study_report import breakdown, idle_causes

TABLE1 = (1, 3, 2, 1)   # robot, free, human, robot


def iv(agent: str, kind: str, wp: int, a: float, b: float) -> dict:
    return {"agent": agent, "kind": kind, "wp": wp, "start_s": a, "end_s": b}


def trial() -> dict:
    wps = [{"human_end_s": e} for e in (15.0, 30.0, None, None)]
    ivs = [iv("robot", "idle", -1, 0.0, 5.0), iv("robot", "moving", -1, 5.0, 6.0), iv("robot", "task", 2, 6.0, 7.0),
           iv("robot", "idle", -1, 7.0, 20.0), iv("robot", "moving", -1, 20.0, 21.0), iv("robot", "task", 0, 21.0, 22.0),
           iv("robot", "finished_early", -1, 22.0, 30.0),
           iv("human", "not_started", -1, 0.0, 1.0), iv("human", "task", 0, 1.0, 15.0), iv("human", "wait", -1, 15.0, 18.0),
           iv("human", "task", 1, 18.0, 30.0)]
    return {"summary": {"intervals": ivs, "workpieces": wps}}


def test_robot_idle_is_charged_to_the_next_task_and_split_at_the_humans_completion() -> None:
    robot, human = idle_causes(trial(), TABLE1)
    assert robot == pytest.approx({"wp3 (human constraint)": 5.0,
                                   "wp1 (robot constraint): the human's task there not done": 8.0,
                                   "wp1 (robot constraint): after the human's completion there": 5.0,
                                   "done, the human still works": 8.0})
    assert human == pytest.approx({"not started (reaction after the go)": 1.0, "waits for the robot (then wp2, free)": 3.0})


def test_breakdown_averages_per_trial_and_sorts_by_wp() -> None:
    rows = breakdown([trial(), trial()], [trial()], TABLE1, 0)
    assert [r[0] for r in rows] == ["wp1 (robot constraint): after the human's completion there",
                                    "wp1 (robot constraint): the human's task there not done", "wp3 (human constraint)",
                                    "done, the human still works"]
    assert rows[2][1:] == pytest.approx((5.0, 5.0))
